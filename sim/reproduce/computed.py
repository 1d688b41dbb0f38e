"""The studies that are computations, not runs (``sim.studies.COMPUTED_STUDIES``): each a
:class:`~sim.reproduce.records.ComputedStudy`, listed in :data:`COMPUTED`. A new one is a record
type, a compute function and one line here; its section reads it with ``m.value(STUDY)``."""

from __future__ import annotations

import dataclasses
import time
from typing import Any

from sim.reproduce.records import ComputedStudy, K0Record


def critical_stiffness() -> K0Record:
    """k0 on the paper's quasi-static cost and on force feedback's damping-aware one, for the
    paper's geometry (cached on disk, :func:`planner.cache.cached_critical_stiffness`)."""
    from planner.cache import cached_critical_stiffness
    from sim.config import ControlConfig, plan_pace

    t0 = time.perf_counter()
    quasi_static = cached_critical_stiffness()
    damping_aware = cached_critical_stiffness(pace=plan_pace(ControlConfig()))
    return K0Record.from_critical(quasi_static, damping_aware, wall_s=time.perf_counter() - t0)


CRITICAL_STIFFNESS = ComputedStudy[K0Record](
    name="k0",
    compute=critical_stiffness,
    to_json=dataclasses.asdict,
    from_json=lambda data: K0Record(**data),
)
COMPUTED: tuple[ComputedStudy[Any], ...] = (CRITICAL_STIFFNESS,)
