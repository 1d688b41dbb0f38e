"""Grid geometry (beam engagement, Z_CoM), its cache, and the eq 6 landscape built on it."""

from __future__ import annotations

import json
import math
import os
import shutil
import subprocess
import sys
import threading
import time
from concurrent.futures import ProcessPoolExecutor
from dataclasses import replace
from multiprocessing import get_context

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from planner.cache import (
    BUILDER_ENV,
    PROMISE_ENV,
    build_lock,
    cached_geometry_grid,
    geometry_grid_path,
    promise,
    reporting,
    withdraw,
)
from planner.geometry import (
    GridSpec,
    beam_angles,
    beam_angles_along_path,
    beam_contact_states,
    build_geometry_grid,
    com_height,
    slab_limits,
    update_engagement,
)
from planner.landscape import (
    build_landscape,
    display_energy,
    energy_slice,
    landscape_summary,
    level_minimum_energy,
)
from planner.params import GRAVITY, BeamParams, Geometry
from tests.planner.grids import COARSE, GEO


def brute_force_contact(geometry, x, alpha, beta, n=400_000, seed=0):
    """theta_push, cut, in_reach per beam from random points of the solid ellipsoid (independent of
    the support-function construction)."""
    rng = np.random.default_rng(seed)
    body, beams = geometry.body, geometry.beams
    u = rng.normal(size=(n, 3))
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    u *= rng.uniform(0, 1, size=(n, 1)) ** (1 / 3)
    # dense shell too, where the extremes are
    shell = rng.normal(size=(n, 3))
    shell /= np.linalg.norm(shell, axis=1, keepdims=True)
    p = np.concatenate([u, shell]) * np.array(body.semi_axes)
    ca, sa, cb, sb = math.cos(alpha), math.sin(alpha), math.cos(beta), math.sin(beta)
    rx = np.array([[1, 0, 0], [0, ca, -sa], [0, sa, ca]])
    ry = np.array([[cb, 0, sb], [0, 1, 0], [-sb, 0, cb]])
    w = p @ (rx @ ry).T + np.array([x, 0.0, body.centre_height])
    out = []
    for beam in range(2):
        y0, y1 = slab_limits(beams, beam)
        q = w[(w[:, 1] >= y0) & (w[:, 1] <= y1)]
        px, pz = q[:, 0] - beams.hinge_x, q[:, 2]
        r = np.hypot(px, pz)
        near = r <= beams.length
        if not near.any():
            out.append((0.0, False, False))
            continue
        val = np.arctan2(px[near], pz[near]) + np.arcsin(beams.thickness / 2 / r[near])
        cut = bool(np.any(near & (np.abs(px) <= beams.thickness / 2)))
        out.append((float(np.clip(val.max(), 0, math.pi / 2)), cut, True))
    return out


def test_grid_defaults_and_validation():
    grid = GridSpec()
    assert grid.shape == (121, 91, 91)
    assert grid.x[0] == pytest.approx(-0.12) and grid.x[-1] == pytest.approx(0.12)
    assert np.degrees(grid.alpha[1] - grid.alpha[0]) == pytest.approx(2.0)
    assert grid.index(x=0.1, alpha=0.0, beta=0.0) == (110, 45, 45)
    assert grid.index(x=0.1009, alpha=math.radians(0.9), beta=math.radians(-1.1)) == (110, 45, 44)
    with pytest.raises(ValueError, match="x=0.2"):
        grid.index(x=0.2, alpha=0.0, beta=0.0)
    with pytest.raises(ValueError, match="whole number of steps"):
        GridSpec(x_step=0.007)
    with pytest.raises(ValueError, match="min < max"):
        GridSpec(x_min=0.1, x_max=-0.1)
    assert GridSpec().key() != COARSE.key()


def test_com_height_is_the_closed_form_and_never_below_the_level_body(coarse):
    body = GEO.body
    a, b = COARSE.alpha[:, None], COARSE.beta[None, :]
    expect = body.centre_height - body.com_offset * np.cos(a) * np.cos(b)
    np.testing.assert_allclose(coarse.z_com, expect)
    assert coarse.z_com.min() >= body.centre_height - body.com_offset - 1e-15
    assert com_height(body, alpha=0.0, beta=0.0) == pytest.approx(
        body.centre_height - body.com_offset
    )


def test_theta_in_range_and_cut_implies_reach(coarse):
    assert coarse.theta_push.min() >= 0.0 and coarse.theta_push.max() <= math.pi / 2
    assert not np.any(coarse.cut & ~coarse.in_reach)
    assert np.any(coarse.cut) and np.any(coarse.theta_push > 1.0)  # not vacuous


def test_beams_untouched_far_from_the_body():
    far = Geometry(beams=replace(BeamParams(), hinge_x=0.6))
    grid = build_geometry_grid(geometry=far, grid=COARSE)
    assert not grid.in_reach.any() and not grid.cut.any()
    assert np.all(grid.theta_push == 0.0)
    # and at the run's start pose (front 2 cm short of the plates) the real beams are upright
    theta, cut, _ = beam_contact_states(
        GEO, x=np.array([-0.13]), alpha=np.zeros(1), beta=np.zeros(1)
    )
    assert np.all(theta == 0.0) and not cut.any()


@settings(max_examples=25, deadline=None)
@given(
    x=st.floats(-0.12, 0.12),
    alpha=st.floats(-math.pi / 2, math.pi / 2),
    beta=st.floats(-1.2, 1.2),
)
def test_theta_push_matches_brute_force(x, alpha, beta):
    theta, cut, reach = beam_contact_states(
        GEO, x=np.array([x]), alpha=np.array([alpha]), beta=np.array([beta])
    )
    brute = brute_force_contact(GEO, x, alpha, beta, n=100_000)
    for beam in range(2):
        t_b, cut_b, reach_b = brute[beam]
        if reach_b != bool(reach[beam, 0, 0]):
            continue  # a sliver at the reach boundary: sampling decides it either way
        if math.degrees(abs(theta[beam, 0, 0] - t_b)) >= 1.0:
            # the sampled surface can miss the point that decides the angle (it converges on the
            # model as the samples grow): judge such a pose on 16 times as many
            t_b, cut_b, reach_b = brute_force_contact(GEO, x, alpha, beta, n=1_600_000)[beam]
        assert math.degrees(abs(theta[beam, 0, 0] - t_b)) < 1.0
        if cut_b:
            assert cut[beam, 0, 0]  # a sampled point inside the upright plate proves the cut


def test_theta_push_matches_brute_force_at_pitch_and_roll_poses():
    for x, alpha, beta in [(0.0, 0.0, 0.0), (0.05, 0.0, 0.0), (0.1, 0.0, 0.0), (0.0, 0.5, 0.3)]:
        theta, _, _ = beam_contact_states(
            GEO, x=np.array([x]), alpha=np.array([alpha]), beta=np.array([beta])
        )
        brute = brute_force_contact(GEO, x, alpha, beta)
        for beam in range(2):
            assert math.degrees(abs(theta[beam, 0, 0] - brute[beam][0])) < 0.3


def test_mirror_symmetry_between_the_beams(coarse):
    # beam 1 at roll alpha is beam 2 at roll -alpha (the geometry is mirror symmetric in Y)
    np.testing.assert_allclose(coarse.theta_push[0], coarse.theta_push[1][:, ::-1, :], atol=1e-5)
    assert np.mean(coarse.cut[0] != coarse.cut[1][:, ::-1, :]) < 1e-3


def test_engagement_rule():
    cut = np.array([True, False, False, False])
    reach = np.array([True, True, False, True])
    engaged = np.array([False, True, True, False])
    np.testing.assert_array_equal(
        update_engagement(engaged, cut=cut, in_reach=reach), [True, True, False, False]
    )


def test_pushed_beam_stays_pressed_and_a_rolled_past_beam_stays_upright():
    x = np.arange(-0.12, 0.1001, 0.002)
    zeros = np.zeros_like(x)
    theta, flags = beam_angles_along_path(x=x, alpha=zeros, beta=zeros)
    assert flags[-1].all()  # pushed over, still pressed under the body at X = 0.1
    assert np.degrees(theta[-1]).min() > 40
    # rolled past: roll to 34 deg before the beams, pass, roll back at X = 0.1
    roll = math.radians(34)
    a_up = np.linspace(0, roll, 18)
    xs = np.concatenate([np.full(18, -0.12), x, np.full(18, 0.1)])
    alphas = np.concatenate([a_up, np.full(len(x), roll), a_up[::-1]])
    theta, flags = beam_angles_along_path(x=xs, alpha=alphas, beta=np.zeros_like(xs))
    assert not flags.any() and np.all(theta == 0.0)
    # the same final pose, reached pressing the beams: the single-state call needs the flags
    assert min(beam_angles(x=0.1, alpha=0.0, beta=0.0, engaged=(True, True))) > math.radians(40)
    assert beam_angles(x=0.1, alpha=0.0, beta=0.0, engaged=(False, False)) == (0.0, 0.0)


def test_cache_round_trip_and_keys(tmp_path):
    a = cached_geometry_grid(GEO, COARSE, cache_dir=tmp_path)
    files = list(tmp_path.glob("geometry-*.npz"))
    assert len(files) == 1 and GEO.key() in files[0].name and COARSE.key() in files[0].name
    b = cached_geometry_grid(GEO, COARSE, cache_dir=tmp_path)
    for name in ("z_com", "theta_push", "cut", "in_reach"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name))
    other = GridSpec.from_degrees(x_step=0.02, angle_step_deg=10.0)
    cached_geometry_grid(GEO, other, cache_dir=tmp_path)
    assert len(list(tmp_path.glob("geometry-*.npz"))) == 2
    files[0].write_bytes(b"not an npz")  # a corrupt file is rebuilt, not trusted
    c = cached_geometry_grid(GEO, COARSE, cache_dir=tmp_path)
    np.testing.assert_array_equal(c.theta_push, a.theta_push)


def _cached_grid_mtime(cache_dir: str) -> int:
    """In another process: the coarse grid through the cache; the file's mtime afterwards."""
    cached_geometry_grid(GEO, COARSE, cache_dir=cache_dir)
    return geometry_grid_path(GEO, COARSE, cache_dir=cache_dir).stat().st_mtime_ns


def test_a_process_waits_for_the_build_in_progress_and_reads_it(tmp_path):
    """While one process holds a file's build lock, another that needs the file waits, then
    reads what the first wrote instead of building it again."""
    path = geometry_grid_path(GEO, COARSE, cache_dir=tmp_path)
    with ProcessPoolExecutor(1, mp_context=get_context("spawn")) as pool:
        with build_lock(path):
            waiting = pool.submit(_cached_grid_mtime, str(tmp_path))
            time.sleep(1.0)
            assert not waiting.done()  # blocked on the lock, not building
            cached_geometry_grid(GEO, COARSE, cache_dir=tmp_path / "builder")  # the build ...
            shutil.copy(geometry_grid_path(GEO, COARSE, cache_dir=tmp_path / "builder"), path)
            written = path.stat().st_mtime_ns  # ... lands where the waiting process looks
        assert waiting.result(timeout=120) == written  # read, not rebuilt


def test_a_wait_for_another_build_and_a_build_are_reported(tmp_path, monkeypatch):
    """Within ``reporting``, a caller is told that it waits for a build and who builds (the
    holder's $BEAMSENSE_CACHE_BUILDER), that it builds the file itself (the holder wrote none),
    and when that is over; a file already there is read without a word."""
    monkeypatch.setenv(BUILDER_ENV, "the test's builder")
    path = geometry_grid_path(GEO, COARSE, cache_dir=tmp_path)
    events: list[tuple] = []

    def needs_the_grid() -> None:
        with reporting(lambda *event: events.append(event)):
            cached_geometry_grid(GEO, COARSE, cache_dir=tmp_path)

    with build_lock(path):
        waiter = threading.Thread(target=needs_the_grid)
        waiter.start()
        deadline = time.monotonic() + 30
        while not events and time.monotonic() < deadline:
            time.sleep(0.01)
        assert events == [("waiting", "geometry grid", "the test's builder")]
    waiter.join(timeout=120)
    assert events[1:] == [("building", "geometry grid", None), (None, "geometry grid", None)]
    events.clear()
    needs_the_grid()
    assert events == []


def test_a_promised_file_is_waited_for_until_it_is_there(tmp_path):
    """A standing promise of a missing file makes a process that needs it wait, reported as a
    wait for the promised builder, though nobody holds the file's build lock; then it reads
    what lands instead of building it. Files already there are not promised."""
    path = geometry_grid_path(GEO, COARSE, cache_dir=tmp_path)
    other = tmp_path / "elsewhere"
    cached_geometry_grid(GEO, COARSE, cache_dir=other)  # the build the promise will deliver
    promised = promise([path], builder="the promiser")
    assert promised is not None and promised.path.parent == path.parent / "locks"
    events: list[tuple] = []

    def needs_the_grid() -> None:
        with reporting(lambda *event: events.append(event)):
            cached_geometry_grid(GEO, COARSE, cache_dir=tmp_path)

    waiter = threading.Thread(target=needs_the_grid)
    waiter.start()
    time.sleep(1.0)
    assert waiter.is_alive() and not path.exists()  # waiting, not building
    assert events == [("waiting", "geometry grid", "the promiser")]
    shutil.copy(geometry_grid_path(GEO, COARSE, cache_dir=other), path)
    written = path.stat().st_mtime_ns
    waiter.join(timeout=30)
    assert not waiter.is_alive() and path.stat().st_mtime_ns == written  # read, not rebuilt
    assert events[1:] == [(None, "geometry grid", None)]
    assert promise([path], builder="the promiser") is None  # it is there: nothing to promise
    withdraw(promised)
    withdraw(promised)  # again: nothing
    assert not promised.path.exists() and promised.fd == -1


def test_a_promise_stands_while_a_process_handed_it_lives(tmp_path):
    """The builder's process keeps the promise standing after the promiser has let go (a killed
    service); once it has exited too, the promise is stale: removed, and not waited for."""
    path = geometry_grid_path(GEO, COARSE, cache_dir=tmp_path)
    promised = promise([path], builder="the builder")
    assert promised is not None
    builder = subprocess.Popen(
        [sys.executable, "-c", "import time; time.sleep(60)"], pass_fds=(promised.fd,)
    )
    try:
        os.close(promised.fd)  # the promiser is gone, its promise file left behind
        waiter = threading.Thread(
            target=cached_geometry_grid, args=(GEO, COARSE), kwargs={"cache_dir": tmp_path}
        )
        waiter.start()
        time.sleep(1.0)
        assert waiter.is_alive() and not path.exists()  # the builder still holds it
    finally:
        builder.kill()
        builder.wait()
    waiter.join(timeout=120)
    assert not waiter.is_alive() and path.exists()  # then built here
    assert not promised.path.exists()  # the stale promise removed


def test_a_builders_processes_never_wait_on_a_promise(tmp_path, monkeypatch):
    """A process carrying $BEAMSENSE_CACHE_PROMISE builds what it needs, whoever promised it
    (two services' warm-ups on one cache would otherwise wait on each other); a withdrawn
    promise is waited for by nobody."""
    path = geometry_grid_path(GEO, COARSE, cache_dir=tmp_path)
    promised = promise([path], builder="another builder")
    monkeypatch.setenv(PROMISE_ENV, "1")
    events: list[tuple] = []
    with reporting(lambda *event: events.append(event)):
        cached_geometry_grid(GEO, COARSE, cache_dir=tmp_path)
    assert path.exists() and [e[0] for e in events] == ["building", None]
    withdraw(promised)
    monkeypatch.delenv(PROMISE_ENV)
    path.unlink()
    withdraw(promise([path], builder="gone"))
    events.clear()
    with reporting(lambda *event: events.append(event)):
        cached_geometry_grid(GEO, COARSE, cache_dir=tmp_path)
    assert [e[0] for e in events] == ["building", None]


def test_cache_dir_from_environment(tmp_path, monkeypatch):
    monkeypatch.setenv("BEAMSENSE_CACHE_DIR", str(tmp_path / "env"))
    cached_geometry_grid(GEO, COARSE)
    assert len(list((tmp_path / "env").glob("geometry-*.npz"))) == 1


def eq6(geometry, z_com, theta1, theta2, k1, k2):
    body, beams = geometry.body, geometry.beams
    return (
        body.mass * GRAVITY * z_com
        + 0.5 * beams.mass * GRAVITY * beams.length * (np.cos(theta1) + np.cos(theta2))
        + 0.5 * k1 * theta1**2
        + 0.5 * k2 * theta2**2
    )


@settings(max_examples=20, deadline=None)
@given(k1=st.floats(0.001, 5.0), k2=st.floats(0.001, 5.0), seed=st.integers(0, 2**16))
def test_energy_is_eq6_and_never_below_the_level_minimum(coarse, k1, k2, seed):
    land = build_landscape(coarse, k1=k1, k2=k2)
    floor = level_minimum_energy(GEO, k1=k1, k2=k2)
    assert land.energy.min() >= floor - 1e-12
    rng = np.random.default_rng(seed)
    for _ in range(20):
        f = int(rng.integers(4))
        ix, ia, ib = (int(rng.integers(n)) for n in COARSE.shape)
        th = [coarse.theta_push[i, ix, ia, ib] if (f >> i) & 1 else 0.0 for i in range(2)]
        expect = eq6(GEO, coarse.z_com[ia, ib], th[0], th[1], k1, k2)
        assert land.energy[f, ix, ia, ib] == pytest.approx(expect, rel=1e-12)


def test_level_minimum_is_attained_before_the_beams(coarse):
    land = build_landscape(coarse, k1=0.2, k2=0.2)
    ix, ia, ib = COARSE.index(x=-0.12, alpha=0.0, beta=0.0)
    assert land.energy[0, ix, ia, ib] == pytest.approx(level_minimum_energy(GEO, k1=0.2, k2=0.2))
    with pytest.raises(ValueError, match="k1"):
        build_landscape(coarse, k1=-1.0, k2=0.2)


def test_landscape_summary_is_deterministic_and_json(coarse):
    land = build_landscape(coarse, k1=0.01, k2=0.2)
    a = landscape_summary(land, max_points=500, low_fraction=0.1, slice_x=0.0)
    b = landscape_summary(land, max_points=500, low_fraction=0.1, slice_x=0.0)
    np.testing.assert_array_equal(a.points, b.points)
    assert 0 < len(a.points) <= 500 and a.points.shape[1] == 3
    energy = display_energy(land)
    threshold = np.quantile(energy, 0.1)
    assert a.energy.max() <= threshold + 1e-12  # only the low-energy region
    assert a.slice_energy.shape == COARSE.shape[1:]
    sx, sl = energy_slice(land, x=0.0)
    assert sx == pytest.approx(0.0) and np.array_equal(sl, a.slice_energy)
    d = json.loads(json.dumps(a.to_dict()))
    assert len(d["points"]["x_m"]) == len(a.points) and len(d["slice"]["alpha_deg"]) == 19


def test_a_chunk_map_builds_the_same_grid():
    """The chunks are independent: any map (here, reversed order of evaluation) gives the same
    arrays, bit for bit."""
    calls = []

    def backwards(fn, chunks):
        calls.append(len(chunks))
        done = {i: fn(chunks[i]) for i in reversed(range(len(chunks)))}
        return [done[i] for i in range(len(chunks))]

    plain = build_geometry_grid(geometry=GEO, grid=COARSE, chunk=7)
    mapped = build_geometry_grid(geometry=GEO, grid=COARSE, chunk=7, map_chunks=backwards)
    assert calls and calls[0] > 1
    for name in ("z_com", "theta_push", "cut", "in_reach"):
        assert np.array_equal(getattr(plain, name), getattr(mapped, name))
