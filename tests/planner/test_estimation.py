"""Stiffness estimation (eq 5): recovery from the model's forces, agreement, global optimality."""

from __future__ import annotations

import functools
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from planner.contact import ContactModel, contact_model, touching_deflection
from planner.estimation import METHODS, Estimate, estimate, objective
from planner.params import BeamParams, BodyParams

BODY = BodyParams()
BEAMS = BeamParams()
RATE_HZ = 40.0


@functools.cache
def approach(seed: int = 0, samples: int = 8, y_offset: float = 0.0) -> ContactModel:
    """Sensed samples of the body pushing into the beams at 0.05 m/s, sampled at 40 Hz.

    X starts in [-0.03, 0.01] m; lateral and vertical jitter of a few mm and roll and pitch of a
    few degrees; theta is where each plate touches the body, omega its finite-difference rate.
    """
    rng = np.random.default_rng(seed)
    t = np.arange(samples) / RATE_HZ
    x = rng.uniform(-0.03, 0.01) + 0.05 * t
    phase = rng.uniform(-math.pi, math.pi, 4)
    pose = np.stack(
        [
            x,
            y_offset + 2e-3 * np.sin(2 * math.pi * 2 * t + phase[0]),
            BODY.centre_height + 5e-4 * np.sin(2 * math.pi * 3 * t + phase[1]),
            math.radians(3) * np.sin(2 * math.pi * 1.5 * t + phase[2]),
            math.radians(3) * np.sin(2 * math.pi * 1.0 * t + phase[3]),
        ],
        axis=-1,
    )
    theta = touching_deflection(pose)
    omega = np.gradient(theta, 1 / RATE_HZ, axis=0)
    return contact_model(pose, theta, omega)


def sensed(model: ContactModel, k: tuple[float, float], *, noise: float, seed: int) -> np.ndarray:
    """Model forces at k plus Gaussian noise (N, per component) from a seeded generator."""
    rng = np.random.default_rng(seed)
    return model.force(np.array(k)) + rng.normal(0.0, noise, (model.samples, 3))


def test_synthetic_samples_are_realistic() -> None:
    model = approach()
    assert model.contact.all()
    assert np.all((model.pose[:, 0] >= -0.03) & (model.pose[:, 0] <= 0.02))
    assert np.all(np.degrees(model.theta) > 5) and np.all(np.degrees(model.theta) < 60)
    assert np.all(model.beam_force(np.array([0.5, 0.5])) > 0)  # the beams push back
    assert not np.allclose(model.theta[:, 0], model.theta[:, 1])  # roll: beams differ


@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize("k_true", [(0.5, 0.5), (0.2, 1.5), (3.0, 0.05), (4.5, 1.0)])
def test_recovers_k_from_the_models_own_forces(method: str, k_true: tuple[float, float]) -> None:
    model = approach()
    F = model.force(np.array(k_true))
    result = estimate(model.A, model.b, F, method=method, rng=np.random.default_rng(1))
    np.testing.assert_allclose(result.k, k_true, atol=1e-6)
    assert result.residual < 1e-6
    assert result.samples == 8 and result.contact_samples == (8, 8)
    assert result.observable == (True, True) and result.method == method
    assert np.all(result.relative_error(k_true) < 1e-5)


@given(k1=st.floats(0.01, 5.0), k2=st.floats(0.01, 5.0), seed=st.integers(0, 3))
@settings(max_examples=40, deadline=None)
def test_direct_recovers_any_k_in_the_box(k1: float, k2: float, seed: int) -> None:
    model = approach(seed)
    result = estimate(model.A, model.b, model.force(np.array([k1, k2])))
    np.testing.assert_allclose(result.k, [k1, k2], atol=1e-9)


@pytest.mark.parametrize("seed", [0, 1, 2, 3])
def test_methods_agree_on_noisy_data(seed: int) -> None:
    model = approach(seed)
    F = sensed(model, (0.5, 0.8), noise=0.02, seed=seed)
    direct = estimate(model.A, model.b, F, method="direct")
    nelder_mead = estimate(
        model.A, model.b, F, method="nelder_mead", rng=np.random.default_rng(seed)
    )
    assert nelder_mead.residual == pytest.approx(direct.residual, rel=1e-6)
    # direct is never worse, up to the rounding of evaluating the objective
    assert direct.residual <= nelder_mead.residual * (1 + 1e-12)
    np.testing.assert_allclose(direct.k, nelder_mead.k, atol=1e-5)
    assert direct.residual == pytest.approx(objective(model.A, model.b, F, direct.k), rel=1e-14)
    assert np.all(np.abs(direct.k - [0.5, 0.8]) < 0.2)  # noise moves k-hat, but not far


@given(
    noise_seed=st.integers(0, 10_000),
    noise=st.sampled_from([1e-3, 0.02, 0.2]),
    truth=st.sampled_from([(1.2, 0.4), (6.5, 0.4), (1.2, -0.3), (7.0, -1.0)]),  # bounds active
    probe=st.lists(st.floats(0.0, 5.0), min_size=2, max_size=2),
)
@settings(max_examples=60, deadline=None)
def test_direct_is_the_global_minimum(
    noise_seed: int, noise: float, truth: tuple[float, float], probe: list[float]
) -> None:
    model = approach(noise_seed % 4)
    F = sensed(model, truth, noise=noise, seed=noise_seed)
    result = estimate(model.A, model.b, F)
    best = result.residual
    assert best <= objective(model.A, model.b, F, np.array(probe)) * (1 + 1e-12)
    # A local minimum in every feasible direction, hence (convexity) the global one. Directional
    # checks hold at kinks too, where a residual vanishes and the gradient says nothing (seen:
    # a residual of 6e-6 N left a gradient of 3e-7 at a true minimum).
    for angle in np.linspace(0, 2 * np.pi, 16, endpoint=False):
        k = np.clip(result.k + 1e-7 * np.array([np.cos(angle), np.sin(angle)]), 0.0, 5.0)
        assert objective(model.A, model.b, F, k) >= best - 1e-12 * max(best, 1e-9)


@pytest.mark.parametrize("seed", [0, 1])
def test_a_kink_minimum_is_found_exactly(seed: int) -> None:
    """Half the samples noise-free, half very noisy: the minimum of the sum of norms (robust,
    like a median) is k_true exactly, where e is not differentiable."""
    model = approach(seed, samples=10)
    F = model.force(np.array([0.5, 0.8]))
    F[5:] += np.random.default_rng(seed).normal(0.0, 0.3, (5, 3))
    direct = estimate(model.A, model.b, F)
    nelder_mead = estimate(model.A, model.b, F, method="nelder_mead", rng=np.random.default_rng(0))
    np.testing.assert_allclose(direct.k, [0.5, 0.8], atol=1e-12)
    assert direct.residual <= nelder_mead.residual * (1 + 1e-12)
    assert nelder_mead.residual == pytest.approx(direct.residual, rel=1e-9)


def test_kink_certificate_accepts_only_a_minimum() -> None:
    from planner.estimation import _certified_kink

    model = approach(0, samples=10)
    F = model.force(np.array([0.5, 0.8]))
    F[2:] += np.array([0.3, 0.2, -0.1])  # a biased majority pulls the minimum off the exact fit
    r, box = F - model.b, (np.zeros(2), np.full(2, 5.0))
    near = np.arange(10) < 2
    assert _certified_kink(model.A, r, near, *box, noise=1e-12) is None
    F[2:5] -= np.array([0.3, 0.2, -0.1])  # now five samples are exact: k_true is the minimum
    near = np.arange(10) < 5
    k = _certified_kink(model.A, F - model.b, near, *box, noise=1e-12)
    assert k is not None
    np.testing.assert_allclose(k, [0.5, 0.8], atol=1e-12)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_a_kink_line_from_one_beam_samples_is_found_exactly(seed: int) -> None:
    """Samples that touch one beam have a rank-1 A_i, and the sensed force shares the model's
    normal, so each is a V-shaped kink along a line k1 = const (seen in MuJoCo's y_zero data).
    With most samples exact on beam 1 the minimum lies on that line; the direct method snaps to
    it and minimises along it instead of shrinking its smoothing stage by stage."""
    model = approach(seed, samples=8)
    A = model.A.copy()
    A[:5, :, 1] = 0.0  # five samples touch beam 1 only
    truth = np.array([0.5, 0.8])
    F = np.einsum("mij,j->mi", A, truth) + model.b
    F[5:] += np.random.default_rng(seed).normal(0.0, 0.05, (3, 3))
    direct = estimate(A, model.b, F)
    nelder_mead = estimate(A, model.b, F, method="nelder_mead", rng=np.random.default_rng(0))
    assert direct.k1 == pytest.approx(0.5, abs=1e-12)
    assert direct.residual <= nelder_mead.residual * (1 + 1e-12)
    assert nelder_mead.residual == pytest.approx(direct.residual, rel=1e-9)
    assert direct.evaluations <= 30


def test_active_bound_both_methods() -> None:
    model = approach(2)
    F = sensed(model, (6.5, 0.3), noise=0.01, seed=5)  # k1 beyond the box of interest
    direct = estimate(model.A, model.b, F)
    nelder_mead = estimate(model.A, model.b, F, method="nelder_mead", rng=np.random.default_rng(0))
    assert direct.k1 == 5.0 and nelder_mead.k1 == pytest.approx(5.0, abs=1e-8)
    assert nelder_mead.residual == pytest.approx(direct.residual, rel=1e-6)
    assert direct.residual <= nelder_mead.residual * (1 + 1e-12)
    # custom bounds
    wide = estimate(model.A, model.b, F, bounds=(0.0, 10.0))
    assert wide.k1 > 5.0 and wide.residual < direct.residual


@pytest.mark.parametrize("method", METHODS)
def test_a_beam_never_in_contact_is_unobservable(method: str) -> None:
    model = approach(0, samples=6, y_offset=BEAMS.centre_y(1))  # nose into beam 1's rear face
    assert model.contact[:, 0].all() and not model.contact[:, 1].any()
    F = model.force(np.array([0.7, 123.0]))  # k2 has no effect on the data
    result = estimate(model.A, model.b, F, method=method, rng=np.random.default_rng(4))
    assert result.observable == (True, False) and result.contact_samples == (6, 0)
    assert result.k1 == pytest.approx(0.7, abs=1e-6) and math.isnan(result.k2)
    assert math.isnan(result.relative_error((0.7, 0.5))[1])
    assert result.as_dict()["k2"] is None


@pytest.mark.parametrize("method", METHODS)
def test_no_contact_at_all(method: str) -> None:
    pose = np.array([[-0.3, 0.0, BODY.centre_height, 0.0, 0.0]] * 3)
    zeros = np.zeros((3, 2))
    model = contact_model(pose, zeros, zeros)
    F = np.random.default_rng(0).normal(0, 0.01, (3, 3))
    result = estimate(model.A, model.b, F, method=method, rng=np.random.default_rng(0))
    assert math.isnan(result.k1) and math.isnan(result.k2)
    assert result.observable == (False, False) and result.samples == 3
    assert result.residual == pytest.approx(np.linalg.norm(F, axis=1).sum(), rel=1e-15)


def test_samples_without_contact_add_their_sensed_norm() -> None:
    model = approach(1)
    F = sensed(model, (0.5, 0.5), noise=0.02, seed=9)
    base = estimate(model.A, model.b, F)
    extra = np.random.default_rng(2).normal(0, 0.05, (3, 3))
    A = np.concatenate([model.A, np.zeros((3, 3, 2))])
    b = np.concatenate([model.b, np.zeros((3, 3))])
    padded = estimate(A, b, np.concatenate([F, extra]))
    np.testing.assert_allclose(padded.k, base.k, atol=1e-12)
    expected = base.residual + np.linalg.norm(extra, axis=1).sum()
    assert padded.residual == pytest.approx(expected, rel=1e-13)
    assert padded.samples == base.samples + 3 and padded.contact_samples == base.contact_samples


def test_nelder_mead_is_reproducible_with_a_seeded_generator() -> None:
    model = approach(3)
    F = sensed(model, (0.3, 0.6), noise=0.05, seed=1)
    runs = [
        estimate(model.A, model.b, F, method="nelder_mead", rng=np.random.default_rng(42))
        for _ in range(2)
    ]
    assert runs[0].k1 == runs[1].k1 and runs[0].k2 == runs[1].k2
    assert runs[0].evaluations == runs[1].evaluations > 100  # 100 starts, each many evaluations


def test_estimate_reports_and_serialises() -> None:
    model = approach()
    result = estimate(model.A, model.b, model.force(np.array([0.5, 0.4])))
    assert isinstance(result, Estimate) and result.solve_s > 0
    with pytest.raises(AttributeError):
        result.k1 = 1.0  # type: ignore[misc]  # writing a frozen field is what is tested
    np.testing.assert_allclose(result.relative_error((0.4, 0.5)), [0.25, 0.2], rtol=1e-8)
    assert set(result.as_dict()) == {"k1", "k2", "method", "residual", "samples", "solve_s"}
    with pytest.raises(ValueError, match="k_true must be two positive stiffnesses"):
        result.relative_error((0.0, 0.5))


def test_y_zero_estimate_degrades_gracefully() -> None:
    """Data sensed at Y != 0, model assuming Y = 0 (section 2.4.2): biased but sensible k-hat."""
    truth = approach(0, y_offset=2e-3)
    F = truth.force(np.array([0.5, 0.5]))
    y_zero = contact_model(
        truth.pose, truth.theta, truth.omega, position_error="y_zero"
    )  # same sensed data, wrong Y
    exact = estimate(truth.A, truth.b, F)
    biased = estimate(y_zero.A, y_zero.b, F)
    assert np.all(exact.relative_error((0.5, 0.5)) < 1e-9)
    error = biased.relative_error((0.5, 0.5))
    assert np.all(error > 1e-6) and np.all(error < 0.5)
    assert biased.residual > 1e-4


def test_errors_name_what_was_passed() -> None:
    model = approach()
    A, b, F = model.A, model.b, model.force(np.array([0.5, 0.5]))
    with pytest.raises(ValueError, match="method must be one of .* got 'fminsearch'"):
        estimate(A, b, F, method="fminsearch")  # type: ignore[arg-type]  # the bad name is the test
    with pytest.raises(ValueError, match="needs rng, a numpy.random.Generator; got None"):
        estimate(A, b, F, method="nelder_mead")
    with pytest.raises(ValueError, match=r"A must have shape \(N, 3, 2\), got \(8, 2, 3\)"):
        estimate(np.swapaxes(A, 1, 2), b, F)
    with pytest.raises(ValueError, match=r"F_sensed must have shape \(N, 3\) = \(8, 3\)"):
        estimate(A, b, F[:5])
    with pytest.raises(ValueError, match="F_sensed must be finite, got 1 bad"):
        estimate(A, b, np.where(np.arange(24).reshape(8, 3) == 4, np.nan, F))
    with pytest.raises(ValueError, match=r"bounds must be finite with lower < upper, got \(5, 0\)"):
        estimate(A, b, F, bounds=(5, 0))
