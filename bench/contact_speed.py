"""The eq 7 feed-forward's contact model, one sample per call as force feedback's tracker asks:
the array model (``contact_model``, one sample), the same vectorised over 1000 samples (per
sample: what batching would buy, were the samples known ahead), and the scalar one
(``contact_load``, and the ``SampleContact`` it calls, bound once as the tracker holds it); CPU microseconds per sample, and the scalar path's largest difference from
the array model's force and torque over random states near and in contact.
Usage: .venv/bin/python bench/contact_speed.py
"""

from __future__ import annotations

import time

import numpy as np

from planner.contact import contact_load, contact_model, sample_contact
from planner.params import BodyParams

K = (0.2, 0.05)


def states(n: int, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    pose = np.stack(
        [
            rng.uniform(-0.15, 0.06, n),
            rng.uniform(-0.02, 0.02, n),
            BodyParams().centre_height + rng.uniform(-0.01, 0.02, n),
            rng.uniform(-0.8, 0.8, n),
            rng.uniform(-0.5, 0.5, n),
        ],
        axis=-1,
    )
    return pose, rng.uniform(0.0, 1.3, (n, 2)), rng.uniform(-2.0, 2.0, (n, 2))


def per_call_us(fn, n: int) -> float:
    t0 = time.process_time()
    for i in range(n):
        fn(i)
    return 1e6 * (time.process_time() - t0) / n


def main() -> None:
    rng = np.random.default_rng(0)
    pose, theta, omega = states(2000, rng)
    lists = (pose.tolist(), theta.tolist(), omega.tolist())

    def array_one(i: int) -> None:
        m = contact_model(pose[i : i + 1], theta[i : i + 1], omega[i : i + 1])
        m.force(K), m.torque(K)

    def scalar_one(i: int) -> None:
        contact_load(tuple(lists[0][i]), tuple(lists[1][i]), tuple(lists[2][i]), K)

    bound = sample_contact()

    def bound_one(i: int) -> None:
        bound(tuple(lists[0][i]), tuple(lists[1][i]), tuple(lists[2][i]), K)

    t0 = time.process_time()
    m = contact_model(pose[:1000], theta[:1000], omega[:1000])
    m.force(K), m.torque(K)
    batched = 1e6 * (time.process_time() - t0) / 1000
    print(f"{'contact model, one sample per call':44}{per_call_us(array_one, 500):9.1f} us")
    print(f"{'the same vectorised over 1000 (per sample)':44}{batched:9.1f} us")
    print(f"{'contact_load, scalar, one sample':44}{per_call_us(scalar_one, 2000):9.1f} us")
    print(f"{'SampleContact, bound once, one sample':44}{per_call_us(bound_one, 2000):9.1f} us")
    model = contact_model(pose, theta, omega)
    force, torque = model.force(K), model.torque(K)
    loads = [contact_load(tuple(p), tuple(t), tuple(w), K) for p, t, w in zip(*lists, strict=True)]
    df = np.abs(np.array([ld.force for ld in loads]) - force).max()
    dt = np.abs(np.array([ld.torque for ld in loads]) - torque).max()
    n_contact = int(model.contact.any(axis=1).sum())
    print(
        f"scalar vs array over {len(pose)} states ({n_contact} in contact): largest difference "
        f"{df:.2e} N in force, {dt:.2e} N m in torque (largest force {np.abs(force).max():.2f} N)"
    )


if __name__ == "__main__":
    main()
