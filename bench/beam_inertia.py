"""How far eq 3's quasi-static beam balance is off in the sensing window, and what adding the
beam's inertia would do to the estimate (a measurement for a possible model option, not a
feature).

For some fig6 trials (Y assumed 0, 6 Hz lateral oscillation) it reruns the force-feedback run with
500 Hz recording, takes the five 40 Hz samples the strategy senses from first contact, and
prints side by side: k-hat and residual of eq 5 as the strategy has it (quasi-static), and with
the beams' inertia moment I theta'' added to b (theta'' from the 500 Hz beam rates, I = m (L^2 +
h^2) / 3 about the hinge), plus I theta'' / (k theta) per sample.

    .venv/bin/python bench/beam_inertia.py
"""

from __future__ import annotations

import dataclasses

import numpy as np

from planner.contact import DEFAULT_RULE, contact_model
from planner.estimation import estimate
from planner.params import BeamParams
from sim.run import simulate
from sim.sensing import sensing_samples
from sim.studies import get_study

TRIALS = (
    {"amplitude_mm": 3.0, "trial": 3},
    {"amplitude_mm": 2.0, "trial": 1},
    {"amplitude_mm": 3.0, "trial": 0},
)


def main() -> None:
    beams = BeamParams()
    inertia = beams.mass * (beams.length**2 + beams.thickness**2) / 3
    study = get_study("fig6")
    loose = dataclasses.replace(DEFAULT_RULE, tolerance=DEFAULT_RULE.deflected_tolerance)
    print(f"beam moment of inertia about the hinge I = {inertia:.2e} kg m^2")
    print(
        f"{'trial':34} {'k1 qs':>7} {'k2 qs':>7} {'res qs':>7} {'k1 +I':>7} {'k2 +I':>7} "
        f"{'res +I':>7}   I theta'' / (k theta) at the samples, beam 1"
    )
    for labels in TRIALS:
        config = next(r.config for r in study.runs if r.labels == labels)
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
        model = contact_model(pose, theta, omega, position_error="y_zero", rule=loose)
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
        k = config.beams.k1
        ratio = inertia * accel[:, 0] / np.maximum(k * np.abs(theta[:, 0]), 1e-12)
        print(
            f"{str(labels):34} {quasi.k1:7.3f} {quasi.k2:7.3f} {quasi.residual:7.3f} "
            f"{dynamic.k1:7.3f} {dynamic.k2:7.3f} {dynamic.residual:7.3f}   "
            + " ".join(f"{r:6.2f}" for r in ratio)
        )
    print("(true k = 0.5 for both beams; qs: eq 3 as the strategy uses it; +I: with inertia)")


if __name__ == "__main__":
    main()
