"""The run protocol's fixed numbers (paper sections 2.3, 2.7-2.8; docs/model.md): rates, limits,
where a run starts and when it has traversed. Every module reads them from here."""

from __future__ import annotations

import math

TIMESTEP = 0.001  # s, physics step
CONTROL_DT = 0.002  # s, the control period of eq 7 and the energy sum of eq 8
CONTROL_RATE_HZ = 500.0  # 1 / CONTROL_DT
START_X = -0.13  # m: the level body at rest, its front 2 cm short of the beams
FORCE_LIMIT = 1.0  # N, |F_X| for limited strategies
TORQUE_LIMIT = 0.1  # N m, |tau_roll|, |tau_pitch| for limited strategies
TRAVERSED_X = 0.25  # m: past the beams (with no contact and both beams back upright)
UPRIGHT = math.radians(5.0)  # beams back within 5 degrees
STUCK_WINDOW = 2.0  # s: stuck when X advanced less than STUCK_ADVANCE over this window
STUCK_ADVANCE = 0.005  # m
# Beam fields (docs/model.md#beam-fields): rows at least TRAVERSED_X - START_X (plus a margin)
# apart, so the body is past one row's line before it is at the next row's start and no two rows
# are ever touched at once; each row's sensing and planning are then the one-row protocol's.
ROW_SPACING_MIN = 0.40  # m, hinge to hinge
MAX_ROWS = 12

if ROW_SPACING_MIN <= TRAVERSED_X - START_X:
    raise RuntimeError(
        f"rows {ROW_SPACING_MIN} m apart would overlap runs of {START_X}..{TRAVERSED_X}"
    )
if abs(CONTROL_DT * CONTROL_RATE_HZ - 1.0) > 1e-12:
    raise RuntimeError(f"CONTROL_RATE_HZ {CONTROL_RATE_HZ} must be 1 / CONTROL_DT {CONTROL_DT}")
if abs(round(CONTROL_DT / TIMESTEP) * TIMESTEP - CONTROL_DT) > 1e-12:
    raise RuntimeError(f"control dt {CONTROL_DT} must be a whole multiple of timestep {TIMESTEP}")
