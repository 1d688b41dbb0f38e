"""The contact physics model (eqs 3-4) against independent geometry and the torque balance."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.optimize import lsq_linear

from planner.contact import (
    DEFAULT_RULE,
    FACE,
    INNER_EDGE,
    ContactRule,
    SampleContact,
    contact_geometry,
    contact_load,
    contact_model,
    sample_contact,
    touching_deflection,
)
from planner.params import GRAVITY, BeamParams, BodyParams

BODY = BodyParams()
BEAMS = BeamParams()


def realistic_poses(rng: np.random.Generator, n: int) -> np.ndarray:
    """Body approaching and pushing the beams: X in [-0.03, 0.02] m, Z ~ H_o, small Y/roll/pitch."""
    return np.stack(
        [
            rng.uniform(-0.03, 0.02, n),
            rng.uniform(-2e-3, 2e-3, n),
            BODY.centre_height + rng.uniform(-5e-4, 5e-4, n),
            np.radians(rng.uniform(-4, 4, n)),
            np.radians(rng.uniform(-4, 4, n)),
        ],
        axis=-1,
    )


# --- independent geometry: the plate is a box, the body an ellipsoid; no code from planner.contact


def _rx(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])


def _ry(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])


def plate_depth(pose: np.ndarray, theta: float, beam: int) -> tuple[float, np.ndarray]:
    """min over the plate of the ellipsoid's quadratic form |D^-1 R^T (x - p)|^2 (< 1: overlap).

    Exact, by bounded least squares over the plate box in beam coordinates. Returns the minimum
    and the world point of the plate where it is attained.
    """
    rot = _rx(pose[3]) @ _ry(pose[4])
    hinge = np.array([BEAMS.hinge_x, BEAMS.centre_y(beam), 0.0])
    semi = np.array(BODY.semi_axes)
    m = (rot.T @ _ry(theta)) / semi[:, None]
    v = rot.T @ (hinge - pose[:3]) / semi
    lower = [-BEAMS.thickness / 2, -BEAMS.width / 2, 0.0]
    upper = [BEAMS.thickness / 2, BEAMS.width / 2, BEAMS.length]
    q = lsq_linear(m, -v, bounds=(lower, upper), method="bvls", tol=1e-15).x
    return float(np.sum((m @ q + v) ** 2)), hinge + _ry(theta) @ q


def touching_angle_independent(pose: np.ndarray, beam: int) -> float:
    """Largest theta at which the plate still touches the body: scan, then bisection."""
    grid = np.radians(np.arange(0.0, 89.5, 1.0))
    overlapping = [plate_depth(pose, th, beam)[0] < 1 for th in grid]
    if not any(overlapping):
        return 0.0
    last = max(i for i, o in enumerate(overlapping) if o)
    lo, hi = grid[last], grid[last + 1]
    for _ in range(45):
        mid = 0.5 * (lo + hi)
        lo, hi = (lo, mid) if plate_depth(pose, mid, beam)[0] >= 1 else (mid, hi)
    return hi


def implicit_gradient(point: np.ndarray, pose: np.ndarray, step: float = 1e-7) -> np.ndarray:
    """Central-difference gradient of the body's implicit function at a world point."""
    rot = _rx(pose[3]) @ _ry(pose[4])
    semi = np.array(BODY.semi_axes)

    def level(x: np.ndarray) -> float:
        return float(np.sum((rot.T @ (x - pose[:3]) / semi) ** 2))

    eye = np.eye(3) * step
    return np.array([(level(point + e) - level(point - e)) / (2 * step) for e in eye])


# --- tests


@pytest.fixture(scope="module")
def approach() -> tuple[np.ndarray, np.ndarray]:
    """Six realistic poses and the beam angles at which each plate touches the body."""
    pose = realistic_poses(np.random.default_rng(7), 6)
    return pose, touching_deflection(pose)


def test_touching_angle_and_point_match_independent_geometry(approach) -> None:
    pose, theta = approach
    geometry = contact_geometry(pose, theta)
    for n in range(pose.shape[0]):
        for j, beam in enumerate((1, 2)):
            expected = touching_angle_independent(pose[n], beam)
            assert expected > math.radians(5)  # the poses really push the beams
            assert theta[n, j] == pytest.approx(expected, abs=1e-7)
            depth, plate_point = plate_depth(pose[n], theta[n, j], beam)
            assert depth == pytest.approx(1.0, abs=1e-6)  # touching, not overlapping
            np.testing.assert_allclose(geometry.point[n, j], plate_point, atol=2e-5)
            assert abs(geometry.gap[n, j]) < 1e-7


def test_contact_normal_is_the_ellipsoid_normal(approach) -> None:
    pose, theta = approach
    geometry = contact_geometry(pose, theta)
    rng = np.random.default_rng(3)
    semi = np.array(BODY.semi_axes)
    for n in range(pose.shape[0]):
        rot = _rx(pose[n, 3]) @ _ry(pose[n, 4])
        for j in range(2):
            point, normal = geometry.point[n, j], geometry.normal[n, j]
            local = rot.T @ (point - pose[n, :3])
            assert np.sum((local / semi) ** 2) == pytest.approx(1.0, abs=1e-12)  # on the surface
            assert np.linalg.norm(normal) == pytest.approx(1.0, abs=1e-12)
            # Tangent vectors: chords to nearby surface points, which vanish on the normal to O(h).
            for h in (1e-4, 1e-5):
                for _ in range(3):
                    other = local + h * rng.normal(size=3)
                    other /= np.linalg.norm(other / semi)  # back onto the surface
                    chord = rot @ (other - local)
                    assert abs(chord @ normal) / np.linalg.norm(chord) < 20 * h / BODY.c
            gradient = implicit_gradient(point, pose[n])
            np.testing.assert_allclose(normal, gradient / np.linalg.norm(gradient), atol=1e-6)
            assert normal[0] > 0  # it pushes the beam forward
            # Edge contact: the force is perpendicular to the plate's edge (frictionless).
            if geometry.feature[n, j] == INNER_EDGE:
                edge = np.array([math.sin(theta[n, j]), 0.0, math.cos(theta[n, j])])
                assert abs(edge @ normal) < 1e-9


def _torque_residual(model, k: np.ndarray) -> np.ndarray:
    """Eq 3 left-hand side per sample and beam, computed from scratch: (r x F)_y - k theta - ..."""
    hinge = np.array([[BEAMS.hinge_x, BEAMS.centre_y(i), 0.0] for i in (1, 2)])
    r = model.geometry.point - hinge[None]
    on_beam = -model.force_on_body(k)  # the force of the body on the beam
    moment = np.cross(r, on_beam)[..., 1]
    weight = 0.5 * BEAMS.mass * GRAVITY * BEAMS.length * np.sin(model.theta)
    return moment - k * model.theta - BEAMS.damping * model.omega + weight


@given(
    seed=st.integers(0, 2**32 - 1),
    k1=st.floats(0.01, 5.0),
    k2=st.floats(0.01, 5.0),
)
@settings(max_examples=15, deadline=None)
def test_model_force_satisfies_the_torque_balance(seed: int, k1: float, k2: float) -> None:
    rng = np.random.default_rng(seed)
    pose = realistic_poses(rng, 5)
    theta = touching_deflection(pose)
    omega = rng.uniform(-0.5, 1.0, theta.shape)
    model = contact_model(pose, theta, omega)
    assert model.contact.all()
    k = np.array([k1, k2])
    assert np.max(np.abs(_torque_residual(model, k))) < 1e-12
    # The total is the sum of both beams' forces, and is affine in k.
    np.testing.assert_allclose(model.force(k), model.force_on_body(k).sum(axis=1), atol=1e-12)
    np.testing.assert_allclose(
        model.force(k), model.A @ k + model.b, atol=1e-12
    )  # and F(0) = b carries only damping and beam weight
    f = model.beam_force(k)
    on_beam = -model.force_on_body(k)
    np.testing.assert_allclose(on_beam, f[..., None] * model.geometry.normal, atol=1e-12)
    # The body is pushed back (-X) when it pushes the beams forward at these stiffnesses.
    if np.all(f > 0):
        assert np.all(model.force(k)[:, 0] < 0)


def test_damping_opposes_the_beam_motion(approach) -> None:
    pose, theta = approach
    still = contact_model(pose, theta, np.zeros_like(theta))
    tipping = contact_model(pose, theta, np.full_like(theta, 0.5))
    k = np.array([0.5, 0.5])
    assert np.all(tipping.beam_force(k) > still.beam_force(k))  # more push to tip a moving beam


def test_no_contact_when_far_from_the_beams() -> None:
    pose = np.array(
        [
            [-0.30, 0.0, BODY.centre_height, 0.0, 0.0],
            [-0.13, 0.0, BODY.centre_height, 0.0, 0.0],  # the run's start: 2 cm short
            [-0.09, 0.001, BODY.centre_height, 0.05, -0.05],
            [0.0, 0.0, 0.4, 0.0, 0.0],  # far above the beams
        ]
    )
    theta = np.zeros((4, 2))
    model = contact_model(pose, theta, theta)
    assert not model.contact.any() and not model.touching.any()
    assert np.all(model.geometry.gap > 5e-3)
    assert np.all(model.A == 0) and np.all(model.b == 0)
    np.testing.assert_array_equal(touching_deflection(pose), 0.0)


def test_contact_starts_where_the_shoulders_reach_the_plates() -> None:
    x = np.linspace(-0.09, -0.05, 401)  # 0.1 mm steps
    pose = np.stack([x, 0 * x, 0 * x + BODY.centre_height, 0 * x, 0 * x], axis=-1)
    zeros = np.zeros((x.size, 2))
    touching = contact_model(pose, zeros, zeros, rule=ContactRule(tolerance=0.0)).touching
    assert touching[:, 0].any() and np.array_equal(touching[:, 0], touching[:, 1])
    first = x[np.argmax(touching[:, 0])]
    # Level body: where its half-width at height H_o equals d/2, the shoulder meets the rear face.
    shoulder = BODY.a * math.sqrt(1 - (BEAMS.gap / 2 / BODY.b) ** 2)
    expected = -BEAMS.thickness / 2 - shoulder
    assert 0 <= first - expected < 1e-4 + 1e-12


def test_face_contact_when_the_nose_is_in_a_beams_slab() -> None:
    y = BEAMS.centre_y(1)  # body shifted left so the nose meets beam 1's rear face
    pose = np.array([[x, y, BODY.centre_height, 0.0, 0.0] for x in (-0.1, -0.09, -0.08)])
    theta = touching_deflection(pose)
    model = contact_model(pose, theta, np.zeros_like(theta))
    assert np.all(model.geometry.feature[:, 0] == FACE)
    assert model.contact[:, 0].all() and not model.contact[:, 1].any()
    th = theta[:, 0]
    inward = np.stack([np.cos(th), 0 * th, -np.sin(th)], axis=-1)  # into the rear face
    np.testing.assert_allclose(model.geometry.normal[:, 0], inward, atol=1e-12)
    # For a face contact the lever arm is the contact's height along the beam.
    r = model.geometry.point[:, 0] - np.array([BEAMS.hinge_x, y, 0.0])
    along = r @ np.array([0.0, 0.0, 1.0]) * np.cos(th) + r[:, 0] * np.sin(th)
    np.testing.assert_allclose(model.geometry.lever[:, 0], along, atol=1e-12)
    assert np.all(model.A[:, :, 1] == 0)
    # An unobservable k2 (NaN) does not spoil the force of a beam that is not in contact.
    np.testing.assert_allclose(model.force((0.5, np.nan)), model.force((0.5, 0.0)), atol=0)
    assert np.all(np.isnan(model.force((np.nan, 0.5))[:, 0]))


def test_y_zero_uses_y_equal_zero() -> None:
    pose = realistic_poses(np.random.default_rng(11), 5)
    pose[:, 1] = [2e-3, -3e-3, 1e-3, 2.5e-3, -1e-3]
    theta = touching_deflection(pose)
    omega = np.full_like(theta, 0.2)
    exact = contact_model(pose, theta, omega)
    y_zero = contact_model(pose, theta, omega, position_error="y_zero")
    assert np.max(np.abs(y_zero.A - exact.A)) > 1e-3
    assert not np.allclose(y_zero.geometry.point, exact.geometry.point)
    centred = pose.copy()
    centred[:, 1] = 0.0
    np.testing.assert_array_equal(y_zero.A, contact_model(centred, theta, omega).A)
    assert np.all(y_zero.pose[:, 1] == 0) and np.all(exact.pose[:, 1] == pose[:, 1])
    # With Y = 0 sensed, the two options coincide.
    same = contact_model(centred, theta, omega, position_error="y_zero")
    np.testing.assert_array_equal(same.A, contact_model(centred, theta, omega).A)


def test_deflection_is_evidence_of_contact() -> None:
    pose = np.array([[-0.02, 0.0, BODY.centre_height, 0.0, 0.0]])
    theta = touching_deflection(pose)
    backed = pose.copy()
    backed[0, 0] -= 3e-3  # body 3 mm behind the touching pose: a gap of ~1-3 mm
    gap = contact_geometry(backed, theta).gap
    assert np.all((gap > 1e-3) & (gap < 5e-3))
    assert contact_model(backed, theta, 0 * theta).contact.all()  # deflected: accepted
    strict = ContactRule(deflection_evidence=math.pi)  # as if the beams were upright
    assert not contact_model(backed, theta, 0 * theta, rule=strict).contact.any()


def test_small_lever_is_touching_but_not_modelled(approach) -> None:
    pose, theta = approach
    model = contact_model(pose, theta, 0 * theta, rule=ContactRule(min_lever=1.0))
    assert model.touching.all() and not model.contact.any()
    assert np.all(model.A == 0)


def test_errors_name_what_was_passed() -> None:
    with pytest.raises(ValueError, match=r"pose must have shape \(N, 5\), got \(3, 4\)"):
        contact_model(np.zeros((3, 4)), np.zeros((3, 2)), np.zeros((3, 2)))
    with pytest.raises(ValueError, match="same N"):
        contact_model(np.zeros((3, 5)), np.zeros((2, 2)), np.zeros((3, 2)))
    with pytest.raises(ValueError, match="position_error must be one of .* got 'y'"):
        contact_model(np.zeros((1, 5)), np.zeros((1, 2)), np.zeros((1, 2)), position_error="y")
    with pytest.raises(ValueError, match="theta must be finite"):
        contact_model(np.zeros((1, 5)), np.full((1, 2), np.nan), np.zeros((1, 2)))
    with pytest.raises(ValueError, match="tolerance must be finite and >= 0, got -1"):
        ContactRule(tolerance=-1)


@pytest.mark.parametrize("position_error", ["none", "y_zero"])
def test_scalar_contact_load_equals_the_array_model_over_a_grid_of_states(position_error) -> None:
    """The controller's one-sample path (contact_load) against contact_model's force and torque:
    every combination of a grid over the approach, the push and the roll or pitch through, with
    beams from upright to pushed over; equal to rounding (1e-9 N, N m), contacts included."""
    rule = ContactRule(tolerance=5e-3) if position_error == "y_zero" else DEFAULT_RULE
    axes = np.meshgrid(
        np.linspace(-0.14, 0.06, 11),  # X
        [-0.01, 0.0, 0.006],  # Y
        [BODY.centre_height - 0.01, BODY.centre_height, BODY.centre_height + 0.02],  # Z
        np.radians([-40.0, -3.0, 0.0, 25.0, 60.0]),  # roll
        np.radians([-20.0, 0.0, 4.0, 30.0]),  # pitch
        indexing="ij",
    )
    pose = np.stack([a.ravel() for a in axes], axis=-1)
    rng = np.random.default_rng(7)
    theta = rng.choice(np.radians([0.0, 0.3, 5.0, 20.0, 45.0, 80.0]), size=(len(pose), 2))
    omega = rng.uniform(-3.0, 3.0, size=(len(pose), 2))
    k = (0.2, 0.013)
    model = contact_model(pose, theta, omega, position_error=position_error, rule=rule)
    force, torque = model.force(k), model.torque(k)
    loads = [
        contact_load(tuple(p), tuple(th), tuple(om), k, position_error=position_error, rule=rule)
        for p, th, om in zip(pose.tolist(), theta.tolist(), omega.tolist(), strict=True)
    ]
    assert model.contact.any(axis=1).sum() > 100  # the grid exercises contact, not just free
    np.testing.assert_allclose([ld.force for ld in loads], force, rtol=0, atol=1e-9)
    np.testing.assert_allclose([ld.torque for ld in loads], torque, rtol=0, atol=1e-9)


def test_sample_contact_is_bound_once_per_parameters_and_equals_contact_load() -> None:
    """sample_contact hands out one SampleContact per set of parameters; calling it is
    contact_load of the same parameters, bit for bit, and a y_zero model ignores the sensed Y."""
    rule = ContactRule(tolerance=5e-3)
    model = sample_contact(BODY, BEAMS, "y_zero", rule)
    assert sample_contact(BODY, BEAMS, "y_zero", ContactRule(tolerance=5e-3)) is model
    assert sample_contact(BODY, BEAMS, "none", rule) is not model
    rng = np.random.default_rng(11)
    for _ in range(200):
        pose = (rng.uniform(-0.14, 0.06), rng.uniform(-0.01, 0.01), BODY.centre_height)
        pose += (rng.uniform(-0.8, 0.8), rng.uniform(-0.4, 0.4))
        theta, omega = tuple(rng.uniform(0, 1.0, 2)), tuple(rng.uniform(-2, 2, 2))
        got = model(pose, theta, omega, (0.2, 0.05))
        assert got == contact_load(
            pose, theta, omega, (0.2, 0.05), position_error="y_zero", rule=rule
        )
        assert got == model((pose[0], 0.0, *pose[2:]), theta, omega, (0.2, 0.05))
    with pytest.raises(ValueError, match="position_error must be one of"):
        SampleContact(position_error="y")  # type: ignore[arg-type]


@pytest.mark.parametrize(
    ("body", "rule"),
    [
        (BODY, DEFAULT_RULE),
        (BodyParams(a=0.09, b=0.1, c=0.02), ContactRule(tolerance=5e-3, deflected_tolerance=2e-2)),
    ],
)
def test_sample_contact_skipping_far_edges_keeps_the_array_models_load(body, rule) -> None:
    """SampleContact skips a beam's edges when its face's rectangle is beyond their reach
    (planner.contact.SampleContact._beam_contact); over states from far behind the beams to far
    past them, beams tipped either way, it still gives contact_model's force and torque, with
    contacts both sides of the reach."""
    rng = np.random.default_rng(13)
    n = 4000
    pose = np.stack(
        [
            rng.uniform(-0.3, 0.4, n),
            rng.uniform(-0.1, 0.1, n),
            rng.uniform(0.0, 0.25, n),
            rng.uniform(-1.6, 1.6, n),
            rng.uniform(-1.6, 1.6, n),
        ],
        axis=-1,
    )
    theta, omega = rng.uniform(-0.5, 1.6, (n, 2)), rng.uniform(-2.0, 2.0, (n, 2))
    k = (0.2, 0.013)
    model = contact_model(pose, theta, omega, body=body, rule=rule)
    loads = [
        contact_load(tuple(p), tuple(th), tuple(om), k, body=body, rule=rule)
        for p, th, om in zip(pose.tolist(), theta.tolist(), omega.tolist(), strict=True)
    ]
    assert model.contact.any(axis=1).sum() > 200
    np.testing.assert_allclose([ld.force for ld in loads], model.force(k), rtol=0, atol=1e-9)
    np.testing.assert_allclose([ld.torque for ld in loads], model.torque(k), rtol=0, atol=1e-9)
