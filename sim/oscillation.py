"""Body oscillations of paper section 2.4.1, carried by the Y and Z servos.

Lateral: a triangle wave of amplitude A and frequency f. Vertical: a sum of 30 sines with
amplitudes U(-0.5, 0.5) mm, phases U(-pi, pi) and frequencies j f / 50, j = 1..30, drawn from a
seeded generator so the same seed gives the same oscillation. The triangle wave's phase is drawn
from the same generator (U(0, 1) of a period; our choice, the paper is silent): otherwise every
trial would meet the beams at the same point of its lateral swing, and the trials of an
estimation study would differ only by the slow, sub-millimetre vertical sines.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np

from sim.config import OscillationConfig
from sim.world import servo_ctrl

N_SINES = 30


@dataclass(frozen=True)
class Oscillation:
    lateral_amplitude: float  # m
    frequency: float  # Hz
    sine_amplitudes: np.ndarray  # (30,) m, zero when vertical oscillation is off
    sine_phases: np.ndarray  # (30,) rad
    sine_frequencies: np.ndarray  # (30,) Hz
    lateral_phase: float = 0.0  # fraction of a period at t = 0

    @classmethod
    def from_config(cls, config: OscillationConfig, rng: np.random.Generator) -> Oscillation:
        # Draw the sines even when off, so toggling `vertical` leaves the rest of the stream alone.
        amplitudes = rng.uniform(-0.5e-3, 0.5e-3, N_SINES)
        phases = rng.uniform(-np.pi, np.pi, N_SINES)
        lateral_phase = float(rng.uniform(0.0, 1.0))
        if not config.vertical:
            amplitudes = np.zeros(N_SINES)
        freqs = np.arange(1, N_SINES + 1) * config.frequency_hz / 50.0
        return cls(
            config.lateral_amplitude_mm * 1e-3,
            config.frequency_hz,
            amplitudes,
            phases,
            freqs,
            lateral_phase,
        )

    @property
    def active(self) -> bool:
        return self.lateral_amplitude > 0 or self.vertical_on

    @cached_property
    def vertical_on(self) -> bool:
        return bool(np.any(self.sine_amplitudes))

    @cached_property
    def _angular_frequencies(self) -> np.ndarray:
        return 2 * np.pi * self.sine_frequencies

    def lateral(self, t: float) -> tuple[float, float]:
        """(y, dy/dt) of the triangle wave, peaks +-A; ``lateral_phase`` 0 starts at y = 0 rising."""
        if self.lateral_amplitude == 0:
            return 0.0, 0.0
        phase = (t * self.frequency + self.lateral_phase + 0.25) % 1.0
        a, f = self.lateral_amplitude, self.frequency
        if phase < 0.5:
            return a * (4 * phase - 1), 4 * a * f
        return a * (3 - 4 * phase), -4 * a * f

    def lateral_many(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`lateral` at each time in ``t``, the same values bit for bit (the same float
        operations, elementwise; numpy's remainder is Python's)."""
        if self.lateral_amplitude == 0:
            return np.zeros(len(t)), np.zeros(len(t))
        a, f = self.lateral_amplitude, self.frequency
        phase = np.remainder(t * self.frequency + self.lateral_phase + 0.25, 1.0)
        rising = phase < 0.5
        y = np.where(rising, a * (4 * phase - 1), a * (3 - 4 * phase))
        return y, np.where(rising, 4 * a * f, -4 * a * f)

    def vertical(self, t: float) -> tuple[float, float]:
        """(z offset, dz/dt) of the sum of sines."""
        if not self.vertical_on:
            return 0.0, 0.0
        w = self._angular_frequencies
        arg = w * t + self.sine_phases
        return float(self.sine_amplitudes @ np.sin(arg)), float(
            self.sine_amplitudes @ (w * np.cos(arg))
        )

    def vertical_many(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`vertical` at each time in ``t``, the same values bit for bit: the sines of all
        times at once, each sum its own dot product as :meth:`vertical` takes it."""
        if not self.vertical_on:
            return np.zeros(len(t)), np.zeros(len(t))
        w = self._angular_frequencies
        arg = w * t[:, None] + self.sine_phases
        a, sines, rates = self.sine_amplitudes, np.sin(arg), w * np.cos(arg)
        return np.array([a @ row for row in sines]), np.array([a @ row for row in rates])


class ServoTrack:
    """The Y and Z servos' ctrl (:func:`sim.world.servo_ctrl` of the oscillation at the middle of
    each control tick, ``offset`` after its start; Z about ``centre_height`` with
    ``feedforward``), looked up by the tick's start time and worked out ``chunk`` ticks ahead at
    once: the servos ask every tick, and 30 sines and a triangle wave one tick at a time cost
    more than the tick's physics. The ticks ahead start ``step`` x ``substeps`` apart, added as
    the physics advances its clock; a start time not foreseen is worked out anew from there.
    The values are those of the scalar functions, bit for bit."""

    def __init__(
        self,
        oscillation: Oscillation,
        step: float,
        substeps: int,
        offset: float,
        *,
        centre_height: float,
        feedforward: float,
        gains: tuple[float, float],
        chunk: int = 500,
    ):
        self.oscillation, self.step, self.substeps = oscillation, step, substeps
        self.offset, self.chunk = offset, chunk
        self.centre_height, self.feedforward, self.gains = centre_height, feedforward, gains
        self.table: dict[float, tuple[float, float]] = {}

    def __call__(self, t: float) -> tuple[float, float]:
        """(Y ctrl, Z ctrl) for the tick that starts at ``t``."""
        found = self.table.get(t)
        if found is None:
            self._extend(t)
            found = self.table[t]
        return found

    def _extend(self, t: float) -> None:
        starts = []
        for _ in range(self.chunk):
            starts.append(t)
            for _ in range(self.substeps):
                t += self.step
        mids = np.array([s + self.offset for s in starts])
        y, vy = self.oscillation.lateral_many(mids)
        z, vz = self.oscillation.vertical_many(mids)
        kp, kv = self.gains
        ctrl_y = servo_ctrl(y, vy, kp, kv)
        ctrl_z = servo_ctrl(self.centre_height + z, vz, kp, kv, self.feedforward)
        self.table.update(
            zip(starts, zip(ctrl_y.tolist(), ctrl_z.tolist(), strict=True), strict=True)
        )
