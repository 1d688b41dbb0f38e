"""The geometry and the coarse grid the planner tests share."""

from planner.geometry import GridSpec
from planner.params import Geometry

GEO = Geometry()
COARSE = GridSpec.from_degrees(x_step=0.01, angle_step_deg=10.0)
