"""``beamsense reproduce``: rerun the paper's studies in parallel and write a report beside the
paper's values: report.md (tables and a computed verdict per claim), report.json, PNG plots.

The paper's values are read from ``sim/data/paper_values.json`` for display only; every verdict is
computed from our numbers.
"""

from __future__ import annotations

import functools
import json
import math
import os
import sys
import time
from concurrent.futures import ProcessPoolExecutor, as_completed
from importlib import resources
from multiprocessing import get_context
from typing import Any

import numpy as np

from sim.studies import COMPUTED_STUDIES, get_study, study_names

SERIES_FOR_PLOTS = ("t_s", "contact_force_n", "pitch_rad", "roll_rad", "x_m")


def paper_values() -> dict[str, Any]:
    text = resources.files("sim").joinpath("data/paper_values.json").read_text()
    return json.loads(text)


def expand(names: list[str]) -> list[str]:
    valid = study_names() + list(COMPUTED_STUDIES)
    out: list[str] = []
    for name in names or ["all"]:
        chosen = valid if name == "all" else [name]
        for n in chosen:
            if n not in valid:
                raise ValueError(f"unknown study {n!r}; valid: {valid + ['all']}")
            if n not in out:
                out.append(n)
    return out


# -- running ------------------------------------------------------------------------------------
def run_one(config_dict: dict[str, Any], keep_series: bool) -> dict[str, Any]:
    """Simulate one config in a worker process; a compact record of what the report needs."""
    from sim.config import RunConfig
    from sim.run import simulate

    try:
        result = simulate(RunConfig.from_dict(config_dict))
    except Exception as e:  # a broken run is reported, never fatal to the reproduction
        return {"outcome": "failed", "reason": f"{type(e).__name__}: {e}", "error": True}
    record = {
        "outcome": result.outcome,
        "reason": result.reason,
        "energy": result.energy.to_dict(),
        "estimate": result.estimate,
        "classification": result.classification,
        "mode": result.mode,
        "summary": result.summary(),
        "wall_s": result.wall_s,
        "plan_cost_mj": None if not result.plan else result.plan.get("predicted_cost_mj"),
    }
    if keep_series:
        step = max(1, len(result.series["t_s"]) // 1000)
        record["series"] = {k: result.series[k][::step].tolist() for k in SERIES_FOR_PLOTS}
    return record


class Progress:
    """A one-line progress bar on stderr (a line per 10% when not a terminal)."""

    def __init__(self, total: int, stream=sys.stderr):
        self.total, self.done, self.stream = total, 0, stream
        self.start = time.perf_counter()
        self.tty = stream.isatty()
        self.last_decile = -1

    def step(self, label: str = "") -> None:
        self.done += 1
        elapsed = time.perf_counter() - self.start
        eta = elapsed / self.done * (self.total - self.done)
        width = 30
        filled = round(width * self.done / max(self.total, 1))
        line = (
            f"[{'#' * filled}{'.' * (width - filled)}] {self.done}/{self.total} runs "
            f"{elapsed:5.1f} s elapsed, ETA {eta:4.0f} s {label}"
        )
        decile = 10 * self.done // max(self.total, 1)
        if self.tty:
            self.stream.write("\r" + line[:120].ljust(120))
            if self.done == self.total:
                self.stream.write("\n")
        elif decile != self.last_decile:
            self.stream.write(line + "\n")
        self.last_decile = decile
        self.stream.flush()


def run_studies(names: list[str], *, workers: int, trials: int | None) -> dict[str, Any]:
    """Run every run of the named studies across ``workers`` processes."""
    jobs = []
    for name in names:
        if name in COMPUTED_STUDIES:
            continue
        study = get_study(name, **({} if trials is None else {"trials": trials}))
        for i, run in enumerate(study.runs):
            jobs.append((name, i, run))
    results: dict[str, list[dict[str, Any]]] = {n: [] for n in names if n not in COMPUTED_STUDIES}
    slots: dict[tuple[str, int], dict[str, Any]] = {}
    progress = Progress(len(jobs))
    if jobs:
        with ProcessPoolExecutor(max_workers=workers, mp_context=get_context("spawn")) as pool:
            futures = {
                pool.submit(run_one, run.config.to_dict(), name == "table4"): (name, i, run)
                for name, i, run in jobs
            }
            for fut in as_completed(futures):
                name, i, run = futures[fut]
                record = fut.result()
                record["labels"] = run.labels
                record["config"] = run.config.to_dict()
                slots[name, i] = record
                progress.step(f"{name} {run.labels}")
    for name, i, _ in jobs:
        results[name].append(slots[name, i])
    return results


# -- analysis -----------------------------------------------------------------------------------
def rel_errors(record: dict[str, Any]) -> tuple[float, float]:
    est = record.get("estimate") or {}
    b = record["config"]["beams"]
    e = []
    for key, truth in (("k1", b["k1"]), ("k2", b["k2"])):
        k = est.get(key)
        e.append(abs(k - truth) / truth if k is not None and math.isfinite(k) else math.nan)
    return e[0], e[1]


def estimation_table(records: list[dict[str, Any]], key: str) -> list[dict[str, Any]]:
    """Rows per value of ``key``: mean k-hat and mean relative error of each beam over trials."""
    rows = []
    for value in sorted({r["labels"][key] for r in records}):
        group = [r for r in records if r["labels"][key] == value]
        k1 = [(r.get("estimate") or {}).get("k1", math.nan) for r in group]
        k2 = [(r.get("estimate") or {}).get("k2", math.nan) for r in group]
        errs = np.array([rel_errors(r) for r in group], dtype=float)
        mean_err = np.nanmean(errs, axis=1) if len(errs) else np.array([])
        rows.append(
            {
                key: value,
                "trials": len(group),
                "k1": _nanmean(k1),
                "e1_pct": 100 * _nanmean(errs[:, 0]),
                "k2": _nanmean(k2),
                "e2_pct": 100 * _nanmean(errs[:, 1]),
                "mean_err_pct": 100 * _nanmean(mean_err),
                "mean_err_sd_pct": 100 * float(np.nanstd(mean_err)) if len(mean_err) else math.nan,
                "sum_err_pct": 100 * (_nanmean(errs[:, 0]) + _nanmean(errs[:, 1])),
                "traversed": sum(r["outcome"] == "traversed" for r in group),
                "sensing_used_ms": 1e3
                * _nanmean([(r.get("estimate") or {}).get("sensing_time_used_s") for r in group]),
            }
        )
    return rows


def _nanmean(values) -> float:
    a = np.asarray(values, dtype=float)
    return float(np.nanmean(a)) if np.any(np.isfinite(a)) else math.nan


def table4_rows(records: list[dict[str, Any]]) -> list[dict[str, Any]]:
    rows = []
    for strategy in ("push", "push_limited", "avoid", "force_feedback"):
        row: dict[str, Any] = {"strategy": strategy}
        for r in records:
            if r["labels"]["strategy"] == strategy:
                beams = r["labels"]["beams"]
                row[beams] = r["energy"]["total_mj"] if r.get("energy") else None
                row[f"{beams}_outcome"] = r["outcome"]
                row[f"{beams}_mode"] = r.get("mode")
                row[f"{beams}_reason"] = r.get("reason")
        rows.append(row)
    return rows


def critical_stiffness() -> dict[str, Any]:
    """Closed-form and landscape-crossing k0 for the paper's geometry (cached on disk)."""
    from planner.cache import cached_critical_stiffness
    from sim.config import ControlConfig
    from sim.strategies.force_feedback import plan_pace

    t0 = time.perf_counter()
    record = cached_critical_stiffness()
    paced = cached_critical_stiffness(pace=plan_pace(ControlConfig()))
    return {
        "closed_form": record.closed_form,
        "closed_form_height_m": record.closed_form_height,
        "numeric": record.numeric,
        "pitch_cost_mj": 1e3 * record.pitch_cost,
        "roll_cost_mj": 1e3 * record.roll_cost,
        "numeric_damping_aware": paced.numeric,
        "damping_aware_cost_mj": 1e3 * paced.roll_cost,
        "search_s": record.solve_s + paced.solve_s,
        "wall_s": time.perf_counter() - t0,
    }


@functools.cache
def roll_floor_mj() -> dict[str, float]:
    """:func:`planner.avoidance.roll_floor` in mJ, computed once per process."""
    from planner.avoidance import roll_floor

    floor = roll_floor()
    return {
        "clearance_roll_deg": math.degrees(floor.clearance_roll),
        "lift_mj": 1e3 * floor.lift,
        "start_mj": 1e3 * floor.start,
        "total_mj": 1e3 * (floor.lift + floor.start),
    }


def _find(records: list[dict[str, Any]], **labels: Any) -> dict[str, Any] | None:
    """The record whose labels are exactly ``labels``, or None."""
    return next((r for r in records if r["labels"] == labels), None)


def _phases(record: dict[str, Any] | None) -> dict[str, float]:
    return ((record or {}).get("energy") or {}).get("by_phase_mj") or {}


def verdicts(results: dict[str, Any], k0: dict[str, Any] | None) -> list[dict[str, Any]]:
    """Each qualitative claim of the paper's section 3, decided from our numbers."""
    claims: list[dict[str, Any]] = []

    def claim(text: str, ok: bool | None, evidence: str) -> None:
        verdict = "n/a" if ok is None else ("holds" if ok else "does not hold")
        claims.append({"claim": text, "verdict": verdict, "evidence": evidence})

    if "table4" in results:
        t4 = {row["strategy"]: row for row in table4_rows(results["table4"])}
        pl = t4["push_limited"]
        claim(
            "Pushing with force limits is stuck in front of stiff beams",
            pl.get("stiff_outcome") == "stuck",
            f"push_limited on stiff beams: {pl.get('stiff_outcome')} ({pl.get('stiff_reason')})",
        )
        claim(
            "Pushing without limits traverses stiff beams at a far higher cost than flimsy ones",
            t4["push"].get("stiff_outcome") == "traversed"
            and _ratio(t4["push"].get("stiff"), t4["push"].get("flimsy")) > 5,
            f"push: {_mj(t4['push'].get('stiff'))} stiff vs {_mj(t4['push'].get('flimsy'))} flimsy",
        )
        av = t4["avoid"]
        same = _close(av.get("stiff"), av.get("flimsy"), rel=0.02)
        claim(
            "Obstacle avoidance costs the same on both beam types",
            same,
            f"avoid: {_mj(av.get('stiff'))} stiff vs {_mj(av.get('flimsy'))} flimsy (within 2%)",
        )
        ff = t4["force_feedback"]
        others = [
            t4[s].get("stiff")
            for s in ("push", "avoid")
            if t4[s].get("stiff_outcome") == "traversed"
        ]
        cheapest = (
            ff.get("stiff_outcome") == "traversed"
            and ff.get("stiff") is not None
            and all(o is not None and ff["stiff"] < o for o in others)
        )
        ff_rec = _find(results["table4"], strategy="force_feedback", beams="stiff")
        av_rec = _find(results["table4"], strategy="avoid", beams="stiff")
        ph = _phases(ff_rec)
        floor = roll_floor_mj()
        claim(
            "Force feedback is the cheapest way through stiff beams",
            cheapest,
            f"force_feedback {_mj(ff.get('stiff'))} (mode {ff.get('stiff_mode')}; approach "
            f"{_mj(ph.get('approach'))} + sensing and delay {_mj(ph.get('sensing_and_delay'))} + "
            f"control {_mj(ph.get('traversal'))}) vs push {_mj(t4['push'].get('stiff'))}, avoid "
            f"{_mj(av.get('stiff'))}; no roll through the gap costs less than "
            f"{_mj(floor['total_mj'])}",
        )
        ff_roll = ((ff_rec or {}).get("energy") or {}).get("by_actuator_mj", {}).get("roll")
        av_roll = ((av_rec or {}).get("energy") or {}).get("by_actuator_mj", {}).get("roll")
        claim(
            "The beams help the force-feedback robot roll: its roll costs less than avoidance's",
            None if ff_roll is None or av_roll is None else bool(ff_roll < av_roll),
            f"roll actuator on stiff beams: force_feedback {_mj(ff_roll)}, avoid {_mj(av_roll)}",
        )
        about = _close(ff.get("flimsy"), t4["push"].get("flimsy"), rel=0.25) and (
            ff.get("flimsy") is not None
            and av.get("flimsy") is not None
            and ff["flimsy"] < av["flimsy"]
        )
        claim(
            "On flimsy beams force feedback costs about what pushing costs (within 25%) and less "
            "than avoidance",
            about,
            f"force_feedback {_mj(ff.get('flimsy'))} (mode {ff.get('flimsy_mode')}) vs push "
            f"{_mj(t4['push'].get('flimsy'))}, avoid {_mj(av.get('flimsy'))}",
        )
    osc = results.get("table1", []) + results.get("table2", [])
    if osc:
        errs = np.array([rel_errors(r) for r in osc], dtype=float).ravel()
        frac = float(np.mean(errs < 0.05))
        claim(
            "Estimation error < 5% in at least 90% of oscillation trials (tables 1-2)",
            frac >= 0.9,
            f"{100 * frac:.0f}% of {errs.size} estimates (k1 and k2 of {len(osc)} trials) below 5%",
        )
    if "fig6" in results:
        rows = estimation_table(results["fig6"], "amplitude_mm")
        worst = max(r["mean_err_pct"] for r in rows)
        claim(
            "With position-sensing error the estimation error stays < 15%",
            worst < 15,
            "mean error by amplitude: "
            + ", ".join(f"{r['amplitude_mm']:g} mm {r['mean_err_pct']:.1f}%" for r in rows),
        )
        if len(rows) >= 2:
            claim(
                "With position-sensing error the error grows with oscillation amplitude",
                rows[-1]["mean_err_pct"] > rows[0]["mean_err_pct"],
                f"{rows[0]['mean_err_pct']:.1f}% at {rows[0]['amplitude_mm']:g} mm, "
                f"{rows[-1]['mean_err_pct']:.1f}% at {rows[-1]['amplitude_mm']:g} mm",
            )
    if "table3" in results:
        rows = {
            r["sensing_time_ms"]: r for r in estimation_table(results["table3"], "sensing_time_ms")
        }
        if {25, 50, 100, 200} <= set(rows):
            s = {t: rows[t]["sum_err_pct"] for t in rows}
            falls = s[25] > s[50]
            flat = min(s[100], s[200]) > s[50] - 2.0
            claim(
                "Estimation error falls with sensing time until about 50 ms, then no longer much",
                falls and flat,
                "e1 + e2: " + ", ".join(f"{t} ms {v:.1f}%" for t, v in sorted(s.items())),
            )
    if "fig8" in results:
        from sim.studies import FIG8_PAPER_DELAYS_MS

        pts = sorted(
            (
                r["labels"]["delay_ms"],
                r["energy"]["total_mj"] if r.get("energy") else math.nan,
                r["outcome"],
            )
            for r in results["fig8"]
        )
        paper_pts = [p for p in pts if p[0] in FIG8_PAPER_DELAYS_MS]
        energies = [p[1] for p in paper_pts]
        claim(
            "Energy cost rises with sensorimotor delay (and every run traverses)",
            all(b > a for a, b in zip(energies, energies[1:], strict=False))
            and all(p[2] == "traversed" for p in paper_pts),
            ", ".join(f"{d} ms {e:.1f} mJ ({o})" for d, e, o in paper_pts),
        )
    if k0 is not None:
        num = k0.get("numeric")
        claim(
            "The critical stiffness separates flimsy (0.01) from stiff (0.2) beams",
            None if num is None else bool(0.01 < num < 0.2),
            f"closed form {k0['closed_form']:.4f}, landscape crossing "
            f"{'n/a' if num is None else f'{num:.4f}'} N m/rad",
        )
    return claims


def _mj(v) -> str:
    return "n/a" if v is None or (isinstance(v, float) and math.isnan(v)) else f"{v:.1f} mJ"


def _ratio(a, b) -> float:
    return a / b if a is not None and b else math.nan


def _close(a, b, *, rel: float) -> bool:
    return a is not None and b is not None and abs(a - b) <= rel * max(abs(a), abs(b))


def main(args) -> int:
    from sim.report import write_report

    names = expand(args.studies)
    workers = args.workers or os.cpu_count() or 1
    t0 = time.perf_counter()
    print(f"reproducing {', '.join(names)} on {workers} worker processes", file=sys.stderr)
    results = run_studies(names, workers=workers, trials=args.trials)
    k0 = critical_stiffness() if "k0" in names else None
    claims = verdicts(results, k0)
    wall = time.perf_counter() - t0
    out = write_report(
        args.out,
        results=results,
        k0=k0,
        claims=claims,
        wall_s=wall,
        workers=workers,
        paper=paper_values(),
    )
    held = sum(c["verdict"] == "holds" for c in claims)
    verdict = f"{held}/{len(claims)} claims hold" if claims else "no paper claims in these studies"
    print(f"{verdict}; report: {out} ({wall:.1f} s wall)", file=sys.stderr)
    return 0
