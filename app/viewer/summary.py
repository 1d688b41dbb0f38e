"""The run summary shown in the GUI, as markdown: strategy, k true vs estimated, mode, energy,
outcome. Built from a stored result, or from the service's listing row while a run is live."""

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
        "| | true | estimated |",
        "|---|---|---|",
        *k_rows,
    ]
    return "\n".join(lines)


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
