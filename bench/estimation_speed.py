"""Stiffness estimation (eq 5): the direct convex solve vs the paper's 100-start Nelder-Mead.

Both methods run on the same sensed data; the script prints each one's k-hat, objective e(k-hat),
solve time, and the speed ratio (goal: direct >= 100x faster with an objective no worse).

Sections:
* synthetic: forces from the contact model itself (planner.contact) plus seeded Gaussian noise,
  for several sensing times, noise levels, stiffness pairs and the y_zero position error.
* MuJoCo: the samples the force-feedback strategy senses in a real run (sim.probe.sensed_window),
  without oscillation, with oscillation, and with the y_zero position error.

Run: .venv/bin/python bench/estimation_speed.py
"""

from __future__ import annotations

import math
import statistics
from typing import Any

import numpy as np

from planner.contact import PositionError, contact_model, touching_deflection
from planner.estimation import Estimate, estimate
from planner.params import BodyParams

RATE_HZ = 40.0
SPEED = 0.05  # v_X, m/s
DIRECT_REPEATS = 200
NELDER_MEAD_REPEATS = 3


def compare(
    A: np.ndarray,
    b: np.ndarray,
    F_sensed: np.ndarray,
    *,
    label: str,
    k_true: tuple[float, float] | None = None,
    seed: int = 0,
) -> dict[str, float]:
    """Run both methods on one data set (A (N, 3, 2), b and F_sensed (N, 3)); print one row.

    Times are medians over repeated solves (direct: DIRECT_REPEATS, Nelder-Mead:
    NELDER_MEAD_REPEATS, each with a fresh generator seeded ``seed``). Returns the figures.
    """
    # Objectives are compared as evaluated; differences of ~1e-14 relative are rounding (the
    # projected gradient shows which k-hat is the minimum).
    direct_runs = [estimate(A, b, F_sensed, method="direct") for _ in range(DIRECT_REPEATS)]
    nm_runs = [
        estimate(A, b, F_sensed, method="nelder_mead", rng=np.random.default_rng(seed))
        for _ in range(NELDER_MEAD_REPEATS)
    ]
    direct, nelder_mead = direct_runs[0], nm_runs[0]
    direct_s = statistics.median(r.solve_s for r in direct_runs)
    nm_s = statistics.median(r.solve_s for r in nm_runs)
    worse = (direct.residual - nelder_mead.residual) / max(nelder_mead.residual, 1e-300)
    row = {
        "direct_s": direct_s,
        "nelder_mead_s": nm_s,
        "speedup": nm_s / direct_s,
        "objective_rel_diff": worse,
    }
    print(f"\n{label}  (N = {direct.samples}, contact samples per beam {direct.contact_samples})")
    for name, result, seconds in (("direct", direct, direct_s), ("nelder_mead", nelder_mead, nm_s)):
        kkt = _projected_gradient(A, b, F_sensed, result.k)
        print("  " + _describe(name, result, seconds, k_true) + f"  |proj. grad| = {kkt:.1e}")
    print(
        f"  speed ratio nelder_mead/direct = {row['speedup']:7.0f}x   "
        f"objective (direct - NM)/NM = {worse:+.2e}   "
        f"[{'ok' if row['speedup'] >= 100 and worse <= 1e-12 else 'GOAL MISSED'}]"
    )
    return row


def _projected_gradient(
    A: np.ndarray, b: np.ndarray, F: np.ndarray, k: np.ndarray, bounds=(0.0, 5.0)
) -> float:
    """Norm of eq 5's gradient projected on the box at k (0 at the exact minimum), N/(N m/rad).

    NaN where e is not differentiable: a residual vanishes (the data fit the model exactly).
    """
    res = F - b - A @ k
    norms = np.linalg.norm(res, axis=1)
    if np.any(np.isnan(k)) or np.any(norms <= 1e-9 * np.linalg.norm(F, axis=1).mean()):
        return float("nan")
    g = -np.einsum("nji,nj->i", A, res / norms[:, None])
    g = np.where((k <= bounds[0]) & (g > 0), 0.0, g)
    g = np.where((k >= bounds[1]) & (g < 0), 0.0, g)
    return float(np.linalg.norm(g))


def _describe(name: str, result: Estimate, seconds: float, k_true) -> str:
    text = (
        f"{name:<12} k-hat = ({result.k1:.6f}, {result.k2:.6f})  e = {result.residual:.10e} N  "
        f"time = {seconds * 1e3:9.3f} ms  evaluations = {result.evaluations}"
    )
    if k_true is not None:
        rel = result.relative_error(k_true)
        text += f"  rel. error = ({rel[0]:.2%}, {rel[1]:.2%})"
    return text


def synthetic_data(
    *,
    sensing_time: float,
    k_true: tuple[float, float],
    noise: float,
    seed: int,
    lateral_amplitude: float = 2e-3,
    lateral_frequency: float = 2.0,
    position_error: PositionError = "none",
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(A, b, F_sensed) of the body pushing into the beams for ``sensing_time`` s at 40 Hz.

    Lateral triangle oscillation (amplitude, frequency), 0.5 mm vertical jitter, roll and pitch of
    a few degrees; theta where each plate touches the body; F from the exact-pose model at k_true
    plus Gaussian noise of ``noise`` N per component; A, b from the model with ``position_error``.
    """
    rng = np.random.default_rng(seed)
    body = BodyParams()
    n = max(2, round(sensing_time * RATE_HZ))
    t = np.arange(n) / RATE_HZ
    triangle = 2 / math.pi * np.arcsin(np.sin(2 * math.pi * lateral_frequency * t))
    phase = rng.uniform(-math.pi, math.pi, 3)
    pose = np.stack(
        [
            rng.uniform(-0.03, 0.01) + SPEED * t,
            lateral_amplitude * triangle,
            body.centre_height + 5e-4 * np.sin(2 * math.pi * 3 * t + phase[0]),
            math.radians(3) * np.sin(2 * math.pi * 1.5 * t + phase[1]),
            math.radians(3) * np.sin(2 * math.pi * 1.0 * t + phase[2]),
        ],
        axis=-1,
    )
    theta = touching_deflection(pose)
    omega = np.gradient(theta, 1 / RATE_HZ, axis=0)
    truth = contact_model(pose, theta, omega)
    F = truth.force(np.array(k_true)) + rng.normal(0.0, noise, (n, 3))
    model = contact_model(pose, theta, omega, position_error=position_error)
    return model.A, model.b, F


def synthetic_section() -> list[dict[str, float]]:
    print("== synthetic data (contact model + noise)")
    y_zero: dict[str, Any] = dict(
        lateral_amplitude=3e-3, lateral_frequency=6.0, position_error="y_zero"
    )
    cases: list[
        tuple[str, float, tuple[float, float], float, dict[str, Any]]
    ] = [  # (label, sensing time s, k_true, noise N, other options)
        ("clean", 0.1, (0.5, 0.5), 0.0, {}),
        ("noisy", 0.1, (0.5, 0.5), 0.02, {}),
        ("noisy", 0.2, (0.2, 1.5), 0.02, {}),
        ("noisy", 1.0, (3.0, 0.05), 0.05, {}),
        ("noisy", 0.025, (0.5, 0.5), 0.02, {}),
        ("y_zero, lateral 3 mm at 6 Hz", 0.1, (0.5, 0.5), 0.01, y_zero),
    ]
    rows = []
    for seed, (name, sensing_time, k_true, noise, options) in enumerate(cases):
        A, b, F = synthetic_data(
            sensing_time=sensing_time, k_true=k_true, noise=noise, seed=seed, **options
        )
        label = f"{name}: T_s = {sensing_time} s, k = {k_true}, noise {noise} N"
        rows.append(compare(A, b, F, label=label, k_true=k_true, seed=seed))
    return rows


def summary(rows: list[dict[str, float]]) -> None:
    speedups = [r["speedup"] for r in rows]
    worst = max(r["objective_rel_diff"] for r in rows)
    print(
        f"\nsummary over {len(rows)} data sets: speed ratio min {min(speedups):.0f}x, "
        f"median {statistics.median(speedups):.0f}x; worst (direct - NM)/NM objective {worst:+.2e}"
    )


def mujoco_section() -> list[dict[str, float]]:
    from sim.config import BeamsConfig, OscillationConfig, RunConfig, SensingConfig
    from sim.probe import sensed_window

    print("\nMuJoCo: forces sensed in the simulation, k = (0.5, 0.5)")
    rows = []
    cases: tuple[tuple[str, OscillationConfig, PositionError], ...] = (
        ("no oscillation, T_s = 0.1 s", OscillationConfig(), "none"),
        ("A = 2 mm, f = 4 Hz + vertical", OscillationConfig(2.0, 4.0, True), "none"),
        ("y_zero, A = 3 mm, f = 6 Hz", OscillationConfig(3.0, 6.0, True), "y_zero"),
    )
    for label, oscillation, error in cases:
        config = RunConfig(
            beams=BeamsConfig(k1=0.5, k2=0.5),
            oscillation=oscillation,
            sensing=SensingConfig(position_error=error),
            seed=1,
        )
        w = sensed_window(config)
        model = contact_model(w["pose"], w["theta"], w["omega"], position_error=error)
        rows.append(compare(model.A, model.b, w["force"], label=label, k_true=(0.5, 0.5)))
    return rows


def force_feedback_run_time() -> None:
    from sim.config import BeamsConfig, RunConfig
    from sim.run import simulate

    print("\nwhole force-feedback runs (warm geometry cache), k = 0.2 stiff / 0.01 flimsy")
    for k in (0.2, 0.01):
        config = RunConfig(strategy="force_feedback", beams=BeamsConfig(k1=k, k2=k))
        simulate(config)  # warm the cache and imports
        walls = [simulate(config) for _ in range(3)]
        r = walls[-1]
        wall = statistics.median(x.wall_s for x in walls)
        plan = r.extras.get("plan_wall_s") or 0.0
        print(
            f"  k = {k:<5} {r.outcome:>9}, mode {r.mode}: wall {wall:.2f} s (planning {plan:.2f} s)"
            f" for {r.sim_time_s:.2f} s simulated  (goal < 2 s)"
        )


def main() -> None:
    rows = synthetic_section()
    rows += mujoco_section()
    summary(rows)
    force_feedback_run_time()


if __name__ == "__main__":
    main()
