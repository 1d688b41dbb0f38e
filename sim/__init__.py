"""MuJoCo simulation of the ellipsoidal robot and the two beams: world, sensing, strategies, run loop."""
