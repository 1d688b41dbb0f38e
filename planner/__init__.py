"""Pure numpy/scipy models of the robot-beam system: parameters, PE landscape, planning, estimation.

Nothing here imports MuJoCo or the service; every function is numpy in, numpy out.
"""
