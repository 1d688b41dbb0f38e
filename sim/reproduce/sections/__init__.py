"""The report's sections, in the order the report gives them (:mod:`sim.reproduce.section`).
Their claims, in this order, make the report's table of claims."""

from __future__ import annotations

from sim.reproduce.section import Section
from sim.reproduce.sections.delay import FIG8
from sim.reproduce.sections.estimation import ADAPTIVE, ESTIMATION
from sim.reproduce.sections.field import FIELD
from sim.reproduce.sections.optimal import FORCE_FEEDBACK_VS_AVOIDANCE, OPTIMAL
from sim.reproduce.sections.stiffness import K0, KSWEEP
from sim.reproduce.sections.strategies import PUSH_WITHOUT_LIMITS, STIFF_BUDGET, TABLE4

SECTIONS: tuple[Section, ...] = (
    TABLE4,
    STIFF_BUDGET,
    PUSH_WITHOUT_LIMITS,
    ESTIMATION,
    FIG8,
    ADAPTIVE,
    KSWEEP,
    K0,
    OPTIMAL,
    FORCE_FEEDBACK_VS_AVOIDANCE,
    FIELD,
)
