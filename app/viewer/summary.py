"""The run summary shown in the GUI, as markdown: strategy, k true vs estimated, mode, energy,
outcome; for a field, a table of its rows (k, estimate, mode, energy). Built from a stored
result, or from the service's listing row while a run is live."""

from __future__ import annotations

from typing import Any


def _fmt(value: Any, spec: str = ".3g", unit: str = "") -> str:
    if value is None:
        return "-"
    try:
        text = format(float(value), spec)
    except (TypeError, ValueError):
        return str(value)
    return f"{text} {unit}".strip()


def result_markdown(run_id: str, result: dict[str, Any]) -> str:
    config = result.get("config") or {}
    beams = config.get("beams") or {}
    estimate = result.get("estimate") or {}
    energy = result.get("energy") or {}
    parts = energy.get("by_actuator_mj") or {}
    summary = result.get("summary") or {}
    k_rows = []
    for i in (1, 2):
        true_k, hat = beams.get(f"k{i}"), estimate.get(f"k{i}")
        err = ""
        if hat is not None and true_k:
            err = f" ({(float(hat) - float(true_k)) / float(true_k):+.1%})"
        k_rows.append(f"| k{i} (N m/rad) | {_fmt(true_k)} | {_fmt(hat)}{err} |")
    lines = [
        f"**Run** `{run_id}` · **{config.get('strategy', '?')}** · pace {config.get('pace', '?')}",
        "",
        f"**Outcome:** {result.get('outcome', '?')}" + _reason(result.get("reason")),
        f"**Mode:** {result.get('mode') or '-'} · **classification:** "
        + _classification(result.get("classification")),
        f"**Energy:** {_fmt(energy.get('total_mj'), '.4g', 'mJ')} (x {_fmt(parts.get('x'), '.3g')}, "
        f"roll {_fmt(parts.get('roll'), '.3g')}, pitch {_fmt(parts.get('pitch'), '.3g')})",
        "**By phase (mJ):** "
        + (
            ", ".join(
                f"{name.replace('_', ' ')} {_fmt(v, '.3g')}"
                for name, v in (energy.get("by_phase_mj") or {}).items()
            )
            or "-"
        ),
        f"**Sim time:** {_fmt(summary.get('sim_time_s'), '.3g', 's')} · "
        f"**peak force:** {_fmt(summary.get('peak_contact_force_n'), '.3g', 'N')}",
        "",
    ]
    rows = result.get("rows") or []
    if len(rows) > 1:
        lines += row_table(rows)
    else:
        lines += ["| | true | estimated |", "|---|---|---|", *k_rows]
    return "\n".join(lines)


def row_table(rows: list[dict[str, Any]]) -> list[str]:
    """A field's rows (``result["rows"]``) as markdown table lines: hinge X, true and estimated
    k, mode and energy spent at the row."""
    lines = [
        f"**Field:** {len(rows)} rows",
        "",
        "| row | X (m) | k1, k2 true | estimated | mode | energy (mJ) |",
        "|---|---|---|---|---|---|",
    ]
    for row in rows:
        estimate = row.get("estimate") or {}
        hat = (
            f"{_fmt(estimate.get('k1'))}, {_fmt(estimate.get('k2'))}"
            if estimate.get("k1") is not None
            else "-"
        )
        reached = "" if row.get("reached", True) else " (not reached)"
        lines.append(
            f"| {int(row.get('index', 0)) + 1} | {_fmt(row.get('hinge_x_m'), '.2f')} "
            f"| {_fmt(row.get('k1'))}, {_fmt(row.get('k2'))} | {hat} "
            f"| {row.get('mode') or '-'}{reached} | {_fmt(row.get('energy_mj'), '.4g')} |"
        )
    return lines


def live_markdown(run_id: str, row: dict[str, Any] | None, t_s: float) -> str:
    row = row or {}
    return "\n".join(
        [
            f"**Run** `{run_id}` · **{row.get('strategy', '?')}** · live",
            "",
            f"**Status:** {row.get('status', 'running')} · simulated {t_s:.2f} s",
            "The full summary appears when the run completes.",
        ]
    )


def _reason(reason: Any) -> str:
    return f" ({reason})" if reason else ""


def _classification(classification: Any) -> str:
    if not classification:
        return "-"
    if isinstance(classification, dict):
        return ", ".join(
            f"{k} {_fmt(v) if isinstance(v, float) else v}" for k, v in classification.items()
        )
    return str(classification)


EXPORTS = (("CSV", "series.csv"), ("NPZ", "series.npz"), ("MJCF", "mjcf.zip"))
RUN_NAMES = "ABCDEFGH"  # compared runs, in the table and the plots' legends


def export_links(run_id: str, api_url: str | None) -> str:
    """The run's downloads (``/api/runs/{id}/series.csv``, ``series.npz``, ``mjcf.zip``) as
    markdown links on the API at ``api_url``; empty when the viewer has no API (result files)."""
    if not api_url:
        return ""
    base = f"{api_url.rstrip('/')}/api/runs/{run_id}"
    return "**Download:** " + " · ".join(f"[{name}]({base}/{path})" for name, path in EXPORTS)


def compare_markdown(runs: list[tuple[str, dict[str, Any]]]) -> str:
    """The compared runs side by side: one column per run (named A, B, ... as in the plots),
    one row per summary figure."""
    if not runs:
        return ""

    def row(name: str, cell: Any) -> str:
        return f"| {name} | " + " | ".join(cell(result) for _, result in runs) + " |"

    def get(*path: str) -> Any:
        def read(result: dict[str, Any]) -> Any:
            value: Any = result
            for key in path:
                value = (value or {}).get(key) if isinstance(value, dict) else None
            return value

        return read

    def k_cell(i: int) -> Any:
        def cell(result: dict[str, Any]) -> str:
            true_k = get("config", "beams", f"k{i}")(result)
            hat = get("estimate", f"k{i}")(result)
            return f"{_fmt(true_k)} / {_fmt(hat)}"

        return cell

    lines = [
        "| | "
        + " | ".join(f"{RUN_NAMES[i]} `{run_id}`" for i, (run_id, _) in enumerate(runs))
        + " |",
        "|---|" + "---|" * len(runs),
        row("strategy", lambda r: str(get("config", "strategy")(r) or "?")),
        row("outcome", lambda r: str(r.get("outcome") or "?")),
        row("mode", lambda r: str(r.get("mode") or "-")),
        row("energy (mJ)", lambda r: _fmt(get("energy", "total_mj")(r), ".4g")),
        row("sim time (s)", lambda r: _fmt(get("summary", "sim_time_s")(r), ".3g")),
        row("peak force (N)", lambda r: _fmt(get("summary", "peak_contact_force_n")(r), ".3g")),
        row("k1 true / est.", k_cell(1)),
        row("k2 true / est.", k_cell(2)),
    ]
    if any(len(result.get("rows") or []) > 1 for _, result in runs):
        lines.append(row("rows: modes", rows_cell))
    return "\n".join(lines)


def rows_cell(result: dict[str, Any]) -> str:
    """A run's rows and the mode each was crossed in ("2: pitch, roll"); 1 for one row."""
    rows = result.get("rows") or []
    if len(rows) <= 1:
        return "1"
    return f"{len(rows)}: " + ", ".join(str(r.get("mode") or "-") for r in rows)
