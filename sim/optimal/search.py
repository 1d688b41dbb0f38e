"""The trajectory optimiser (docs/optimal.md): the least eq 8 energy of a traversal, searched over
the controller families of :mod:`sim.optimal.families` with CMA-ES, every candidate simulated by the
one run loop on the run's own world, so the optimum's energy is what a run of it spends.

Two problems:

- ``free``: from rest at X0 with the true k known and no sensing phase: the least any strategy
  could spend under the same limits;
- ``after_sensing``: the force-feedback protocol's path (push at v_X until first contact +
  Delta_t, the same seed), free from control start: the least force feedback could spend.

The landscape has several basins (push the beams over, or roll through the gap), and a search
started in one stays there, so the search starts from every strategy's own motion (fitted into
each family) and from random points, and each strategy that can run the problem is itself a
candidate (an incumbent): the optimum is never worse than any of them. CMA-ES runs per family from
the family's best start. Seeded by the config's seed: the same config gives the same answer.

Infeasible candidates (stuck, failed, past the time limit) cost their energy plus a penalty that
grows with the distance still to go, so that every feasible candidate ranks above them.
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from multiprocessing import get_context
from typing import Any

import numpy as np

from planner.avoidance import slice_clearance_roll
from planner.params import BodyParams, Geometry
from sim.config import RunConfig
from sim.loop import LoopStart, run_strategy
from sim.optimal.families import (
    DURATION,
    FAMILIES,
    Family,
    FamilySpec,
    Problem,
    Profile,
    ProfileController,
    default_profile,
    profile_from_motion,
    speed_knot_fractions,
)
from sim.protocol import START_X, TRAVERSED_X
from sim.result import RunResult
from sim.strategies.base import Strategy
from sim.world import World, beam_params, build_world

OPTIMISER_VERSION = 2  # bump when the search or its families change what they find
PENALTY_MJ = 300.0  # added to an infeasible candidate's energy
PENALTY_PER_M = 3000.0  # mJ per metre still to go at the end of an infeasible candidate
EVALUATION_RECORD_HZ = 10.0  # candidates need no series; the energy does not depend on it
RANDOM_STARTS = 2  # random starting points per family
SIGMA0 = 0.05  # CMA-ES initial step, in the [-1, 1] parameter cube

StrategyFactory = Callable[[RunConfig, World], Strategy]

# The strategies whose own motion is a candidate, per problem (the limited push when limits
# apply; force feedback's full run is a free-problem trajectory too).
INCUMBENTS: dict[
    str, tuple[tuple[str, str | None], ...]
] = {  # (strategy, force feedback's tracker)
    "free": (
        ("push", None),
        ("avoid", None),
        ("force_feedback", "eq7"),
        ("force_feedback", "refined"),
    ),
    "after_sensing": (("push", None), ("force_feedback", "eq7"), ("force_feedback", "refined")),
}


@dataclass(frozen=True)
class Candidate:
    """One evaluated candidate: a family's parameters, or a strategy of the registry."""

    source: str  # where it came from, e.g. "avoid", "roll: fit of avoid", "roll: cma"
    family: Family | None  # None for a strategy
    strategy: str | None  # the registry name of a strategy candidate
    theta: tuple[float, ...]  # the family's parameters (empty for a strategy)
    cost_mj: float  # energy, plus the penalty when infeasible
    energy_mj: float
    outcome: str
    tracker: str | None = None  # force feedback's tracker, for a force-feedback candidate

    @property
    def feasible(self) -> bool:
        return self.outcome == "traversed"

    def to_dict(self) -> dict[str, Any]:
        return {
            "source": self.source,
            "family": self.family,
            "strategy": self.strategy,
            "theta": list(self.theta),
            "cost_mj": self.cost_mj,
            "energy_mj": self.energy_mj,
            "outcome": self.outcome,
            "tracker": self.tracker,
        }

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> Candidate:
        return cls(
            source=str(data["source"]),
            family=data["family"],
            strategy=data["strategy"],
            theta=tuple(float(v) for v in data["theta"]),
            cost_mj=float(data["cost_mj"]),
            energy_mj=float(data["energy_mj"]),
            outcome=str(data["outcome"]),
            tracker=data.get("tracker"),
        )


@dataclass(frozen=True)
class Optimum:
    """What :func:`optimise` found: the best feasible candidate, every incumbent strategy's own
    energy, and each family search's convergence: (evaluations so far, best cost so far, mJ)."""

    problem: Problem
    best: Candidate
    incumbents: tuple[Candidate, ...]
    convergence: dict[str, tuple[tuple[int, float], ...]]
    evaluations: int
    wall_s: float
    version: int = OPTIMISER_VERSION

    @property
    def energy_mj(self) -> float:
        return self.best.energy_mj

    def to_dict(self) -> dict[str, Any]:
        return {
            "problem": self.problem,
            "energy_mj": self.energy_mj,
            "best": self.best.to_dict(),
            "incumbents": [c.to_dict() for c in self.incumbents],
            "convergence": {k: [list(p) for p in v] for k, v in self.convergence.items()},
            "evaluations": self.evaluations,
            "wall_s": self.wall_s,
            "version": self.version,
        }

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> Optimum:
        problem = data["problem"]
        if problem not in ("free", "after_sensing"):
            raise ValueError(f"problem must be free or after_sensing, got {problem!r}")
        return cls(
            problem=problem,
            best=Candidate.from_dict(data["best"]),
            incumbents=tuple(Candidate.from_dict(c) for c in data["incumbents"]),
            convergence={
                k: tuple((int(n), float(e)) for n, e in v) for k, v in data["convergence"].items()
            },
            evaluations=int(data["evaluations"]),
            wall_s=float(data["wall_s"]),
            version=int(data["version"]),
        )


def family_spec(family: Family, problem: Problem) -> FamilySpec:
    """A family's parameters per problem: the attitude on the X clock from rest, on the time
    clock after sensing (the body starts pressed into the beams and may roll in place)."""
    return FamilySpec(family, "x" if problem == "free" else "time")


def family_controller(
    config: RunConfig, world: World, family: Family, theta: Sequence[float], problem: Problem
) -> ProfileController:
    """The controller of a family candidate on ``config``'s protocol."""
    spec = family_spec(family, problem)
    return ProfileController(
        profile=spec.decode(np.asarray(theta, dtype=float)),
        body=world.body,
        after_sensing=problem == "after_sensing",
        delay_s=config.control.sensorimotor_delay_s,
        horizon_s=config.time_limit_s,
    )


def cost_of(result: RunResult) -> float:
    """A run's cost for the search (module docstring), mJ."""
    energy = result.energy.total_mj
    if result.outcome == "traversed":
        return energy
    final_x = result.summary()["final_x_m"]
    shortfall = max(0.0, TRAVERSED_X - (final_x if final_x is not None else -math.inf))
    return energy + PENALTY_MJ + PENALTY_PER_M * min(shortfall, 1.0)


# -- evaluation, in this process or in a pool of worker processes --------------------------------
Job = tuple[Family, tuple[float, ...]]  # a family and its parameters
Score = tuple[float, float, str]  # cost (mJ), energy (mJ), outcome


@dataclass(frozen=True)
class EvaluationContext:
    """What evaluating a candidate needs: the run's config, its world, the problem and, for a
    strategy's internal model, the state to start from."""

    config: RunConfig
    world: World
    problem: Problem
    start: LoopStart | None = None

    @classmethod
    def of(
        cls, config: RunConfig, problem: Problem, start: LoopStart | None = None
    ) -> EvaluationContext:
        config = config.replace(record_hz=EVALUATION_RECORD_HZ)
        return cls(config, build_world(config), problem, start)

    def evaluate(self, job: Job) -> Score:
        family, theta = job
        controller = family_controller(self.config, self.world, family, theta, self.problem)
        result = run_strategy(
            self.config, controller, world=self.world, start=self.start, settle=True
        )
        return cost_of(result), result.energy.total_mj, result.outcome

    def confirms(self, candidate: Candidate) -> bool:
        """Whether a family candidate the search scored (settling early) traverses when run in
        full, as a run of the optimum will be."""
        assert candidate.family is not None
        controller = family_controller(
            self.config, self.world, candidate.family, candidate.theta, self.problem
        )
        result = run_strategy(self.config, controller, world=self.world, start=self.start)
        return result.outcome == "traversed"


_POOL_CONTEXT: list[EvaluationContext] = []  # a pool worker's context, set once by its initializer


def _init_worker(config_dict: dict[str, Any], problem: Problem) -> None:
    _POOL_CONTEXT[:] = [EvaluationContext.of(RunConfig.from_dict(config_dict), problem)]


def _evaluate_in_worker(job: Job) -> Score:
    return _POOL_CONTEXT[0].evaluate(job)


class Evaluator:
    """Evaluates batches of family candidates, on ``workers`` processes (1: in this one)."""

    def __init__(
        self,
        config: RunConfig,
        problem: Problem,
        *,
        workers: int = 1,
        start: LoopStart | None = None,
    ):
        self.count = 0
        self.pool: ProcessPoolExecutor | None = None
        self.context: EvaluationContext | None = None
        if workers > 1 and start is None:
            self.pool = ProcessPoolExecutor(
                max_workers=workers,
                mp_context=get_context("spawn"),
                initializer=_init_worker,
                initargs=(config.to_dict(), problem),
            )
        else:
            self.context = EvaluationContext.of(config, problem, start)

    def __call__(self, jobs: list[Job]) -> list[Score]:
        self.count += len(jobs)
        if self.context is not None:
            return [self.context.evaluate(job) for job in jobs]
        assert self.pool is not None
        return list(self.pool.map(_evaluate_in_worker, jobs))

    def close(self) -> None:
        if self.pool is not None:
            self.pool.shutdown()


# -- warm starts -------------------------------------------------------------------------------
def _motion_start(result: RunResult, problem: Problem) -> float:
    """Where a recorded motion becomes the problem's own: 0 for the free problem, force
    feedback's control start after sensing (first contact + Delta_t)."""
    if problem == "free":
        return 0.0
    delay = float(result.config["control"]["sensorimotor_delay_s"])
    return (result.first_contact_s or 0.0) + delay


def _clearance_profile(
    spec: FamilySpec, geometry: Geometry, *, speed: float, x_start: float
) -> Profile:
    """The shape the free roll-through optimum takes (docs/optimal.md): on the way in, roll up
    to the clearance roll of the body's section at the plates and peak at the hinges; past them
    let go, so the roll falls back for free; a slow steady speed from ``x_start``. A point of
    the family's space, not a strategy."""
    profile = default_profile(spec, speed=speed)
    xs = np.asarray(spec.roll_at)
    if spec.clock == "time":  # where the steady motion is at each knot's time
        xs = x_start + speed * profile.duration * xs
    need = slice_clearance_roll(xs, geometry=geometry)
    peak = float(slice_clearance_roll(np.zeros(1), geometry=geometry)[0])
    roll = np.where(xs <= 0.0, np.maximum(need, peak * np.clip((xs + 0.12) / 0.12, 0, 1)), need)
    return dataclasses.replace(profile, release_x=0.05, roll=roll + np.radians(0.5))


def _roll_in_place_profile(
    spec: FamilySpec, geometry: Geometry, *, speed: float, x_start: float, side: float
) -> Profile:
    """The shape the after-sensing optimum takes with the body pressed into stiff beams
    (docs/optimal.md): stop at once, roll in place to near the clearance roll on the side the
    body leans to, then go on at ``speed`` and let go past the beams. On the time clock."""
    peak = float(slice_clearance_roll(np.zeros(1), geometry=geometry)[0]) - np.radians(2.0)
    duration = min(max(1.5 * (TRAVERSED_X - x_start) / speed, DURATION[0]), DURATION[1])
    at = np.asarray(spec.roll_at)
    shape = np.interp(at, [0.0, 0.25, 0.45, 0.55, 1.0], [0.0, 1.0, 1.0, 0.0, 0.0])
    speeds = np.where(speed_knot_fractions(spec.n_speed) < 0.2, 0.0, speed)
    return Profile(
        spec.family,
        duration,
        0.09,
        speeds,
        (1.0 if side >= 0 else -1.0) * peak * shape,
        np.zeros(spec.n_pitch),
        spec.clock,
        lean_s=0.3 if spec.family == "lean" else 0.0,
        seed_torque=(0.005 if side >= 0 else -0.005) if spec.family == "lean" else 0.0,
    )


PRIOR_SPEEDS: dict[Family, tuple[float, ...]] = {
    "push": (0.02, 0.025),
    "roll": (0.025, 0.045),
    "lean": (0.02, 0.04),
}


@dataclass(frozen=True)
class Motion:
    """A recorded run whose motion from ``t0`` on seeds the search (fitted into each family)."""

    name: str
    result: RunResult
    t0: float


def _starts(
    family: Family,
    problem: Problem,
    motions: Sequence[Motion],
    geometry: Geometry,
    rng: np.random.Generator,
    random_starts: int,
) -> list[tuple[str, np.ndarray]]:
    """Starting points of one family: each motion fitted into it, the shapes the optimum takes
    (docs/optimal.md) at a few slow speeds, and random points."""
    spec = family_spec(family, problem)
    x_start, side = START_X, 1.0
    if motions:  # where the problem starts, and the side the first motion rolls to
        s = motions[0].result.series
        x_start = float(np.interp(motions[0].t0, s["t_s"], s["x_m"]))
        side = float(s["roll_rad"][np.argmax(np.abs(s["roll_rad"]))])
    out: list[tuple[str, np.ndarray]] = []
    for motion in motions:
        profile = profile_from_motion(spec, motion.result.series, t0=motion.t0)
        out.append((f"{family}: fit of {motion.name}", spec.encode(profile)))
    for speed in PRIOR_SPEEDS[family]:
        if family == "push":
            prior, shape = default_profile(spec, speed=speed), "steady"
        elif spec.clock == "x":
            prior = _clearance_profile(spec, geometry, speed=speed, x_start=x_start)
            shape = "clearance roll"
        else:
            prior = _roll_in_place_profile(spec, geometry, speed=speed, x_start=x_start, side=side)
            shape = "roll in place"
        out.append((f"{family}: {shape} at {speed:g} m/s", spec.encode(prior)))
    for i in range(random_starts):
        out.append((f"{family}: random {i}", rng.uniform(-1.0, 1.0, spec.dim)))
    return out


def search_families(
    evaluate: Evaluator,
    *,
    problem: Problem,
    motions: Sequence[Motion],
    geometry: Geometry,
    budget: int,
    rng: np.random.Generator,
    random_starts: int = RANDOM_STARTS,
    families: Sequence[Family] = FAMILIES,
    progress: Callable[[int, int, float], None] | None = None,
    done: int = 0,
) -> tuple[list[Candidate], dict[str, tuple[tuple[int, float], ...]]]:
    """The families' part of the search: every family's starts, one batch each, then CMA-ES from
    each family's best start with the rest of ``budget`` evaluations shared by promise, over
    ``families``. Returns every evaluated candidate and each family's convergence."""
    candidates: list[Candidate] = []
    convergence: dict[str, list[tuple[int, float]]] = {}
    started: dict[Family, list[tuple[str, np.ndarray, float]]] = {}
    total = done + budget
    for family in families:
        starts = _starts(family, problem, motions, geometry, rng, random_starts)
        starts = starts[: max(1, budget // len(families))]
        scored = evaluate([(family, tuple(float(v) for v in th)) for _, th in starts])
        trail = convergence.setdefault(family, [])
        best_cost = math.inf
        for (source, theta), (cost, energy, outcome) in zip(starts, scored, strict=True):
            candidates.append(_candidate(source, family, theta, cost, energy, outcome))
            best_cost = min(best_cost, cost)
            trail.append((len(trail) + 1, best_cost))
        started[family] = [
            (src, th, c) for (src, th), (c, _, _) in zip(starts, scored, strict=True)
        ]
        done += len(starts)
    overall = [min(c.cost_mj for c in candidates)]

    def report(n: int, best_family: float) -> None:
        overall[0] = min(overall[0], best_family)
        if progress is not None:
            progress(n, total, overall[0])

    report(done, overall[0])
    for family, share in _shares(started, total - done).items():
        if share <= 0:
            continue
        _, theta, _ = min(started[family], key=lambda s: s[2])
        found = _cma(family, theta, share, evaluate, rng, convergence[family], report, done)
        candidates += found
        done += len(found)
    return candidates, {k: tuple(v) for k, v in convergence.items()}


# -- the search --------------------------------------------------------------------------------
def optimise(
    config: RunConfig,
    *,
    make_strategy: StrategyFactory,
    problem: Problem | None = None,
    budget: int | None = None,
    workers: int = 1,
    progress: Callable[[int, int, float], None] | None = None,
) -> Optimum:
    """The least-energy traversal of ``config``'s world (module docstring).

    ``make_strategy`` builds the incumbent strategies (the registry's factory: this module does
    not import the registry, which offers the optimiser as a strategy). ``problem`` and
    ``budget`` (simulated candidates, incumbents included) default to ``config.optimal``;
    ``workers`` processes evaluate the candidates. ``progress(done, budget, best_mj)`` is
    called after each batch.
    """
    t0 = time.perf_counter()
    problem = problem or _problem(config.optimal.problem)
    budget = config.optimal.budget if budget is None else budget
    if budget < 1:
        raise ValueError(f"budget must be >= 1 simulated traversal, got {budget!r}")
    rng = np.random.default_rng(config.seed)
    limited = _limited_config(config)
    geometry = Geometry(body=BodyParams(), beams=beam_params(config))

    incumbents: list[Candidate] = []
    motions: dict[str, RunResult] = {}
    for name, tracker in INCUMBENTS[problem]:
        strategy = "push_limited" if name == "push" and config.control.limits else name
        run_config = limited.replace(strategy=strategy, record_hz=500.0)
        if tracker is not None:
            run_config = run_config.replace(**{"control.tracker": tracker})
        world = build_world(run_config)
        result = run_strategy(run_config, make_strategy(run_config, world), world=world)
        label = strategy if tracker is None else f"{strategy} ({tracker})"
        incumbents.append(
            Candidate(
                source=label,
                family=None,
                strategy=strategy,
                theta=(),
                cost_mj=cost_of(result),
                energy_mj=result.energy.total_mj,
                outcome=result.outcome,
                tracker=tracker,
            )
        )
        motions[label] = result
    evaluate = Evaluator(limited, problem, workers=workers)
    confirm = EvaluationContext.of(limited, problem)
    try:
        found, convergence = search_families(
            evaluate,
            problem=problem,
            motions=[Motion(name, r, _motion_start(r, problem)) for name, r in motions.items()],
            geometry=geometry,
            budget=max(0, budget - len(incumbents)),
            rng=rng,
            progress=progress,
            done=len(incumbents),
        )
    finally:
        evaluate.close()
    candidates = incumbents + found
    best = best_confirmed(candidates, confirm)
    return Optimum(
        problem=problem,
        best=best,
        incumbents=tuple(incumbents),
        convergence=convergence,
        evaluations=len(candidates),
        wall_s=time.perf_counter() - t0,
    )


def best_confirmed(candidates: Sequence[Candidate], context: EvaluationContext) -> Candidate:
    """The cheapest feasible candidate whose full run traverses (a strategy always does: it was
    run in full), or the cheapest of all when none is feasible."""
    for candidate in sorted((c for c in candidates if c.feasible), key=lambda c: c.cost_mj):
        if candidate.family is None or context.confirms(candidate):
            return candidate
    return min(candidates, key=lambda c: c.cost_mj)


def _shares(
    started: dict[Family, list[tuple[str, np.ndarray, float]]], left: int
) -> dict[Family, int]:
    """The CMA-ES budget of each family: none for a family with no feasible start while another
    has one (the search rarely leaves an infeasible region), else two thirds to the family whose
    best start is cheapest and the rest shared."""
    best = {f: min(c for _, _, c in s) for f, s in started.items()}
    live = [f for f in best if best[f] < PENALTY_MJ] or list(best)
    live.sort(key=lambda f: best[f])
    if len(live) == 1:
        return {live[0]: left}
    first = (2 * left) // 3
    rest = left - first
    shares = {live[0]: first}
    for i, f in enumerate(live[1:]):
        shares[f] = rest // (len(live) - 1) + (1 if i < rest % (len(live) - 1) else 0)
    return shares


def _cma(
    family: Family,
    mean: np.ndarray,
    budget: int,
    evaluate: Evaluator,
    rng: np.random.Generator,
    trail: list[tuple[int, float]],
    report: Callable[[int, float], None],
    done: int,
) -> list[Candidate]:
    """CMA-ES in the family's cube from ``mean`` for ``budget`` evaluations."""
    from cmaes import CMA  # imported here: with scipy.stats behind it, a second of every start-up

    dim = len(mean)
    bounds = np.tile([-1.0, 1.0], (dim, 1))
    popsize = 4 + int(3 * math.log(dim))
    optimizer = CMA(
        mean=np.clip(mean, -0.999, 0.999),
        sigma=SIGMA0,
        bounds=bounds,
        seed=int(rng.integers(2**31 - 1)),
        population_size=popsize,
    )
    found: list[Candidate] = []
    best = trail[-1][1] if trail else math.inf
    while len(found) < budget:
        n = min(popsize, budget - len(found))
        xs = [optimizer.ask() for _ in range(popsize)]
        scored = evaluate([(family, tuple(float(v) for v in x)) for x in xs[:n]])
        for x, (cost, energy, outcome) in zip(xs[:n], scored, strict=True):
            found.append(_candidate(f"{family}: cma", family, x, cost, energy, outcome))
            best = min(best, cost)
            trail.append((len(trail) + 1, best))
        if n < popsize:
            break
        optimizer.tell([(x, c) for x, (c, _, _) in zip(xs, scored, strict=True)])
        report(done + len(found), best)
    return found


def _candidate(
    source: str, family: Family, theta: np.ndarray, cost: float, energy: float, outcome: str
) -> Candidate:
    return Candidate(
        source=source,
        family=family,
        strategy=None,
        theta=tuple(float(v) for v in theta),
        cost_mj=float(cost),
        energy_mj=float(energy),
        outcome=outcome,
    )


def _problem(name: str) -> Problem:
    if name == "free":
        return "free"
    if name == "after_sensing":
        return "after_sensing"
    raise ValueError(f"optimal.problem must be 'free' or 'after_sensing', got {name!r}")


def _limited_config(config: RunConfig) -> RunConfig:
    """``config`` as the optimiser's candidates run it: the optimal strategy's world (limits as
    ``control.limits`` says, like avoid and force feedback)."""
    return config.replace(strategy="optimal")
