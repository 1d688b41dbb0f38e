"""Beam-stiffness estimation from sensed contact forces (paper section 2.4, eq 5).

With the affine contact model F(k) = A @ k + b of :mod:`planner.contact`, eq 5 is

    e(k) = sum_i | F_sensed(t_i) - A_i k - b_i |      (Euclidean norm per sample, N)

minimised over k = (k1, k2) in a box (default [0, 5]^2 N m/rad). e is convex: a sum of norms of
affine maps. Two methods share one interface, :func:`estimate`:

* ``"nelder_mead"``, the paper's: Nelder-Mead (scipy; MATLAB's fminsearch in the paper) from
  ``starts`` = 100 uniform random starts in the box, drawn from the given generator, keeping the
  best. scipy's bounded Nelder-Mead clips every trial vertex into the box, so each run solves the
  same box-constrained problem (the paper's fminsearch was unbounded); the result is clipped
  again for safety. The tolerances are tighter than fminsearch's 1e-4 defaults so the two methods
  can be compared at 1e-6.
* ``"direct"``: one global solve exploiting convexity, no restarts. Start at the box-constrained
  least-squares solution (exact when the data fit the model, e(k) = 0); then projected Newton on
  the smoothed objective sum_i sqrt(|res_i|^2 + eps^2), eps starting at 1e-2 of the mean residual
  and shrinking by 1e-4 per stage until it is below 1e-8 of every residual or 1e-13 of the mean
  residual. Each Newton step minimises the local quadratic model exactly over the box (2
  variables: the interior point or one of the four clipped edge minimisers), followed by an
  Armijo line search. Since 0 <= sqrt(r^2 + eps^2) - r <= eps, the result is within
  N eps_final of the global minimum of e. When the minimum is a kink (some samples fitted
  exactly, e.g. partly noise-free data), each stage tries to snap to it and certify it by the
  subgradient condition, which saves the slow final stages. A kink may be a point or, with
  samples that touch one beam only (rank-1 A_i, whose sensed force shares the model's normal,
  as in MuJoCo's data), a line, along which the other terms are minimised in 1-D.

Degenerate cases: a beam whose column of A is zero in every sample (never in contact) leaves its
k unobservable; it is reported as NaN with ``observable`` False and the other k is estimated
alone. Samples with no contact contribute the constant |F_sensed - b| (= |F_sensed|) to e.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import Literal

import numpy as np

Method = Literal["direct", "nelder_mead"]
METHODS: tuple[str, ...] = ("direct", "nelder_mead")


@dataclass(frozen=True)
class Estimate:
    """The result of :func:`estimate` (eq 5).

    k1, k2       estimated stiffness, N m/rad; NaN if that beam was never in contact
    residual     e(k-hat), the objective of eq 5, N
    samples      number of sensed samples N in the objective
    contact_samples  per beam, samples whose column of A is non-zero (beam in contact)
    observable   per beam, whether its k enters the objective at all
    method       "direct" or "nelder_mead"
    solve_s      wall time of the solve, s
    evaluations  objective (direct: Newton-step) evaluations
    """

    k1: float
    k2: float
    residual: float
    samples: int
    contact_samples: tuple[int, int]
    observable: tuple[bool, bool]
    method: str
    solve_s: float
    evaluations: int

    @property
    def k(self) -> np.ndarray:
        """(k1, k2), shape (2,)."""
        return np.array([self.k1, self.k2])

    def relative_error(self, k_true: np.ndarray | tuple[float, float]) -> np.ndarray:
        """|k-hat_i - k_i| / k_i per beam (section 2.4), shape (2,); NaN for an unobservable k."""
        k_true = np.asarray(k_true, dtype=float)
        if k_true.shape != (2,) or not np.all(k_true > 0):
            raise ValueError(f"k_true must be two positive stiffnesses, got {k_true!r}")
        return np.abs(self.k - k_true) / k_true

    def as_dict(self) -> dict[str, float | int | str | None]:
        """The result JSON's ``estimate`` object (NaN as null)."""

        def num(x: float) -> float | None:
            return None if math.isnan(x) else float(x)

        return {
            "k1": num(self.k1),
            "k2": num(self.k2),
            "method": self.method,
            "residual": float(self.residual),
            "samples": self.samples,
            "solve_s": float(self.solve_s),
        }


def objective(
    A: np.ndarray, b: np.ndarray, F_sensed: np.ndarray, k: np.ndarray | tuple[float, float]
) -> float:
    """Eq 5: e(k) = sum_i |F_sensed_i - A_i k - b_i|; A (N, 3, 2), b and F_sensed (N, 3), k (2,)."""
    A, b, F_sensed = _validate(A, b, F_sensed)
    k = np.asarray(k, dtype=float)
    return float(np.linalg.norm(F_sensed - b - A @ k, axis=1).sum())


def estimate(
    A: np.ndarray,
    b: np.ndarray,
    F_sensed: np.ndarray,
    *,
    method: Method = "direct",
    rng: np.random.Generator | None = None,
    bounds: tuple[float, float] = (0.0, 5.0),
    starts: int = 100,
    xatol: float = 1e-10,
    fatol: float = 1e-13,
) -> Estimate:
    """Estimate (k1, k2) minimising eq 5 over the box ``bounds``^2.

    A (N, 3, 2), b (N, 3): the contact model F(k) = A @ k + b (``planner.contact.contact_model``);
    F_sensed (N, 3): the sensed total contact force on the body, world frame, N. ``rng`` is needed
    by "nelder_mead" (its random starts); ``starts``, ``xatol`` and ``fatol`` are Nelder-Mead's.
    """
    if method not in METHODS:
        raise ValueError(f"method must be one of {METHODS}, got {method!r}")
    if method == "nelder_mead" and not isinstance(rng, np.random.Generator):
        raise ValueError(f"method 'nelder_mead' needs rng, a numpy.random.Generator; got {rng!r}")
    lo, hi = (float(x) for x in bounds)
    if not (math.isfinite(lo) and math.isfinite(hi) and lo < hi):
        raise ValueError(f"bounds must be finite with lower < upper, got {bounds!r}")
    if starts < 1:
        raise ValueError(f"starts must be >= 1, got {starts!r}")
    A, b, F_sensed = _validate(A, b, F_sensed)

    start = time.perf_counter()
    target = F_sensed - b  # (N, 3): what A k must explain
    in_contact = np.any(A != 0, axis=1)  # (N, 2)
    observable = in_contact.any(axis=0)
    rows = in_contact.any(axis=1)
    constant = float(np.linalg.norm(target[~rows], axis=1).sum())
    A_red = A[rows][:, :, observable]  # (m, 3, n)
    r_red = target[rows]
    k = np.full(2, np.nan)
    evaluations = 0
    if observable.any():
        if method == "direct":
            k_red, evaluations = _solve_direct(A_red, r_red, lo, hi)
        else:
            assert rng is not None
            k_red, evaluations = _solve_nelder_mead(
                A_red, r_red, lo, hi, rng=rng, starts=starts, xatol=xatol, fatol=fatol
            )
        k[observable] = k_red
        residual = constant + _norms(A_red, r_red, k_red).sum()
    else:
        residual = constant
    solve_s = time.perf_counter() - start
    return Estimate(
        k1=float(k[0]),
        k2=float(k[1]),
        residual=float(residual),
        samples=int(A.shape[0]),
        contact_samples=(int(in_contact[:, 0].sum()), int(in_contact[:, 1].sum())),
        observable=(bool(observable[0]), bool(observable[1])),
        method=method,
        solve_s=solve_s,
        evaluations=evaluations,
    )


def _norms(A: np.ndarray, r: np.ndarray, k: np.ndarray) -> np.ndarray:
    """|r_i - A_i k| per sample, (m,); A (m, 3, n), r (m, 3), k (n,)."""
    return np.linalg.norm(r - A @ k, axis=1)


def _solve_nelder_mead(
    A: np.ndarray,
    r: np.ndarray,
    lo: float,
    hi: float,
    *,
    rng: np.random.Generator,
    starts: int,
    xatol: float,
    fatol: float,
) -> tuple[np.ndarray, int]:
    # imported here: scipy.optimize costs a process more to import than a run's planning, and
    # only this method needs it
    from scipy.optimize import minimize

    n = A.shape[2]
    box = [(lo, hi)] * n
    options = {"xatol": xatol, "fatol": fatol, "maxiter": 2000 * n, "maxfev": 4000 * n}
    best_k, best_f, evaluations = None, math.inf, 0
    for x0 in rng.uniform(lo, hi, size=(starts, n)):
        result = minimize(
            lambda k: float(_norms(A, r, k).sum()),
            x0,
            method="Nelder-Mead",
            bounds=box,
            options=options,
        )
        evaluations += int(result.nfev)
        if result.fun < best_f:
            best_k, best_f = np.clip(result.x, lo, hi), float(result.fun)
    assert best_k is not None
    return best_k, evaluations


def _solve_direct(A: np.ndarray, r: np.ndarray, lo: float, hi: float) -> tuple[np.ndarray, int]:
    """Global minimiser of sum_i |r_i - A_i k| over [lo, hi]^n, n in (1, 2); A (m, 3, n).

    Returns k (n,) and the number of Newton steps taken.
    """
    m, _, n = A.shape
    lower, upper = np.full(n, lo), np.full(n, hi)
    stacked = A.reshape(3 * m, n)  # rows of all samples: the least-squares system
    gram = stacked.T @ stacked
    ridge = 1e-14 * max(float(np.trace(gram)), 1e-300) * np.eye(n)  # only guards a singular H
    k = np.linalg.lstsq(stacked, r.reshape(-1), rcond=None)[0]
    if np.any(k < lower) or np.any(k > upper):
        k = _box_qp(-stacked.T @ r.reshape(-1), gram + ridge, lower, upper)
    scale = float(_norms(A, r, k).mean())
    if scale <= 1e-12 * float(np.linalg.norm(r, axis=1).mean()):
        return k, 0  # the data fit the model to rounding: e ~ 0 is the global minimum

    # Rounding noise of an objective evaluation: res = r - A k cancels digits of |r|.
    noise = 16 * np.finfo(float).eps * float(np.linalg.norm(r, axis=1).sum())
    steps, eps = 0, 1e-2 * scale
    while True:
        for _ in range(_MAX_NEWTON):
            res = r - A @ k  # (m, 3)
            soft = np.sqrt(np.sum(res * res, axis=1) + eps * eps)  # (m,)
            atr = np.einsum("mji,mj->mi", A, res)  # (m, n): A_i^T res_i
            grad = -np.sum(atr / soft[:, None], axis=0)
            hess = (stacked.T * np.repeat(1 / soft, 3)) @ stacked - (atr.T / soft**3) @ atr
            step = _box_qp(grad, hess + ridge, lower - k, upper - k)
            steps += 1
            slope = float(grad @ step)
            tiny = 1e-13 * (1 + float(np.max(np.abs(k))))
            if not slope < 0 or float(np.max(np.abs(step))) <= tiny:
                break  # converged (or no descent direction left) at this eps
            accepted = _armijo(A, r, eps, k, step, float(soft.sum()), slope, lower, upper, noise)
            if accepted is None:
                break
            k = accepted
        # Stop once eps is negligible: below rounding against every residual (the smoothed and the
        # exact objective then agree to ~1e-16 relative, and so do their minimisers), or absolutely.
        norms = _norms(A, r, k)
        if eps <= 1e-8 * float(norms.min()) or eps <= 1e-13 * scale:
            return k, steps
        kink = _kink_near(A, r, norms, 100 * eps, lower, upper, noise)
        if kink is not None:
            return kink, steps
        eps *= 1e-4


_MAX_NEWTON = 50


def _kink_near(
    A: np.ndarray,
    r: np.ndarray,
    norms: np.ndarray,
    radius: float,
    lower: np.ndarray,
    upper: np.ndarray,
    noise: float,
) -> np.ndarray | None:
    """Try the kinks the current point is near: the samples with |res_i| <= ``radius``, and each
    set of the j best-fitted of them (a sample fitted exactly by accident of the smoothing is
    then left out)."""
    order = np.argsort(norms)
    count = int(np.sum(norms <= radius))
    for j in range(count, 0, -1):
        near = np.zeros(len(norms), bool)
        near[order[:j]] = True
        kink = _certified_kink(A, r, near, lower, upper, noise)
        if kink is not None:
            return kink
    return None


def _certified_kink(
    A: np.ndarray,
    r: np.ndarray,
    near: np.ndarray,
    lower: np.ndarray,
    upper: np.ndarray,
    noise: float,
) -> np.ndarray | None:
    """The minimiser, if it is a kink of e where the ``near`` samples are fitted exactly.

    The samples fitted exactly fix k (their rows have rank n) or, with rank 1 of n = 2, a line
    of k: a sample touching one beam has a rank-1 A_i, and since its modelled and sensed forces
    share the contact normal, |res_i| is |u| |s - v.k|, a V-shaped kink along a line. Snap to
    the least-squares fit of the near samples (on a line, minimise the other terms along it, a
    1-D convex problem); if it fits them to rounding and lies inside the box, it is optimal when
    0 is in the subdifferential: sum_S A_i^T u_i = g (the gradient of the other terms) for some
    |u_i| <= 1. The least-norm u is tried (a sufficient test). None if the test fails, so the
    continuation carries on.
    """
    n = A.shape[2]
    if not near.any() or near.all():
        return None
    sub = A[near].reshape(-1, n)
    rank = int(np.linalg.matrix_rank(sub))
    if rank == 0:
        return None
    k = np.linalg.lstsq(sub, r[near].reshape(-1), rcond=None)[0]
    if float(_norms(A[near], r[near], k).max()) > noise:
        return None
    if rank < n:
        direction = np.linalg.svd(sub)[2][-1]  # the null direction of the near rows
        k = _line_minimum(A[~near], r[~near], k, direction, lower, upper)
        if k is None:
            return None
    if np.any(k <= lower) or np.any(k >= upper):
        return None
    res = r[~near] - A[~near] @ k
    res_norm = np.linalg.norm(res, axis=1, keepdims=True)
    if np.any(res_norm <= noise):
        return None  # another sample is (nearly) at its kink too: not smooth there
    g = -np.einsum("mji,mj->i", A[~near], res / res_norm)
    u = np.linalg.pinv(sub.T) @ g  # least-norm solution of sub^T u = g, (3 |S|,)
    if float(np.linalg.norm(sub.T @ u - g)) > 1e-9 * max(float(np.linalg.norm(g)), 1e-300):
        return None
    if float(np.linalg.norm(u.reshape(-1, 3), axis=1).max()) < 1 - 1e-9:
        return k
    return None


def _line_minimum(
    A: np.ndarray,
    r: np.ndarray,
    k0: np.ndarray,
    direction: np.ndarray,
    lower: np.ndarray,
    upper: np.ndarray,
) -> np.ndarray | None:
    """argmin over t of sum_j |r_j - A_j (k0 + t direction)| with k0 + t direction in the box,
    by safeguarded Newton on the derivative (bisection when a step leaves the bracket). None if
    the line misses the box or a term is at its own kink (not smooth)."""
    with np.errstate(divide="ignore", invalid="ignore"):
        t_lo_hi = np.stack([(lower - k0) / direction, (upper - k0) / direction])
    finite = np.isfinite(t_lo_hi).all(axis=0)
    if not finite.any():
        return None
    bounds = np.sort(t_lo_hi[:, finite], axis=0)
    lo, hi = float(bounds[0].max()), float(bounds[1].min())
    if not lo < hi:
        return None
    a = A @ direction  # (m, 3): how each residual moves along the line
    base = r - A @ k0

    def derivatives(t: float) -> tuple[float, float] | None:
        res = base - t * a
        norm = np.linalg.norm(res, axis=1)
        if np.any(norm <= 1e-300):
            return None
        proj = np.einsum("mj,mj->m", a, res)
        d1 = -float(np.sum(proj / norm))
        d2 = float(np.sum(np.einsum("mj,mj->m", a, a) / norm - proj**2 / norm**3))
        return d1, d2

    ends = derivatives(lo), derivatives(hi)
    if ends[0] is None or ends[1] is None:
        return None
    if ends[0][0] >= 0:
        return k0 + lo * direction  # increasing along the whole segment: the low end
    if ends[1][0] <= 0:
        return k0 + hi * direction
    t = 0.5 * (lo + hi)
    for _ in range(100):
        d = derivatives(t)
        if d is None:
            return None
        d1, d2 = d
        if d1 > 0:
            hi = t
        else:
            lo = t
        step = t - d1 / d2 if d2 > 0 else 0.5 * (lo + hi)
        t_new = step if lo < step < hi else 0.5 * (lo + hi)
        if abs(t_new - t) <= 1e-15 * (1 + abs(t)):
            t = t_new
            break
        t = t_new
    return k0 + t * direction


def _armijo(
    A: np.ndarray,
    r: np.ndarray,
    eps: float,
    k: np.ndarray,
    step: np.ndarray,
    f0: float,
    slope: float,
    lower: np.ndarray,
    upper: np.ndarray,
    noise: float,
) -> np.ndarray | None:
    """Backtrack along k + t step until the smoothed objective decreases enough (Armijo).

    The test allows the evaluation's rounding ``noise``, so a converged Newton step is accepted
    rather than halved away. Returns the accepted point, clipped into the box against rounding.
    """
    t, allowance = 1.0, noise
    while t > 1e-10:
        trial = np.clip(k + t * step, lower, upper)
        res = r - A @ trial
        if (
            np.sqrt(np.sum(res * res, axis=1) + eps * eps).sum()
            <= f0 + 1e-4 * t * slope + allowance
        ):
            return trial
        t *= 0.5
    return None


def _box_qp(g: np.ndarray, H: np.ndarray, lower: np.ndarray, upper: np.ndarray) -> np.ndarray:
    """argmin g.d + d.H.d / 2 over lower <= d <= upper, exactly, for n = 1 or 2; H (n, n) PSD."""
    n = g.shape[0]
    if n == 1:
        if H[0, 0] > 0:
            return np.clip(-g / H[0, 0], lower, upper)
        return np.where(g > 0, lower, upper)

    def value(d: np.ndarray) -> float:
        return float(g @ d + 0.5 * d @ H @ d)

    candidates = []
    det = H[0, 0] * H[1, 1] - H[0, 1] * H[1, 0]
    if det > 1e-14 * (H[0, 0] * H[1, 1]) and det > 0:
        d = np.array([H[0, 1] * g[1] - H[1, 1] * g[0], H[1, 0] * g[0] - H[0, 0] * g[1]]) / det
        if np.all(d >= lower) and np.all(d <= upper):
            return d  # convex: a feasible stationary point is the minimum
    for fixed in (0, 1):  # each edge of the box: one coordinate at a bound, the other clipped
        free = 1 - fixed
        for bound in (lower[fixed], upper[fixed]):
            d = np.empty(2)
            d[fixed] = bound
            linear = g[free] + H[free, fixed] * bound
            if H[free, free] > 0:
                d[free] = np.clip(-linear / H[free, free], lower[free], upper[free])
            else:
                d[free] = lower[free] if linear > 0 else upper[free]
            candidates.append(d)
    return min(candidates, key=value)


def _validate(
    A: np.ndarray, b: np.ndarray, F_sensed: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    A, b, F_sensed = (np.asarray(x, dtype=float) for x in (A, b, F_sensed))
    if A.ndim != 3 or A.shape[1:] != (3, 2):
        raise ValueError(f"A must have shape (N, 3, 2), got {A.shape}")
    n = A.shape[0]
    for name, x in (("b", b), ("F_sensed", F_sensed)):
        if x.shape != (n, 3):
            raise ValueError(f"{name} must have shape (N, 3) = ({n}, 3), got {x.shape}")
    for name, x in (("A", A), ("b", b), ("F_sensed", F_sensed)):
        if not np.all(np.isfinite(x)):
            raise ValueError(f"{name} must be finite, got {np.count_nonzero(~np.isfinite(x))} bad")
    return A, b, F_sensed
