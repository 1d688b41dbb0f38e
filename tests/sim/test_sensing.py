from __future__ import annotations

import numpy as np
import pytest

from sim.config import BeamsConfig, OscillationConfig, RunConfig
from sim.oscillation import Oscillation
from sim.probe import Listener
from sim.run import simulate


def test_force_is_sampled_at_40_hz_from_first_contact():
    strategy = Listener()
    result = simulate(
        RunConfig(strategy="push", beams=BeamsConfig(k1=0.2, k2=0.2), time_limit_s=3.0),
        strategy=strategy,
    )
    log = strategy.last.sensor
    t = np.asarray(log.t)
    assert t[0] == pytest.approx(result.first_contact_s)
    gaps = np.diff(t)
    assert np.all(gaps >= 0.024 - 1e-9) and np.all(gaps <= 0.026 + 1e-9)
    assert np.mean(gaps) == pytest.approx(0.025, abs=2e-4)
    window = log.window(t[0], t[0] + 0.1)
    assert window["force"].shape == (4, 3) and window["pose"].shape == (4, 5)
    assert np.all(window["force"][:, 0] <= 0)  # the beams push the body back
    assert np.linalg.norm(window["force"][-1]) > 0


def test_triangle_wave_and_seeded_sines():
    osc = Oscillation.from_config(
        OscillationConfig(lateral_amplitude_mm=3.0, frequency_hz=6.0, vertical=True),
        np.random.default_rng(7),
    )
    t = np.linspace(0, 1, 6001)
    y = np.array([osc.lateral(ti)[0] for ti in t])
    assert y.max() == pytest.approx(3e-3, rel=1e-3) and y.min() == pytest.approx(-3e-3, rel=1e-3)
    crossings = np.sum((y[:-1] < 0) & (y[1:] >= 0))
    assert crossings == 6  # 6 Hz over 1 s
    assert 0.0 <= osc.lateral_phase < 1.0
    other = Oscillation.from_config(
        OscillationConfig(lateral_amplitude_mm=3.0, frequency_hz=6.0, vertical=True),
        np.random.default_rng(8),
    )
    assert other.lateral_phase != osc.lateral_phase  # trials meet the beams at other phases
    assert osc.sine_frequencies[0] == pytest.approx(6.0 / 50) and len(osc.sine_frequencies) == 30
    assert np.all(np.abs(osc.sine_amplitudes) <= 0.5e-3)
    again = Oscillation.from_config(
        OscillationConfig(lateral_amplitude_mm=3.0, frequency_hz=6.0, vertical=True),
        np.random.default_rng(7),
    )
    np.testing.assert_array_equal(osc.sine_phases, again.sine_phases)
    # the derivative is consistent with the value
    z0, dz = osc.vertical(0.3)
    z1, _ = osc.vertical(0.3 + 1e-6)
    assert (z1 - z0) / 1e-6 == pytest.approx(dz, rel=1e-3)


def test_oscillation_moves_the_body():
    result = simulate(
        RunConfig(
            strategy="push",
            oscillation=OscillationConfig(
                lateral_amplitude_mm=2.0, frequency_hz=2.0, vertical=True
            ),
            time_limit_s=1.5,
        )
    )
    y = result.series["y_m"]
    assert np.max(y) == pytest.approx(2e-3, rel=0.1)
    assert np.ptp(result.series["z_m"]) > 2e-4


def test_the_servo_track_gives_the_servos_ctrl_bit_for_bit_at_each_tick():
    """The loop's table of the Y and Z servos' ctrl (worked out ahead, by tick start) holds exactly
    what evaluating the oscillation and sim.world.servo_ctrl one tick at a time gives, on the
    ticks foreseen and from a start not foreseen; and the vectorised waves are the scalar ones."""
    from sim.oscillation import ServoTrack
    from sim.world import servo_ctrl

    for config in (
        OscillationConfig(lateral_amplitude_mm=2.0, vertical=True),
        OscillationConfig(lateral_amplitude_mm=0.0, vertical=True),
        OscillationConfig(lateral_amplitude_mm=3.0, frequency_hz=6.0, vertical=False),
    ):
        osc = Oscillation.from_config(config, np.random.default_rng(4))
        height, ff = 0.0375, np.float64(0.1) * 9.81
        track = ServoTrack(
            osc,
            0.001,
            2,
            0.001,
            centre_height=height,
            feedforward=ff,
            gains=(400.0, 30.0),
            chunk=64,
        )
        t, starts = 0.0, []
        for _ in range(300):  # the clock as MuJoCo advances it: two steps per tick
            starts.append(t)
            t += 0.001
            t += 0.001
        odd = [0.123456789, 3.3333333333]  # say a loop started from a sensed state
        for s in starts + odd:
            (y, vy), (z, vz) = osc.lateral(s + 0.001), osc.vertical(s + 0.001)
            expect = (servo_ctrl(y, vy, 400.0, 30.0), servo_ctrl(height + z, vz, 400.0, 30.0, ff))
            assert track(s) == expect
        times = np.random.default_rng(7).uniform(0.0, 20.0, 500)  # and anywhere in a run
        mids = np.concatenate([np.array(starts) + 0.001, times])
        for many, one in ((osc.lateral_many, osc.lateral), (osc.vertical_many, osc.vertical)):
            a, b = many(mids)
            assert list(zip(a.tolist(), b.tolist(), strict=True)) == [one(m) for m in mids]
        # Worked out in chunks of 64, each foreseen tick found: five chunks, one per odd start.
        assert len(track.table) == 5 * 64 + 2 * 64
