"""Plan -> reference trajectory q_d(t) = (X_d, alpha_d, beta_d) (paper sections 2.6-2.7).

A planned path is a staircase on the grid: each step moves X, alpha or beta alone, and X need not
be monotone (a path may back off). The path is therefore timed by its arc length, not by X: each
step's arc is |dX| for an X step and ``length_per_radian`` |d angle| for a roll or pitch step
(default: one grid step of either kind is one X step of arc, 2 mm per 2 deg), and the arc is
travelled at the forward speed v_X = 0.05 m/s. So on X steps the reference moves forward at v_X,
an orientation step takes as long as an X step, and a backward X step takes its time like any
other. The reference starts at the body's actual X at control start (the path starts at the
nearest grid state) and, after the path's end (the target), keeps X moving at v_X with the final
orientation held, so the body carries on past the beams.
"""

from __future__ import annotations

import bisect
import functools
import math
from dataclasses import dataclass

import numpy as np
from numpy.lib.stride_tricks import sliding_window_view

from planner.geometry import DEFAULT_GRID
from planner.params import FORWARD_SPEED
from planner.plan import Plan

# m of arc per rad: one grid step of either kind is one X step of arc
DEFAULT_LENGTH_PER_RADIAN = DEFAULT_GRID.x_step / DEFAULT_GRID.alpha_step

Vec3 = tuple[float, float, float]


@dataclass(frozen=True, eq=False)
class Reference:
    """A piecewise-linear q_d(t). ``t`` (n,) s increasing; ``x`` m, ``alpha``, ``beta`` rad (n,).

    Before ``t[0]`` it holds the first state; after ``t[-1]`` X continues at ``speed`` and the
    angles hold.
    """

    t: np.ndarray
    x: np.ndarray
    alpha: np.ndarray
    beta: np.ndarray
    speed: float

    def __call__(self, t: float | np.ndarray) -> np.ndarray:
        """q_d at time(s) t: shape (3,) for a scalar, (n, 3) for an array; (X m, alpha, beta rad)."""
        tt = np.asarray(t, float)
        x = np.interp(tt, self.t, self.x) + self.speed * np.maximum(tt - self.t[-1], 0.0)
        out = np.stack(
            [x, np.interp(tt, self.t, self.alpha), np.interp(tt, self.t, self.beta)], axis=-1
        )
        return out

    def at(self, t: float) -> tuple[float, float, float]:
        """q_d at one time t, as ``self(t)`` (the same interpolation, in scalars): for a
        controller that samples it every tick, where numpy's per-call overhead dominates. Each
        segment's slopes are worked out once (:attr:`_segments`), as ``np.interp`` computes them,
        so a call is a bisection and three multiply-adds."""
        ts, xs, alphas, betas, slopes = self._segments
        j = bisect.bisect_right(ts, t) - 1
        if j < 0:
            return (xs[0], alphas[0], betas[0])
        if j >= len(ts) - 1:
            return (xs[-1] + self.speed * (t - ts[-1]), alphas[-1], betas[-1])
        sx, sa, sb = slopes[j]
        u = t - ts[j]
        return (sx * u + xs[j], sa * u + alphas[j], sb * u + betas[j])

    @functools.cached_property
    def _segments(
        self,
    ) -> tuple[list[float], list[float], list[float], list[float], list[Vec3]]:
        """The samples as float lists, and per segment j the slopes (dX, d alpha, d beta) / dt
        from sample j to j + 1."""
        ts, xs, alphas, betas = (
            self.t.tolist(),
            self.x.tolist(),
            self.alpha.tolist(),
            self.beta.tolist(),
        )
        slopes = []
        for j in range(len(ts) - 1):
            dt = ts[j + 1] - ts[j]
            slopes.append(
                (
                    (xs[j + 1] - xs[j]) / dt,
                    (alphas[j + 1] - alphas[j]) / dt,
                    (betas[j + 1] - betas[j]) / dt,
                )
            )
        return ts, xs, alphas, betas, slopes


def plan_reference(
    plan: Plan,
    *,
    t_start: float,
    x_start: float,
    speed: float = FORWARD_SPEED,
    length_per_radian: float = DEFAULT_LENGTH_PER_RADIAN,
    min_turn_in_place: float = 0.0,
    max_turn_rate: float | None = None,
) -> Reference:
    """Time ``plan``'s path by arc length at ``speed`` from (t_start, x_start) (module docstring).

    ``min_turn_in_place`` (rad): a run of consecutive orientation steps turning less than this in
    all is not timed apart but folded into the neighbouring X step (the reference turns while it
    moves on), so a path that interleaves single angle steps with X steps does not stop and start
    the body at every one of them; longer runs (a roll in place) keep their own time.

    A small run that ends the path (the last levelling step at the target) is taken moving on
    past the target instead.

    ``max_turn_rate`` (rad/s): bound the reference's roll and pitch rates (see
    :func:`rate_limited`); folded runs would otherwise turn up to ``min_turn_in_place`` within one
    X step."""
    for name, v in (("speed", speed), ("length_per_radian", length_per_radian)):
        if not (math.isfinite(v) and v > 0):
            raise ValueError(f"{name} must be finite and > 0, got {v!r}")
    if not (math.isfinite(t_start) and math.isfinite(x_start)):
        raise ValueError(f"t_start and x_start must be finite, got {t_start!r}, {x_start!r}")
    s = plan.states
    x = np.concatenate([[x_start], s[:, 0]])
    alpha = np.concatenate([[s[0, 1]], s[:, 1]])
    beta = np.concatenate([[s[0, 2]], s[:, 2]])
    turn = np.abs(np.diff(alpha)) + np.abs(np.diff(beta))
    if min_turn_in_place > 0:
        total = _in_place_run_total(np.diff(x), turn)
        # A small run that ends the path has no X step left to fold into: it is taken while
        # the body goes on past the target (as after the path), over the X its turn's arc takes.
        trailing = np.flatnonzero(np.diff(x) != 0)
        last_move = int(trailing[-1]) + 1 if trailing.size else 0
        tail = np.arange(len(turn)) >= last_move
        if tail.any() and float(turn[tail].sum()) < min_turn_in_place:
            x = x.copy()
            x[last_move + 1 :] = x[last_move] + length_per_radian * np.cumsum(turn[tail])
            total = np.where(tail, np.inf, total)
        turn = np.where(total < min_turn_in_place, 0.0, turn)
    step = np.abs(np.diff(x)) + length_per_radian * turn
    keep = np.concatenate([[True], step > 0])  # drop zero-length steps (t must increase)
    arc = np.concatenate([[0.0], np.cumsum(step)])[keep]
    ref = Reference(
        t=t_start + arc / speed, x=x[keep], alpha=alpha[keep], beta=beta[keep], speed=speed
    )
    return ref if max_turn_rate is None else rate_limited(ref, max_turn_rate)


def rate_limited(
    ref: Reference, max_rate: float, *, blend_s: float = 0.2, dt: float = 0.005
) -> Reference:
    """``ref`` with each angle's rate bounded by ``max_rate`` (rad/s) and its corners rounded,
    never turning *less* than ``ref`` does (but at the start, below).

    Per angle, on samples every ``dt``: the magnitude |angle| is (roll only) dilated by a
    running maximum over ``blend_s``, replaced by its upper envelope of slope ``max_rate``,
    m(t) = max over t' of (|angle(t')| - max_rate |t - t'|), and averaged over ``blend_s``. A
    moving average of a window maximum is at least the original, so the body is always at least
    as rolled as planned (the roll mode's clearance is kept), at the price of leading a rise and
    trailing a fall by up to blend_s / 2; pitch is not dilated (more pitch buys no clearance
    and costs work against gravity) and is rounded below the plan by up to
    max_rate blend_s / 8 at a corner. The peak, hence the gravity cost the planner counted, is
    kept; a rise starts early, a fall (rolling back after the beams) ends late. The average rounds each corner into a parabola, bounding the acceleration by about
    2 max_rate / blend_s, so a controller can feed it forward. Falls cost the planner nothing
    whatever their shape; a fast one makes the controller drive the body down against its own
    gravity compensation, i.e. positive work.

    A rise cannot start before the reference does: from ``ref.t[0]`` the turn is capped by what
    a start from rest can cover, accelerating at 2 max_rate / blend_s up to max_rate, so the
    reference starts where the body is, at rest. A path that turns at once lags that by up to
    max_rate blend_s / 4 (1.5 deg at 30 deg/s and 0.2 s), and the corner where such a turn ends
    is rounded below the plan by up to max_rate blend_s / 8; the average is padded by point
    reflection at the ends, so the start stays exact. An angle whose path changes sign
    keeps its shape (its envelope would jump at the sign change) and is only averaged. The
    result lasts longer than ``ref`` where a fall ends late, with X going on at ``ref.speed``."""
    if not (math.isfinite(max_rate) and max_rate > 0):
        raise ValueError(f"max_rate must be finite and > 0, got {max_rate!r}")
    if not (math.isfinite(blend_s) and blend_s >= 0):
        raise ValueError(f"blend_s must be finite and >= 0, got {blend_s!r}")
    peak = max(float(np.max(np.abs(ref.alpha))), float(np.max(np.abs(ref.beta))))
    t_end = ref.t[-1] + peak / max_rate + blend_s
    n = max(2, int(math.ceil((t_end - ref.t[0]) / dt)) + 1)
    t = np.linspace(ref.t[0], max(t_end, ref.t[0] + dt), n)
    q = ref(t)
    step = max_rate * (t[1] - t[0])
    width = 2 * int(round(blend_s / (2 * (t[1] - t[0])))) + 1  # odd: a centred window
    elapsed = t - t[0]
    if blend_s > 0:  # from rest: accelerate at 2 max_rate / blend_s, then turn at max_rate
        accel = 2 * max_rate / blend_s
        t_acc = max_rate / accel
        ramp = np.where(
            elapsed < t_acc, 0.5 * accel * elapsed**2, max_rate * (elapsed - 0.5 * t_acc)
        )
    else:
        ramp = max_rate * elapsed
    angles = [_shape(q[:, i], step, width, ramp, dilate=(i == 1)) for i in (1, 2)]
    return Reference(t=t, x=q[:, 0], alpha=angles[0], beta=angles[1], speed=ref.speed)


def _shape(
    angle: np.ndarray, step: float, width: int, ramp: np.ndarray, *, dilate: bool
) -> np.ndarray:
    """One angle of :func:`rate_limited`: (dilate,) envelope, cap the turn since the start by
    ``ramp``, average (single-signed angles)."""
    if np.any(angle > 0) and np.any(angle < 0):
        return _blend(angle, width)
    sign = -1.0 if np.any(angle < 0) else 1.0
    m = np.abs(angle)
    if dilate and width >= 2:
        m = running_max(m, width)
    m0 = float(abs(angle[0]))
    m = np.clip(_envelope(m, step), m0 - ramp, m0 + ramp)
    return sign * _blend(m, width)


def running_max(values: np.ndarray, width: int) -> np.ndarray:
    """The maximum over a window of ``width`` samples around each of ``values`` (n,), finite
    (a plan's angles), the edge samples repeated beyond the ends: ``scipy.ndimage.
    maximum_filter1d(values, width, mode="nearest")``, whose import would cost a run's process
    more than the run's planning."""
    left = width // 2
    padded = np.pad(values, (left, width - 1 - left), mode="edge")
    return sliding_window_view(padded, width).max(axis=1)


def _envelope(m: np.ndarray, step: float) -> np.ndarray:
    """Upper envelope of m >= 0 with slope ``step`` per sample: two passes of a 1-D distance
    transform, O(n)."""
    fwd, bwd = m.tolist(), m.tolist()  # float lists: element access on an array is slow
    for i in range(1, len(fwd)):
        reach = fwd[i - 1] - step
        if reach > fwd[i]:  # max(fwd[i], reach)
            fwd[i] = reach
    for i in range(len(bwd) - 2, -1, -1):
        reach = bwd[i + 1] - step
        if reach > bwd[i]:
            bwd[i] = reach
    return np.maximum(fwd, bwd)


def _in_place_run_total(dx: np.ndarray, turn: np.ndarray) -> np.ndarray:
    """For each step, the total turn of the run of consecutive in-place steps it belongs to (inf
    for X steps, which are never folded)."""
    out = np.full(len(dx), np.inf)
    i, n = 0, len(dx)
    while i < n:
        if dx[i] != 0:
            i += 1
            continue
        j = i
        while j < n and dx[j] == 0:
            j += 1
        out[i:j] = turn[i:j].sum()
        i = j
    return out


def _blend(angle: np.ndarray, width: int) -> np.ndarray:
    """Centred moving average over ``width`` samples (odd), padded at both ends by point
    reflection about the end values, which keeps the first and last samples exactly (and any
    straight run through an end) while staying smooth up to the ends."""
    n = len(angle)
    half = width // 2
    if half < 1 or n < 2:
        return angle
    half = min(half, n - 1)
    left = 2 * angle[0] - angle[half:0:-1]
    right = 2 * angle[-1] - angle[-2 : -half - 2 : -1]
    padded = np.concatenate([left, angle, right])
    csum = np.concatenate([[0.0], np.cumsum(padded)])
    size = 2 * half + 1
    return (csum[size:] - csum[:-size]) / size
