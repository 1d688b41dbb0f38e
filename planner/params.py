"""Physical parameters of the robot and the beams (paper section 2.1; docs/model.md), SI units.

Frozen dataclasses shared by the simulation (``sim``) and the models (``planner``), so both speak of
one robot. Stiffness is a per-run quantity and lives in :class:`BeamParams`; the *geometry* (what the
PE landscape depends on) is :class:`Geometry`, hashable for caching.

Conventions (world frame): X forward, Y left, Z up, ground at Z = 0. Body orientation is
R = Rx(alpha) Ry(beta): roll alpha about world X, then pitch beta about the body y axis, both
right-handed, so beta > 0 tips the nose *down* and beta < 0 pitches it up. Beam i is hinged on the
ground at X = 0 with axis +Y; theta_i >= 0 tips it forward (+X). Beam 1 is on the left (+Y),
beam 2 on the right (-Y).
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
from dataclasses import dataclass

GRAVITY = 9.81  # m/s^2
FORWARD_SPEED = 0.05  # v_X, m/s: the forward speed of every strategy (paper section 2.3)


@dataclass(frozen=True)
class BodyParams:
    """The ellipsoidal, bottom-heavy robot body."""

    a: float = 0.11  # semi-axis along body x (fore-aft), m
    b: float = 0.08  # semi-axis along body y (lateral), m
    c: float = 0.03  # semi-axis along body z (vertical), m
    mass: float = 1.0  # M, kg
    com_offset: float = 0.01  # h_c: CoM below the geometric centre, m
    inertia: tuple[float, float, float] = (3.9e-3, 7.5e-3, 10.9e-3)  # principal, about CoM, kg m^2
    centre_height: float = 0.105  # H_o: geometric-centre height above ground, m

    @property
    def semi_axes(self) -> tuple[float, float, float]:
        return (self.a, self.b, self.c)


@dataclass(frozen=True)
class BeamParams:
    """The two grass-like beams: rigid plates on torsion springs hinged at the ground.

    Beam i's plate, in its own frame (hinge on the ground at (hinge_x, centre_y(i), 0), rotated by
    theta_i about +Y), occupies x in [-h/2, h/2], y in centre_y(i) +- w/2, z in [0, L]: the hinge
    runs along the plate's mid-thickness at its base. The gap is centred at Y = ``offset_y``. The body, coming from -X, meets the rear face
    x = -h/2 (or the top edge z = L). Spring torque -k theta - c_d omega (eq 3); the beam's own
    weight adds +(1/2) m g L sin theta.
    """

    length: float = 0.155  # L (height when upright), m
    width: float = 0.04  # w, along Y, m
    thickness: float = 0.01  # h, along X, m
    mass: float = 0.001  # m, kg (each)
    gap: float = 0.138  # d, between the inner edges, m
    hinge_x: float = 0.0  # X of both hinge axes, m
    offset_y: float = 0.0  # Y of the gap's centre, m (the body's path is Y = 0)
    k1: float = 0.2  # stiffness of beam 1 (left, +Y), N m/rad
    k2: float = 0.2  # stiffness of beam 2 (right, -Y), N m/rad
    damping: float = 0.01  # c_d, N m s/rad

    def centre_y(self, i: int) -> float:
        """Y of beam i's centre plane (i = 1 left, 2 right)."""
        if i not in (1, 2):
            raise ValueError(f"beam index must be 1 or 2, got {i!r}")
        half = self.gap / 2 + self.width / 2
        return self.offset_y + (half if i == 1 else -half)

    @property
    def stiffness(self) -> tuple[float, float]:
        return (self.k1, self.k2)


@dataclass(frozen=True)
class Geometry:
    """What the PE landscape's geometry (theta_1, theta_2, Z_CoM) depends on; k excluded."""

    body: BodyParams = BodyParams()
    beams: BeamParams = BeamParams()

    def key(self) -> str:
        """A stable hash of the geometric parameters (stiffness and damping excluded)."""
        beams = dataclasses.asdict(self.beams)
        for name in ("k1", "k2", "damping", "mass"):
            beams.pop(name)
        if beams["offset_y"] == 0.0:  # a centred gap keeps the key it had before offsets
            beams.pop("offset_y")
        body = dataclasses.asdict(self.body)
        for name in ("mass", "inertia"):
            body.pop(name)
        blob = json.dumps({"body": body, "beams": beams}, sort_keys=True)
        return hashlib.sha256(blob.encode()).hexdigest()[:16]


def critical_stiffness_closed_form(
    body: BodyParams = BodyParams(),
    beams: BeamParams = BeamParams(),
    *,
    height: float | None = None,
) -> float:
    """Paper section 2.5: k0 = M g h_c (1 - d / (2 b)) / acos(H / L)^2.

    ``height`` is H, the height of the body's bottom when it reaches the beams' top; by default the
    bottom of the level body, H_o - c.
    """
    h = body.centre_height - body.c if height is None else height
    if not 0 < h < beams.length:
        raise ValueError(f"height must be in (0, L={beams.length}), got {h!r}")
    rise = body.com_offset * (1 - beams.gap / (2 * body.b))
    return body.mass * GRAVITY * rise / math.acos(h / beams.length) ** 2
