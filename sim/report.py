"""Report writer for ``beamsense reproduce``: markdown tables beside the paper's values, the
claims with their computed verdicts, JSON of every number, and matplotlib PNGs."""

from __future__ import annotations

import json
import math
import platform
from pathlib import Path
from typing import Any

import numpy as np

from sim.reproduce import estimation_table, rel_errors, roll_floor_mj, table4_rows

STRATEGY_COLORS = {
    "push": "#d62728",
    "push_limited": "#ff7f0e",
    "avoid": "#1f77b4",
    "force_feedback": "#2ca02c",
}


def _fmt(v: Any, digits: int = 3) -> str:
    if v is None or (isinstance(v, float) and math.isnan(v)):
        return "—"
    if isinstance(v, float):
        return f"{v:.{digits}f}"
    return str(v)


def _paper_rows(paper: dict[str, Any], table: str, key: str) -> dict[Any, dict[str, Any]]:
    return {row[key]: row for row in paper.get(table, {}).get("rows", [])}


def _estimation_md(records, key: str, unit: str, paper_rows) -> list[str]:
    lines = [
        f"| {key} | trials | k1 ours (e1) | k1 paper (e1) | k2 ours (e2) | k2 paper (e2) | "
        "mean error ± sd | sensing used | traversed |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for row in estimation_table(records, key):
        p = paper_rows.get(row[key]) or paper_rows.get(int(row[key])) or {}
        lines.append(
            f"| {row[key]:g} {unit} | {row['trials']} | {_fmt(row['k1'])} ({_fmt(row['e1_pct'], 1)}%) "
            f"| {_fmt(p.get('k1'))} ({_fmt(p.get('e1_pct'), 1)}%) "
            f"| {_fmt(row['k2'])} ({_fmt(row['e2_pct'], 1)}%) "
            f"| {_fmt(p.get('k2'))} ({_fmt(p.get('e2_pct'), 1)}%) "
            f"| {_fmt(row['mean_err_pct'], 1)} ± {_fmt(row['mean_err_sd_pct'], 1)}% "
            f"| {_fmt(row['sensing_used_ms'], 0)} ms "
            f"| {row['traversed']}/{row['trials']} |"
        )
    return lines


def _save(fig, path: Path, *, dpi: int = 120) -> str:
    """Lay out, write and close a figure; its file name, for the report's list of plots."""
    import matplotlib.pyplot as plt

    fig.tight_layout()
    fig.savefig(path, dpi=dpi)
    plt.close(fig)
    return path.name


def _plots(out: Path, results: dict[str, Any], k0: dict[str, Any] | None = None) -> list[str]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    made = []
    if "fig6" in results:
        fig, ax = plt.subplots(figsize=(5, 3.5))
        for name, label, color in (
            ("fig6", "Y assumed 0 (6 Hz)", "#1f77b4"),
            ("table2", "exact Y (2 Hz)", "#999999"),
        ):
            if name not in results:
                continue
            rows = estimation_table(results[name], "amplitude_mm")
            a = np.array([r["amplitude_mm"] for r in rows])
            m = np.array([r["mean_err_pct"] for r in rows])
            sd = np.array([r["mean_err_sd_pct"] for r in rows])
            ax.plot(a, m, "o-", color=color, label=label)
            ax.fill_between(a, m - sd, m + sd, color=color, alpha=0.2)
        ax.axhline(15, color="k", ls=":", lw=1, label="paper's bound 15%")
        ax.set_xlabel("lateral oscillation amplitude (mm)")
        ax.set_ylabel("mean relative error (e1 + e2)/2 (%)")
        ax.set_title("Figure 6: estimation with position-sensing error")
        ax.legend(fontsize=8)
        made.append(_save(fig, out / "fig6.png", dpi=120))
    if "fig8" in results:
        recs = sorted(results["fig8"], key=lambda r: r["labels"]["delay_ms"])
        d = [str(r["labels"]["delay_ms"]) for r in recs]
        by_actuator = {
            k: [((r.get("energy") or {}).get("by_actuator_mj") or {}).get(k, np.nan) for r in recs]
            for k in ("x", "roll", "pitch")
        }
        by_phase = {
            k: [((r.get("energy") or {}).get("by_phase_mj") or {}).get(k, np.nan) for r in recs]
            for k in ("approach", "sensing_and_delay", "traversal")
        }
        fig, axes = plt.subplots(1, 2, figsize=(10, 3.8), sharey=True)
        for ax, parts, colors in (
            (axes[0], by_actuator, ("#8c564b", "#e377c2", "#17becf")),
            (axes[1], by_phase, ("#bbbbbb", "#ff7f0e", "#2ca02c")),
        ):
            bottom = np.zeros(len(d))
            for (k, vals), color in zip(parts.items(), colors, strict=True):
                v = np.nan_to_num(np.array(vals, dtype=float))
                ax.bar(d, v, bottom=bottom, color=color, label=k.replace("_", " "))
                bottom += v
            ax.set_xlabel("sensorimotor delay (ms)")
        avoid = [
            r["energy"]["total_mj"]
            for r in results.get("table4", [])
            if r["labels"] == {"strategy": "avoid", "beams": "stiff"} and r.get("energy")
        ]
        if avoid:
            axes[1].axhline(avoid[0], color=STRATEGY_COLORS["avoid"], lw=1.5, label="avoid")
        floor = roll_floor_mj()
        axes[1].axhline(floor["total_mj"], color="k", ls=":", lw=1, label="roll floor")
        axes[0].set_ylabel("energy cost (mJ)")
        axes[0].set_title("Figure 8: by actuator (stiff beams)")
        axes[1].set_title("by phase; 100 and 200 ms beyond the paper")
        for ax in axes:
            ax.legend(fontsize=7, loc="upper left")
        made.append(_save(fig, out / "fig8.png", dpi=120))
    if "ksweep" in results:
        fig, ax = plt.subplots(figsize=(6.5, 4))
        styles = {
            "push": (STRATEGY_COLORS["push"], "-"),
            "avoid": (STRATEGY_COLORS["avoid"], "-"),
            "force_feedback": (STRATEGY_COLORS["force_feedback"], "-"),
            "force_feedback, quasi-static plan": (STRATEGY_COLORS["force_feedback"], ":"),
        }
        for label, (color, ls) in styles.items():
            recs = sorted(
                (r for r in results["ksweep"] if r["labels"]["strategy"] == label),
                key=lambda r: r["labels"]["k"],
            )
            if not recs:
                continue
            k = [r["labels"]["k"] for r in recs]
            e = [
                r["energy"]["total_mj"]
                if r.get("energy") and r["outcome"] == "traversed"
                else np.nan
                for r in recs
            ]
            ax.plot(k, e, ls, color=color, label=label)
            for kk, ee, r in zip(k, e, recs, strict=True):
                mode = r.get("mode")
                if label.startswith("force_feedback") and mode in ("pitch", "roll"):
                    ax.plot(kk, ee, "^" if mode == "pitch" else "o", color=color, ms=4)
        if k0 and k0.get("numeric"):
            ax.axvline(k0["numeric"], color="k", ls=":", lw=0.8, label="k0, quasi-static crossing")
        if k0 and k0.get("numeric_damping_aware"):
            ax.axvline(
                k0["numeric_damping_aware"],
                color="k",
                ls="--",
                lw=0.8,
                label="k0, damping-aware crossing (force feedback's)",
            )
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel("beam stiffness k1 = k2 (N m/rad)")
        ax.set_ylabel("energy cost (mJ)")
        ax.set_title("Energy vs stiffness (force feedback: ^ pitch, o roll)")
        ax.legend(fontsize=7)
        made.append(_save(fig, out / "ksweep.png", dpi=120))
    if "table3" in results:
        rows = estimation_table(results["table3"], "sensing_time_ms")
        fig, ax = plt.subplots(figsize=(5, 3.5))
        ax.plot([r["sensing_time_ms"] for r in rows], [r["sum_err_pct"] for r in rows], "o-")
        ax.set_xscale("log")
        ax.set_xlabel("sensing time T_s (ms)")
        ax.set_ylabel("e1 + e2 (%)")
        ax.set_title("Table 3: estimation error vs sensing time")
        made.append(_save(fig, out / "table3.png", dpi=120))
    if "table4" in results:
        rows = table4_rows(results["table4"])
        fig, ax = plt.subplots(figsize=(6, 3.5))
        x = np.arange(len(rows))
        for j, (beams, hatch) in enumerate((("stiff", ""), ("flimsy", "//"))):
            vals = [r.get(beams) or 0.0 for r in rows]
            bars = ax.bar(
                x + (j - 0.5) * 0.38,
                vals,
                0.38,
                label=f"{beams} beams",
                hatch=hatch,
                color=[STRATEGY_COLORS[r["strategy"]] for r in rows],
                edgecolor="k",
            )
            for bar, r in zip(bars, rows, strict=True):
                if r.get(f"{beams}_outcome") != "traversed":
                    ax.annotate(
                        r.get(f"{beams}_outcome", "?"),
                        (bar.get_x() + bar.get_width() / 2, bar.get_height()),
                        ha="center",
                        va="bottom",
                        fontsize=7,
                        rotation=90,
                    )
        ax.set_xticks(x, [r["strategy"] for r in rows], fontsize=8)
        ax.set_ylabel("energy cost (mJ)")
        ax.set_yscale("symlog", linthresh=10)
        ax.set_title("Table 4: energy per strategy (solid stiff, hatched flimsy)")
        made.append(_save(fig, out / "table4_energy.png", dpi=120))
        fig, axes = plt.subplots(3, 2, figsize=(10, 7), sharex=True)
        for col, beams in enumerate(("stiff", "flimsy")):
            for r in results["table4"]:
                if r["labels"]["beams"] != beams or "series" not in r:
                    continue
                s, color = r["series"], STRATEGY_COLORS[r["labels"]["strategy"]]
                t = np.array(s["t_s"])
                axes[0, col].plot(
                    t, s["contact_force_n"], color=color, lw=1, label=r["labels"]["strategy"]
                )
                axes[1, col].plot(t, np.degrees(s["pitch_rad"]), color=color, lw=1)
                axes[2, col].plot(t, np.degrees(s["roll_rad"]), color=color, lw=1)
            axes[0, col].set_title(f"{beams} beams")
            axes[2, col].set_xlabel("time (s)")
        axes[0, 0].set_ylabel("contact force (N)")
        axes[1, 0].set_ylabel("pitch (deg, <0 nose up)")
        axes[2, 0].set_ylabel("roll (deg)")
        axes[0, 0].legend(fontsize=7)
        made.append(_save(fig, out / "table4_series.png", dpi=110))
    return made


def _stiff_budget_md(records: list[dict[str, Any]], paper: dict[str, Any]) -> list[str]:
    """Where the energy goes on stiff beams, force feedback against avoidance, with the floor
    that no roll through the gap can undercut."""
    get = {
        r["labels"]["strategy"]: r.get("energy")
        for r in records
        if r["labels"]["beams"] == "stiff" and r.get("energy")
    }
    ff, av = get.get("force_feedback"), get.get("avoid")
    if not ff or not av or not ff.get("by_phase_mj"):
        return []
    floor = roll_floor_mj()
    ph = ff["by_phase_mj"]
    md = ["### Stiff beams: where force feedback's energy goes", ""]
    md += [
        "| | force feedback | avoid |",
        "|---|---|---|",
        f"| approach (to first contact) | {_fmt(ph.get('approach'), 1)} mJ | "
        f"{_fmt(av['total_mj'], 1)} mJ (no contact) |",
        f"| sensing and delay (pushing) | {_fmt(ph.get('sensing_and_delay'), 1)} mJ | — |",
        f"| control (plan tracking) | {_fmt(ph.get('traversal'), 1)} mJ | — |",
        f"| roll actuator | {_fmt(ff['by_actuator_mj']['roll'], 1)} mJ | "
        f"{_fmt(av['by_actuator_mj']['roll'], 1)} mJ |",
        f"| **total** | **{_fmt(ff['total_mj'], 1)} mJ** | **{_fmt(av['total_mj'], 1)} mJ** |",
        "",
        f"The floor for rolling through the gap is {_fmt(floor['total_mj'], 1)} mJ: the CoM "
        f"lift to the clearance roll {_fmt(floor['clearance_roll_deg'], 2)} deg, M g h_c "
        f"(1 - cos alpha), {_fmt(floor['lift_mj'], 1)} mJ, plus starting the body, "
        f"{_fmt(floor['start_mj'], 2)} mJ. Avoidance spends "
        f"{av['total_mj'] / floor['total_mj']:.2f} times that floor. Force feedback leans on the beams (their springs, wound up while it "
        "pushed, help it roll: its roll actuator spends less), but the X work of the sensing "
        "and delay phase is never fully returned, and it stops to roll in place and starts "
        "again.",
        "",
    ]
    t4 = _paper_rows(paper, "table4", "strategy")
    p_av = t4.get("avoid", {}).get("stiff")
    p_ff = t4.get("force_feedback", {}).get("stiff")
    if p_av and p_ff:
        md[-1:] = [
            f"Against this floor: the paper's avoidance ({p_av} mJ) spends "
            f"{p_av / floor['total_mj']:.2f} times it and its force feedback ({p_ff} mJ) "
            f"{p_ff / floor['total_mj']:.2f} times; ours spend {av['total_mj'] / floor['total_mj']:.2f} "
            f"(avoid) and {ff['total_mj'] / floor['total_mj']:.2f} (force feedback) times it.",
            "",
        ]
    return md


def _window_stats(records: list[dict[str, Any]]) -> dict[str, float]:
    """Share of k estimates within 5%, share unobservable (a beam never pushed), mean error of
    the observed ones, mean sensing time used, over ``records``."""
    errs = np.array([rel_errors(r) for r in records], dtype=float).ravel()
    used = [(r.get("estimate") or {}).get("sensing_time_used_s") for r in records]
    return {
        "n": float(errs.size),
        "within_pct": 100 * float(np.mean(errs < 0.05)) if errs.size else math.nan,
        "unobserved_pct": 100 * float(np.mean(np.isnan(errs))) if errs.size else math.nan,
        "mean_err_pct": 100 * float(np.nanmean(errs)) if np.isfinite(errs).any() else math.nan,
        "used_ms": 1e3 * float(np.nanmean(np.array(used, dtype=float))) if used else math.nan,
    }


def _adaptive_md(results: dict[str, Any]) -> list[str]:
    """Tables 1-2's conditions: the paper's fixed window beside the adaptive one."""

    def condition(r: dict[str, Any]) -> tuple[float, float]:
        osc = r["config"]["oscillation"]
        return (osc["frequency_hz"], osc["lateral_amplitude_mm"])

    # 2 Hz, 1 mm is in both table 1 and table 2, with the same seeds: count each run once
    fixed = list(
        {
            (condition(r), r["config"]["seed"]): r
            for r in results.get("table1", []) + results.get("table2", [])
        }.values()
    )

    md = [
        "## Beyond the paper: the adaptive sensing window",
        "",
        "The force-feedback strategy's default keeps sensing past T_s = 100 ms, sample by sample, "
        "until each beam has been pushed (in contact and deflected > 0.5 deg); the paper's "
        "studies (tables 1-2 above) use the fixed window. Per condition, over k1 and k2 of every "
        "trial: estimates within 5%, estimates with the beam never pushed (k unobservable, "
        "counted as misses above), mean error of the others, mean sensing time used.",
        "",
        "| condition | fixed: within 5% | fixed: unobservable | fixed: mean error | adaptive: "
        "within 5% | adaptive: unobservable | adaptive: mean error | adaptive: sensing used |",
        "|---|---|---|---|---|---|---|---|",
    ]
    keys = sorted({condition(r) for r in results["adaptive"]})
    for key in [*keys, None]:
        a = [r for r in results["adaptive"] if key is None or condition(r) == key]
        f = [r for r in fixed if (key is None and condition(r) in keys) or condition(r) == key]
        sa = _window_stats(a)
        sf = _window_stats(f) if f else None
        name = "**all**" if key is None else f"{key[0]:g} Hz, {key[1]:g} mm"
        fixed_cells = (
            ["—"] * 3
            if sf is None
            else [
                f"{_fmt(sf['within_pct'], 0)}%",
                f"{_fmt(sf['unobserved_pct'], 0)}%",
                f"{_fmt(sf['mean_err_pct'], 1)}%",
            ]
        )
        md.append(
            f"| {name} | "
            + " | ".join(fixed_cells)
            + f" | {_fmt(sa['within_pct'], 0)}% | {_fmt(sa['unobserved_pct'], 0)}% | "
            f"{_fmt(sa['mean_err_pct'], 1)}% | {_fmt(sa['used_ms'], 0)} ms |"
        )
    md.append("")
    return md


def _ksweep_md(records: list[dict[str, Any]]) -> list[str]:
    """Energy per strategy and stiffness, force feedback's mode beside its energy."""
    labels = list(dict.fromkeys(r["labels"]["strategy"] for r in records))
    ks = sorted({r["labels"]["k"] for r in records})
    cell = {(r["labels"]["strategy"], r["labels"]["k"]): r for r in records}
    md = [
        "## Beyond the paper: energy vs beam stiffness",
        "",
        "No oscillation, Delta_t = 320 ms. Force feedback plans with the beams' damping at the "
        "reference's pace and a price on backing off (default), or on the paper's quasi-static "
        "cost; its mode is given beside its energy.",
        "",
        "| k (N m/rad) | " + " | ".join(labels) + " | force_feedback: planned / spent from "
        "control start |",
        "|---" * (len(labels) + 2) + "|",
    ]
    for k in ks:
        row = []
        ff = cell.get(("force_feedback", k)) or {}
        spent = ((ff.get("energy") or {}).get("by_phase_mj") or {}).get("traversal")
        for label in labels:
            r = cell.get((label, k))
            if r is None or not r.get("energy"):
                row.append("—")
                continue
            text = f"{_fmt(r['energy']['total_mj'], 1)} mJ"
            if r["outcome"] != "traversed":
                text += f" ({r['outcome']})"
            if label.startswith("force_feedback") and r.get("mode"):
                text += f", {r['mode']}"
            row.append(text)
        row.append(f"{_fmt(ff.get('plan_cost_mj'), 1)} / {_fmt(spent, 1)} mJ")
        md.append(f"| {k:g} | " + " | ".join(row) + " |")
    md += ["", "![Energy vs stiffness](ksweep.png)", ""]
    return md


def write_report(out: Path, *, results, k0, claims, wall_s, workers, paper) -> Path:
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    plots = _plots(out, results, k0)
    md = ["# beamsense: reproduction of the paper's studies", ""]
    held = sum(c["verdict"] == "holds" for c in claims)
    md += [
        f"**{held} of {len(claims)} claims hold.** Verdicts are computed from our runs; the "
        "paper's values are shown beside ours, never used to compute them.",
        "",
    ]
    md += ["| claim | verdict | evidence (ours) |", "|---|---|---|"]
    for c in claims:
        mark = {"holds": "✅ holds", "does not hold": "❌ does not hold"}.get(
            c["verdict"], c["verdict"]
        )
        md.append(f"| {c['claim']} | {mark} | {c['evidence']} |")
    md.append("")
    if "table4" in results:
        prow = _paper_rows(paper, "table4", "strategy")
        md += [
            "## Table 4: energy cost per strategy",
            "",
            "| strategy | stiff ours | stiff paper | flimsy ours | flimsy paper |",
            "|---|---|---|---|---|",
        ]
        for r in table4_rows(results["table4"]):
            p = prow.get(r["strategy"], {})
            cells = []
            for beams in ("stiff", "flimsy"):
                outcome = r.get(f"{beams}_outcome")
                mode = r.get(f"{beams}_mode")
                ours = f"{_fmt(r.get(beams), 1)} mJ" + (
                    "" if outcome == "traversed" else f" ({outcome})"
                )
                if mode:
                    ours += f", {mode} mode"
                theirs = "failure" if p.get(beams) is None else f"{p[beams]} mJ"
                cells += [ours, theirs]
            md.append(f"| {r['strategy']} | " + " | ".join(cells) + " |")
        md += [
            "",
            "![Table 4 energy](table4_energy.png)",
            "",
            "![Table 4 time series](table4_series.png)",
            "",
        ]
        md += _stiff_budget_md(results["table4"], paper)
        push = {
            r["labels"]["beams"]: r for r in results["table4"] if r["labels"]["strategy"] == "push"
        }
        s31 = paper.get("section_3_1", {})
        if push:
            md += [
                "### Section 3.1.1: pushing without limits",
                "",
                "| figure | ours | paper |",
                "|---|---|---|",
            ]
            for beams in ("flimsy", "stiff"):
                if beams not in push or not push[beams].get("summary"):
                    md.append(f"| {beams} | {push.get(beams, {}).get('outcome', 'not run')} | — |")
                    continue
                s = push[beams]["summary"]
                md.append(
                    f"| {beams}: energy | {s['energy_mj']:.1f} mJ | {s31.get(f'push_{beams}_energy_mj', {}).get('value')} mJ |"
                )
                force = s31.get(f"push_{beams}_peak_force_n", {})
                md.append(
                    f"| {beams}: peak resistive force (against X) | "
                    f"{s['peak_resistive_force_n']:.3f} N | "
                    f"{force.get('bound', '')}{force.get('value')} N |"
                )
                md.append(
                    f"| {beams}: peak contact force magnitude (incl. lateral squeeze) | "
                    f"{s['peak_contact_force_n']:.3f} N | — |"
                )
                md.append(
                    f"| {beams}: pitch range | {s['pitch_min_deg']:.1f} to {s['pitch_max_deg']:.1f} deg | "
                    f"{s31.get('push_stiff_pitch_range_deg', {}).get('value') if beams == 'stiff' else '< 4'} deg |"
                )
            md.append("")
    for name, key, unit, title in (
        ("table1", "frequency_hz", "Hz", "Table 1: estimation vs oscillation frequency (A = 1 mm)"),
        ("table2", "amplitude_mm", "mm", "Table 2: estimation vs oscillation amplitude (f = 2 Hz)"),
        ("fig6", "amplitude_mm", "mm", "Figure 6: estimation with Y assumed 0 (f = 6 Hz)"),
        (
            "table3",
            "sensing_time_ms",
            "ms",
            "Table 3: estimation vs sensing time (f = 2 Hz, A = 1 mm)",
        ),
    ):
        if name in results:
            md += [
                f"## {title}",
                "",
                "k1 = k2 = 0.5 N m/rad; errors are relative, mean over trials.",
                "",
            ]
            md += _estimation_md(results[name], key, unit, _paper_rows(paper, name, key))
            md.append("")
            if name == "fig6":
                md += ["![Figure 6](fig6.png)", ""]
            if name == "table3":
                md += ["![Table 3](table3.png)", ""]
    if "fig8" in results:
        md += [
            "## Figure 8: energy vs sensorimotor delay (stiff beams)",
            "",
            "| delay | total | X | roll | pitch | approach | sensing and delay | control "
            "| outcome | mode |",
            "|---|---|---|---|---|---|---|---|---|---|",
        ]
        for r in sorted(results["fig8"], key=lambda r: r["labels"]["delay_ms"]):
            e = r.get("energy") or {"total_mj": math.nan, "by_actuator_mj": {}}
            by = e["by_actuator_mj"]
            ph = e.get("by_phase_mj") or {}
            md.append(
                f"| {r['labels']['delay_ms']} ms | {_fmt(e['total_mj'], 1)} mJ | {_fmt(by.get('x'), 1)} | "
                f"{_fmt(by.get('roll'), 1)} | {_fmt(by.get('pitch'), 1)} | "
                f"{_fmt(ph.get('approach'), 1)} | {_fmt(ph.get('sensing_and_delay'), 1)} | "
                f"{_fmt(ph.get('traversal'), 1)} | {r['outcome']} | {r.get('mode')} |"
            )
        md += [
            "",
            "The paper plots this (Figure 8) without printing numbers: energy rises with delay. "
            "The 100 and 200 ms rows (T_s and 2 T_s, the shortest delays the protocol allows) go "
            "beyond the paper. Until control starts the robot keeps pushing; the X work of that "
            "phase winds up the beams' springs, and the roll recovers it only in part.",
            "",
            "![Figure 8](fig8.png)",
            "",
        ]
    if "adaptive" in results:
        md += _adaptive_md(results)
    if "ksweep" in results:
        md += _ksweep_md(results["ksweep"])
    if k0 is not None:
        md += [
            "## Critical stiffness k0",
            "",
            "| | ours | paper |",
            "|---|---|---|",
            f"| closed form M g h_c (1 - d/2b) / acos(H/L)^2, H = H_o - c | {k0['closed_form']:.4f} N m/rad | "
            f"{paper.get('k0', {}).get('value')} N m/rad |",
            f"| landscape crossing (pitch cost = roll cost = {_fmt(k0.get('roll_cost_mj'), 2)} mJ) "
            f"| {_fmt(k0.get('numeric'), 4)} N m/rad | — |",
            "| landscape crossing on force feedback's damping-aware cost (beyond the paper; "
            f"{_fmt(k0.get('damping_aware_cost_mj'), 2)} mJ) "
            f"| {_fmt(k0.get('numeric_damping_aware'), 4)} N m/rad | — |",
            "",
            "The closed form takes H as the level body's bottom, H_o - c, and the similar-triangle "
            "roll barrier; on the landscape the roll barrier is the CoM lift to the clearing roll "
            "on the grid, and the pitch barrier sits at the target, where both beams are still "
            "pressed under the body. Neither reading of the listed parameters gives the printed "
            "0.146 (it would need H of about 0.148 m).",
            "",
        ]
    failed = [(n, r) for n, recs in results.items() for r in recs if r["outcome"] == "failed"]
    if failed:
        md += (
            ["## Failed runs", ""]
            + [f"- {n} {r['labels']}: {r['reason']}" for n, r in failed]
            + [""]
        )
    md += [
        "---",
        f"Wall time: **{wall_s:.1f} s** on {workers} worker processes "
        f"({platform.processor() or platform.machine()}, Python {platform.python_version()}).",
        "",
    ]
    (out / "report.md").write_text("\n".join(md))
    payload = {
        "results": results,
        "k0": k0,
        "claims": claims,
        "wall_s": wall_s,
        "workers": workers,
        "plots": plots,
        "paper": paper,
    }
    (out / "report.json").write_text(json.dumps(payload, indent=1, default=_json_default))
    return out / "report.md"


def _json_default(o):
    if isinstance(o, np.floating | np.integer):
        return o.item()
    if isinstance(o, np.ndarray):
        return o.tolist()
    raise TypeError(f"not JSON serializable: {type(o).__name__}")
