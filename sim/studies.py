"""The paper's studies as data: named lists of run configurations with seeds (paper sections 2.3,
2.4.1-2.4.3, 2.9). The CLI's ``reproduce`` and the service's sweeps both read them from here.

Where the paper is silent the choice is ours and stated here:
- estimation studies (table1, table2, fig6, table3) use k1 = k2 = 0.5 N m/rad, the
  force-feedback strategy (it is the one that senses and estimates), both oscillations
  (lateral triangle wave and the vertical sum of sines) and the paper's fixed sensing window
  (``sensing.adaptive = False``);
- table1 varies frequency at A = 1 mm, table2 varies amplitude at f = 2 Hz;
- trial j uses seed j (the seed drives the vertical sines);
- fig8 uses stiff beams (k = 0.2), no oscillation, as section 2.9 says; besides the paper's 320,
  480 and 640 ms it runs the shortest delays the protocol allows, T_s and 2 T_s (100 and 200 ms),
  to show what sensing itself costs (``FIG8_PAPER_DELAYS_MS`` marks the paper's);
- adaptive (beyond the paper) repeats tables 1-2's conditions with the strategy's default
  adaptive window (sensing goes on past T_s until each beam has been pushed);
- ksweep (beyond the paper) runs push, avoid and force feedback (with the damping-aware plan and
  with the paper's quasi-static one) over beam stiffness from 0.005 to 1 N m/rad, no oscillation:
  where each strategy wins, and where force feedback switches mode;
- every force-feedback run of the studies above uses the paper's controller, eq 7 tracking of
  the A* plan (``control.tracker = "eq7"``, sections 2.6-2.7): they reproduce it, and the
  estimation studies need not pay for a refinement;
- optimal (beyond the paper, docs/optimal.md) runs every strategy, force feedback with either
  tracker and the trajectory optimiser's two optima (``free`` and ``after_sensing``) over
  stiffness, gap, sensorimotor delay and unequal beams, no oscillation: how far each strategy
  is from the least energy of a traversal, and what the sensing protocol itself costs. The free
  problem does not depend on the delay, so the delay conditions run the after-sensing optimum
  only;
- field (beyond the paper, docs/model.md#beam-fields) crosses random fields of ``FIELD_ROWS``
  rows, each beam's k log-uniform in ``FIELD_K_RANGE``, field seed j for j < 4 x trials (20 at
  the default 5), no oscillation, the protocol's time limit per row: every strategy, force
  feedback with either tracker, and on the first ``FIELD_OPTIMAL_SEEDS`` fields the
  optimiser's free optimum, row by row (each row's from its one-row config from rest: a
  reference, not the field's optimum; each costs ``FIELD_OPTIMAL_BUDGET`` traversals).
"""

from __future__ import annotations

from dataclasses import dataclass

from sim.config import (
    BeamsConfig,
    ControlConfig,
    OptimalConfig,
    OscillationConfig,
    RunConfig,
    SensingConfig,
)

TRIALS = 5
ESTIMATION_K = 0.5
TABLE1_FREQUENCIES_HZ, TABLE1_AMPLITUDE_MM = (2.0, 4.0, 6.0), 1.0
TABLE2_AMPLITUDES_MM, TABLE2_FREQUENCY_HZ = (1.0, 2.0, 3.0), 2.0
FIG6_FREQUENCY_HZ = 6.0  # over table 2's amplitudes
TABLE3_SENSING_TIMES_MS = (25, 50, 100, 200)  # at table 2's frequency and table 1's amplitude
FLIMSY_K, STIFF_K = 0.01, 0.2
TABLE4_STRATEGIES = ("push", "push_limited", "avoid", "force_feedback")
TABLE4_BEAMS = (("stiff", STIFF_K), ("flimsy", FLIMSY_K))  # (label, k1 = k2 in N m/rad)
FIG8_PAPER_DELAYS_MS = (320, 480, 640)
FIG8_EXTRA_DELAYS_MS = (100, 200)  # T_s and 2 T_s: beyond the paper
FIG8_DELAYS_MS = (*FIG8_EXTRA_DELAYS_MS, *FIG8_PAPER_DELAYS_MS)
KSWEEP_K = (0.005, 0.01, 0.015, 0.02, 0.03, 0.05, 0.1, 0.2, 0.5, 1.0)
KSWEEP_STRATEGIES = (  # (label, strategy, plan_damping)
    ("push", "push", True),
    ("avoid", "avoid", True),
    ("force_feedback", "force_feedback", True),
    ("force_feedback, quasi-static plan", "force_feedback", False),
)
PAPER_TRACKER = "eq7"  # force feedback's controller in the paper's studies (section 2.7)
PAPER_CONTROL = ControlConfig(tracker=PAPER_TRACKER)

# The optimal study: conditions (k1, k2, gap m, delay s) and, per condition, its runs.
OPTIMAL_BUDGET = 160  # optimal.budget, simulated traversals per optimum
PAPER_GAP_M = BeamsConfig().gap  # the paper's gap d
PAPER_DELAY_S = ControlConfig().sensorimotor_delay_s  # the paper's shortest Delta_t (2.9)
OPTIMAL_STIFFNESS_K = (0.005, 0.01, 0.02, 0.05, 0.2, 1.0)  # k1 = k2, at the paper's gap and delay
OPTIMAL_GAPS_M = (0.10, 0.15, 0.20)  # at each of OPTIMAL_GAP_K, the paper's delay
OPTIMAL_GAP_K = (FLIMSY_K, STIFF_K)
OPTIMAL_DELAYS_S = (0.1, 0.64)  # at each of OPTIMAL_GAP_K, the paper's gap: after sensing only
OPTIMAL_UNEQUAL_K = (0.02, 0.4)  # (k1, k2) at the paper's gap and delay
OPTIMAL_STRATEGIES = (  # (label, strategy, force feedback's tracker or the optimum's problem)
    ("push", "push", None),
    ("push_limited", "push_limited", None),
    ("avoid", "avoid", None),
    ("force_feedback (eq7)", "force_feedback", "eq7"),
    ("force_feedback (refined)", "force_feedback", "refined"),
    ("optimal (free)", "optimal", "free"),
    ("optimal (after_sensing)", "optimal", "after_sensing"),
)

# The field study: random fields of beam rows (sim.field), every strategy on each.
FIELD_ROWS = 5
FIELD_K_RANGE = (0.005, 1.0)  # N m/rad, each beam's k log-uniform in it
FIELD_SEEDS_PER_TRIAL = 4  # fields = 4 x trials
FIELD_OPTIMAL_SEEDS = 2  # the fields the optimiser runs on (each row an optimisation)
FIELD_OPTIMAL_BUDGET = OPTIMAL_BUDGET
FIELD_STRATEGIES = (  # (label, strategy, force feedback's tracker)
    ("push", "push", None),
    ("push_limited", "push_limited", None),
    ("avoid", "avoid", None),
    ("force_feedback (refined)", "force_feedback", "refined"),
    ("force_feedback (eq7)", "force_feedback", "eq7"),
)
FIELD_OPTIMAL_LABEL = "optimal (free, row by row)"


@dataclass(frozen=True)
class StudyRun:
    labels: dict[str, str | int | float]  # what varies in this run, e.g. {"delay_ms": 320}
    config: RunConfig


@dataclass(frozen=True)
class Study:
    name: str
    title: str
    paper_ref: str  # table or figure of the paper
    runs: tuple[StudyRun, ...]


def _estimation(
    *,
    amplitude_mm: float,
    frequency_hz: float,
    trial: int,
    sensing_time_s: float = 0.1,
    position_error: str = "none",
    adaptive: bool = False,
) -> RunConfig:
    return RunConfig(
        strategy="force_feedback",
        beams=BeamsConfig(k1=ESTIMATION_K, k2=ESTIMATION_K),
        oscillation=OscillationConfig(
            lateral_amplitude_mm=amplitude_mm, frequency_hz=frequency_hz, vertical=True
        ),
        sensing=SensingConfig(
            sensing_time_s=sensing_time_s, position_error=position_error, adaptive=adaptive
        ),
        control=PAPER_CONTROL,
        seed=trial,
        time_limit_s=12.0,
    )


def _table1(trials: int) -> tuple[StudyRun, ...]:
    return tuple(
        StudyRun(
            {"frequency_hz": f, "trial": j},
            _estimation(amplitude_mm=TABLE1_AMPLITUDE_MM, frequency_hz=f, trial=j),
        )
        for f in TABLE1_FREQUENCIES_HZ
        for j in range(trials)
    )


def _table2(trials: int) -> tuple[StudyRun, ...]:
    return tuple(
        StudyRun(
            {"amplitude_mm": a, "trial": j},
            _estimation(amplitude_mm=a, frequency_hz=TABLE2_FREQUENCY_HZ, trial=j),
        )
        for a in TABLE2_AMPLITUDES_MM
        for j in range(trials)
    )


def _fig6(trials: int) -> tuple[StudyRun, ...]:
    return tuple(
        StudyRun(
            {"amplitude_mm": a, "trial": j},
            _estimation(
                amplitude_mm=a, frequency_hz=FIG6_FREQUENCY_HZ, trial=j, position_error="y_zero"
            ),
        )
        for a in TABLE2_AMPLITUDES_MM
        for j in range(trials)
    )


def _table3(trials: int) -> tuple[StudyRun, ...]:
    return tuple(
        StudyRun(
            {"sensing_time_ms": ms, "trial": j},
            _estimation(
                amplitude_mm=TABLE1_AMPLITUDE_MM,
                frequency_hz=TABLE2_FREQUENCY_HZ,
                trial=j,
                sensing_time_s=ms / 1000,
            ),
        )
        for ms in TABLE3_SENSING_TIMES_MS
        for j in range(trials)
    )


def _table4(trials: int) -> tuple[StudyRun, ...]:
    return tuple(
        StudyRun(
            {"strategy": s, "beams": name},
            RunConfig(
                strategy=s,
                beams=BeamsConfig(k1=k, k2=k),
                control=PAPER_CONTROL if s == "force_feedback" else ControlConfig(),
            ),
        )
        for s in TABLE4_STRATEGIES
        for name, k in TABLE4_BEAMS
    )


def _fig8(trials: int) -> tuple[StudyRun, ...]:
    return tuple(
        StudyRun(
            {"delay_ms": ms},
            RunConfig(
                strategy="force_feedback",
                beams=BeamsConfig(k1=STIFF_K, k2=STIFF_K),
                control=ControlConfig(sensorimotor_delay_s=ms / 1000, tracker=PAPER_TRACKER),
            ),
        )
        for ms in FIG8_DELAYS_MS
    )


ADAPTIVE_CONDITIONS = ((2.0, 1.0), (4.0, 1.0), (6.0, 1.0), (2.0, 2.0), (2.0, 3.0))  # (Hz, mm)


def _adaptive(trials: int) -> tuple[StudyRun, ...]:
    """Tables 1-2's conditions with the strategy's default, adaptive sensing window."""
    return tuple(
        StudyRun(
            {"frequency_hz": f, "amplitude_mm": a, "trial": j},
            _estimation(amplitude_mm=a, frequency_hz=f, trial=j, adaptive=True),
        )
        for f, a in ADAPTIVE_CONDITIONS
        for j in range(trials)
    )


def _ksweep(trials: int) -> tuple[StudyRun, ...]:
    return tuple(
        StudyRun(
            {"strategy": label, "k": k},
            RunConfig(
                strategy=strategy,
                beams=BeamsConfig(k1=k, k2=k),
                control=ControlConfig(plan_damping=damping, tracker=PAPER_TRACKER),
            ),
        )
        for label, strategy, damping in KSWEEP_STRATEGIES
        for k in KSWEEP_K
    )


@dataclass(frozen=True)
class OptimalCondition:
    """One condition of the optimal study; ``kind`` names what it varies (stiffness, gap, delay,
    unequal), and ``free`` whether the free optimum is run (it does not depend on the delay)."""

    kind: str
    k1: float
    k2: float
    gap_m: float
    delay_s: float

    @property
    def free(self) -> bool:
        return self.kind != "delay"

    def labels(self) -> dict[str, str | int | float]:
        return {
            "condition": self.kind,
            "k1": self.k1,
            "k2": self.k2,
            "gap_m": self.gap_m,
            "delay_ms": round(1000 * self.delay_s),
        }


def optimal_conditions() -> tuple[OptimalCondition, ...]:
    """The optimal study's conditions, in the report's order."""
    return (
        *(
            OptimalCondition("stiffness", k, k, PAPER_GAP_M, PAPER_DELAY_S)
            for k in OPTIMAL_STIFFNESS_K
        ),
        *(
            OptimalCondition("gap", k, k, gap, PAPER_DELAY_S)
            for k in OPTIMAL_GAP_K
            for gap in OPTIMAL_GAPS_M
        ),
        *(
            OptimalCondition("delay", k, k, PAPER_GAP_M, delay)
            for k in OPTIMAL_GAP_K
            for delay in OPTIMAL_DELAYS_S
        ),
        OptimalCondition("unequal", *OPTIMAL_UNEQUAL_K, PAPER_GAP_M, PAPER_DELAY_S),
    )


def _optimal_run(condition: OptimalCondition, strategy: str, setting: str | None) -> RunConfig:
    """One strategy on ``condition``: ``setting`` is force feedback's tracker or the optimum's
    problem (None: the defaults)."""
    tracker = setting if strategy == "force_feedback" and setting else ControlConfig().tracker
    problem = setting if strategy == "optimal" and setting else OptimalConfig().problem
    return RunConfig(
        strategy=strategy,
        beams=BeamsConfig(k1=condition.k1, k2=condition.k2, gap=condition.gap_m),
        control=ControlConfig(sensorimotor_delay_s=condition.delay_s, tracker=tracker),
        optimal=OptimalConfig(problem=problem, budget=OPTIMAL_BUDGET),
    )


def _optimal(trials: int) -> tuple[StudyRun, ...]:
    return tuple(
        StudyRun(
            {**condition.labels(), "strategy": label},
            _optimal_run(condition, strategy, setting),
        )
        for condition in optimal_conditions()
        for label, strategy, setting in OPTIMAL_STRATEGIES
        if condition.free or setting != "free"
    )


def field_run(strategy: str, *, seed: int, rows: int, tracker: str | None = None) -> RunConfig:
    """``strategy`` across the random field of ``rows`` rows drawn from field seed ``seed``."""
    k_min, k_max = FIELD_K_RANGE
    return RunConfig(
        strategy=strategy,
        control=ControlConfig(tracker=tracker or ControlConfig().tracker),
        optimal=OptimalConfig(budget=FIELD_OPTIMAL_BUDGET)
        if strategy == "optimal"
        else OptimalConfig(),
    ).replace(field={"count": rows, "k_min": k_min, "k_max": k_max, "seed": seed})


def field_runs(
    *,
    seeds: int,
    rows: int = FIELD_ROWS,
    strategies: tuple[tuple[str, str, str | None], ...] = FIELD_STRATEGIES,
    optimal_seeds: int = FIELD_OPTIMAL_SEEDS,
) -> tuple[StudyRun, ...]:
    """The field study's runs: each of ``strategies`` on fields 0 .. ``seeds`` - 1 and the
    row-by-row optimum on the first ``optimal_seeds`` of them, seed by seed."""
    return tuple(
        StudyRun(
            {"strategy": label, "field_seed": j, "rows": rows},
            field_run(strategy, seed=j, rows=rows, tracker=tracker),
        )
        for j in range(seeds)
        for label, strategy, tracker in (
            *strategies,
            *((FIELD_OPTIMAL_LABEL, "optimal", None),) * (j < optimal_seeds),
        )
    )


def _field(trials: int) -> tuple[StudyRun, ...]:
    return field_runs(seeds=FIELD_SEEDS_PER_TRIAL * trials)


_BUILDERS = {
    "table1": ("Estimation error vs oscillation frequency", "Table 1", _table1),
    "table2": ("Estimation error vs oscillation amplitude", "Table 2", _table2),
    "fig6": ("Estimation error with position-sensing error (Y assumed 0)", "Figure 6", _fig6),
    "table3": ("Estimation error vs sensing time", "Table 3", _table3),
    "table4": ("Energy cost of the four strategies", "Table 4", _table4),
    "fig8": ("Energy cost vs sensorimotor delay", "Figure 8", _fig8),
    "ksweep": ("Energy cost vs beam stiffness, every strategy", "beyond the paper", _ksweep),
    "adaptive": (
        "Estimation with the adaptive sensing window (tables 1-2's conditions)",
        "beyond the paper",
        _adaptive,
    ),
    "optimal": (
        "Every strategy against the least energy of a traversal (the optimiser's two optima)",
        "beyond the paper",
        _optimal,
    ),
    "field": (
        "Random fields of beam rows: every strategy against the best fixed choice",
        "beyond the paper",
        _field,
    ),
}
# k0 (critical stiffness) is a computation on the landscape, not a set of runs (sim.reproduce).
COMPUTED_STUDIES = ("k0",)


def study_names() -> list[str]:
    """Names of the studies made of runs (``all`` in the CLI also covers COMPUTED_STUDIES)."""
    return list(_BUILDERS)


def get_study(name: str, *, trials: int = TRIALS) -> Study:
    try:
        title, ref, build = _BUILDERS[name]
    except KeyError:
        raise ValueError(f"unknown study {name!r}; valid: {study_names()}") from None
    if trials < 1:
        raise ValueError(f"trials must be >= 1, got {trials!r}")
    return Study(name=name, title=title, paper_ref=ref, runs=build(trials))


def study_configs(name: str, *, trials: int = TRIALS) -> list[RunConfig]:
    return [run.config for run in get_study(name, trials=trials).runs]
