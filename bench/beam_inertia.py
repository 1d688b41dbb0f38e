"""How far eq 3's quasi-static beam balance is off in the sensing window, and what adding the
beam's inertia would do to the estimate (a measurement for a possible model option, not a
feature).

Each run of the estimation studies (tables 1-3, fig 6) is rerun with 500 Hz recording; the
samples the strategy senses (40 Hz from first contact, the paper's fixed window) give eq 5's
k-hat as the strategy has it (quasi-static), and with the beams' inertia moment I theta'' added
to b (theta'' from the 500 Hz beam rates, I = m (L^2 + h^2) / 3 about the hinge). Printed side by
side: per study, estimates within 5%, mean and median error, share unobservable; then for the
three last fig6 trials (3 mm) the per-sample I theta'' / (k theta) of beam 1.

    .venv/bin/python bench/beam_inertia.py
"""

from __future__ import annotations

import dataclasses
from concurrent.futures import ProcessPoolExecutor
from multiprocessing import get_context

import numpy as np

from planner.contact import DEFAULT_RULE, contact_model
from planner.estimation import estimate
from planner.params import BeamParams
from sim.run import simulate
from sim.sensing import sensing_samples
from sim.studies import get_study

STUDIES = ("table1", "table2", "fig6", "table3")


def _estimates(args: tuple[str, dict]) -> tuple[str, list[float], list[float], list[float]]:
    """(study, quasi-static errors, with-inertia errors, I theta'' / (k theta) of beam 1)."""
    from sim.config import RunConfig

    name, config_dict = args
    config = RunConfig.from_dict(config_dict)
    beams = BeamParams()
    inertia = beams.mass * (beams.length**2 + beams.thickness**2) / 3
    result = simulate(config.replace(record_hz=500.0))
    s, t0 = result.series, result.first_contact_s
    t = s["t_s"]
    n = sensing_samples(config.sensing)
    idx = [int(np.searchsorted(t, t0 + i / config.sensing.rate_hz - 1e-9)) for i in range(n)]
    pose = np.stack([s["x_m"], s["y_m"], s["z_m"], s["roll_rad"], s["pitch_rad"]], 1)[idx]
    theta = np.stack([s["theta1_rad"], s["theta2_rad"]], 1)
    omega = np.stack([s["omega1_rad_s"], s["omega2_rad_s"]], 1)
    accel = np.gradient(omega, t, axis=0)[idx]
    theta, omega = theta[idx], omega[idx]
    force = np.asarray(s["force_total_n"])[idx]
    error = config.sensing.position_error
    rule = DEFAULT_RULE
    if error == "y_zero":  # as the strategy does: a loose gap for every beam
        rule = dataclasses.replace(DEFAULT_RULE, tolerance=DEFAULT_RULE.deflected_tolerance)
    model = contact_model(pose, theta, omega, position_error=error, rule=rule)
    quasi = estimate(model.A, model.b, force)
    # A's column j is -theta_j n_j / lever_j: the same direction carries -I theta''_j / lever_j
    b = model.b.copy()
    for j in range(2):
        th = theta[:, j]
        unit = np.divide(
            model.A[:, :, j],
            -th[:, None],
            out=np.zeros_like(model.A[:, :, j]),
            where=np.abs(th)[:, None] > 1e-9,
        )
        b += -(inertia * accel[:, j])[:, None] * unit
    dynamic = estimate(model.A, b, force)
    k = (config.beams.k1, config.beams.k2)
    ratio = inertia * accel[:, 0] / np.maximum(k[0] * np.abs(theta[:, 0]), 1e-12)
    return (
        name,
        [float(x) for x in quasi.relative_error(k)],
        [float(x) for x in dynamic.relative_error(k)],
        ratio.tolist(),
    )


def main() -> None:
    jobs = [(name, run.config.to_dict()) for name in STUDIES for run in get_study(name).runs]
    print(f"{len(jobs)} runs of {', '.join(STUDIES)}, on 2 processes ...")
    with ProcessPoolExecutor(max_workers=2, mp_context=get_context("spawn")) as pool:
        rows = list(pool.map(_estimates, jobs))
    print(
        f"{'study':8} {'model':14} {'within 5%':>9} {'mean err':>9} {'median':>7} "
        f"{'unobservable':>12}"
    )
    for name in (*STUDIES, "all"):
        group = [r for r in rows if name in ("all", r[0])]
        for col, label in ((1, "quasi-static"), (2, "+ inertia")):
            e = np.array([r[col] for r in group], dtype=float).ravel()
            print(
                f"{name:8} {label:14} {100 * np.mean(e < 0.05):8.1f}% {100 * np.nanmean(e):8.1f}% "
                f"{100 * np.nanmedian(e):6.1f}% {100 * np.mean(np.isnan(e)):11.0f}%"
            )
    print("\nI theta'' / (k theta), beam 1, at the five samples of the last fig6 runs (3 mm):")
    for r in [r for r in rows if r[0] == "fig6"][-3:]:
        print("  " + " ".join(f"{x:6.2f}" for x in r[3]))
    print(
        "(the first sample is the contact instant: an impact, where the beam's inertia dominates)"
    )


if __name__ == "__main__":
    main()
