"""Contact physics model of the body-beam interaction (paper section 2.2, eqs 3-4).

From the sensed body pose and beam angles and rates, find where the ellipsoidal body touches each
beam's plate, the direction of the frictionless contact force there (the ellipsoid's surface normal,
eq 4) and, from each beam's quasi-static torque balance (eq 3), the force magnitude. The magnitude
is affine in the beam's stiffness, so the model of the total contact force on the body is

    F(k) = A @ k + b,    A (N, 3, 2), b (N, 3), k = (k1, k2)    (world frame, N),

which is what the estimator of eq 5 (:mod:`planner.estimation`) fits.

Sign conventions
----------------
* ``n_i`` is the unit *outward* normal of the ellipsoid at the contact point with beam i (eq 4,
  n = (b^2 c^2 x, a^2 c^2 y, a^2 b^2 z) in the body frame, normalised and rotated to world). It
  points from the body into the beam. The force of the body ON beam i is ``F_i = f_i n_i``, with
  f_i >= 0 for a physical (pushing) contact; the force on the BODY is ``-F_i``.
* ``r_i`` runs from beam i's hinge point (hinge_x, centre_y(i), 0) to the contact point (on the
  ellipsoid surface). Moments are taken about the hinge axis +Y: (r x F)_y > 0 tips the beam
  forward (theta increasing). The lever arm is ``lever_i = (r_i x n_i)_y``.
* Torques on beam i about +Y: the contact ``(r_i x F_i)_y``, the spring ``-k_i theta_i``, the damper
  ``-c_d omega_i`` (omega = d theta / dt: the damper always opposes the beam's motion) and the
  beam's own weight ``+(1/2) m g L sin theta_i`` (a tipped beam falls further). Quasi-static (eq 3):

      (r_i x F_i)_y - k_i theta_i - c_d omega_i + (1/2) m g L sin theta_i = 0
      =>  f_i = (k_i theta_i + c_d omega_i - (1/2) m g L sin theta_i) / lever_i.

  The paper prints "k theta - c omega"; read with the spring restoring, that damper would push the
  beam along its motion and feed it energy, so we take the dissipative sign (as in
  :class:`planner.params.BeamParams` and the simulation's joint damping).
* Hence ``A[:, :, i] = -theta_i n_i / lever_i`` and
  ``b = -sum_i (c_d omega_i - (1/2) m g L sin theta_i) n_i / lever_i`` over the beams in contact.
  Gravity on the body is not part of F: the sensed quantity is the contact force only.

No clipping: a beam can only push (f_i >= 0), but clipping f_i at zero would make F piecewise
affine in k. The model stays affine; the contact rule below chooses the samples, and a sample in
which the fitted k would give f_i < 0 simply fits badly.

Contact geometry and rule
-------------------------
The body, coming from -X, meets the plate's rear face (beam frame x = -h/2) or one of its edges:
the inner vertical edge (y = the side facing the gap), the outer vertical edge, or the top edge
(z = L). For each sample and beam the candidate features are

* the rear face: the ellipsoid's support point along the face's inward normal, accepted only if it
  projects inside the face (the plate's Y-slab and 0 <= z <= L);
* each edge segment: in the body frame scaled to the unit sphere the edge is still a segment; its
  point nearest the origin, projected radially onto the sphere, is the ellipsoid point whose
  normal is perpendicular to the edge (the frictionless edge-contact point; exact when touching).
  Clamped to a segment end, it is the contact with the plate's corner.

The signed gap of a candidate is the distance from the ellipsoid point to the plate feature along
the normal (negative: penetration); the candidate with the smallest gap is the contact. Beam i is
**in contact** (its column of A is non-zero) when

    gap_i <= tolerance                  (theta_i <= deflection_evidence), or
    gap_i <= deflected_tolerance        (theta_i >  deflection_evidence),

and ``lever_i >= min_lever``. A beam only deflects when pushed, so a deflected beam is evidence of
contact and accepts a larger geometric gap (pose-sensing error, e.g. ``position_error="y_zero"``
with lateral oscillation). A freely returning beam falsely kept in contact is harmless: for it
k theta + c_d omega - (1/2) m g L sin theta = 0, so the model force is ~0. Contacts with a lever arm
below ``min_lever`` (the plate's inner side face, force along Y; its top face; contacts at the
hinge) carry (almost) no moment about the hinge, so eq 3 cannot give their magnitude: they are
reported as ``touching`` but not in contact, and contribute nothing to F.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from typing import Literal

import numpy as np

from planner.geometry import body_rotation
from planner.params import GRAVITY, BeamParams, BodyParams

PositionError = Literal["none", "y_zero"]
POSITION_ERRORS: tuple[str, ...] = ("none", "y_zero")

# Feature codes in ContactGeometry.feature.
FACE, INNER_EDGE, OUTER_EDGE, TOP_EDGE = 0, 1, 2, 3


@dataclass(frozen=True)
class ContactRule:
    """When a beam counts as in contact (see the module docstring). Lengths in m, angles in rad."""

    tolerance: float = 1e-3  # gap accepted for an (almost) upright beam; MuJoCo penetrates < 1 mm
    deflected_tolerance: float = 5e-3  # gap accepted when the beam is deflected
    deflection_evidence: float = math.radians(0.5)  # theta above which the beam is "deflected"
    min_lever: float = 5e-3  # smallest |(r x n)_y| for which eq 3 gives the magnitude, m

    def __post_init__(self) -> None:
        for name in ("tolerance", "deflected_tolerance", "deflection_evidence", "min_lever"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0):
                raise ValueError(f"ContactRule.{name} must be finite and >= 0, got {value!r}")


DEFAULT_BODY = BodyParams()
DEFAULT_BEAMS = BeamParams()
DEFAULT_RULE = ContactRule()


@dataclass(frozen=True)
class ContactGeometry:
    """Where the body meets each beam's plate, per sample and beam (world frame).

    point   (N, 2, 3)  contact point on the ellipsoid surface, m
    normal  (N, 2, 3)  unit outward ellipsoid normal there (eq 4): direction of the force ON beam i
    gap     (N, 2)     signed gap along the normal, m (negative: the body penetrates the plate)
    lever   (N, 2)     (r_i x normal_i)_y with r_i from the hinge to the point, m
    feature (N, 2)     int code of the plate feature touched: FACE, INNER_EDGE, OUTER_EDGE, TOP_EDGE
    """

    point: np.ndarray
    normal: np.ndarray
    gap: np.ndarray
    lever: np.ndarray
    feature: np.ndarray


@dataclass(frozen=True)
class ContactModel:
    """The affine contact-force model F(k) = A @ k + b of N sensed samples (eqs 3-4).

    A          (N, 3, 2)  force on the body per unit stiffness of beam 1, 2 (world), N/(N m/rad)
    b          (N, 3)     k-independent part: damping and beam weight (world), N
    contact    (N, 2)     bool: beam i in contact and modelled (its column of A is used)
    touching   (N, 2)     bool: geometrically touching (contact, or unmodelled for a small lever)
    geometry   ContactGeometry of the (possibly y_zero-corrected) pose
    pose       (N, 5)     the pose the model used: (X, Y, Z, alpha, beta), Y = 0 under y_zero
    theta, omega (N, 2)   the beam angles (rad) and rates (rad/s) used

    Per-beam quantities of samples not in contact are zero in A, b and the force helpers.
    """

    A: np.ndarray
    b: np.ndarray
    contact: np.ndarray
    touching: np.ndarray
    geometry: ContactGeometry
    pose: np.ndarray
    theta: np.ndarray
    omega: np.ndarray
    per_beam_A: np.ndarray  # (N, 2, 3): column i of A as a vector, force on the body per unit k_i
    per_beam_b: np.ndarray  # (N, 2, 3): beam i's share of b

    @property
    def samples(self) -> int:
        return int(self.A.shape[0])

    def beam_force(self, k: np.ndarray | tuple[float, float]) -> np.ndarray:
        """Signed magnitude f_i of the force of the body on each beam (eq 3), (N, 2), N.

        Not clipped at zero (the model is affine); zero where the beam is not in contact.
        """
        return -np.einsum("nij,nij->ni", self.force_on_body(k), self.geometry.normal)

    def force_on_body(self, k: np.ndarray | tuple[float, float]) -> np.ndarray:
        """Each beam's contact force on the body, -f_i n_i, (N, 2, 3), world frame, N.

        Zero where the beam is not in contact, even for a NaN k_i (an unobservable estimate).
        """
        k = _stiffness(k)
        force = self.per_beam_A * k[None, :, None] + self.per_beam_b
        return np.where(self.contact[..., None], force, 0.0)

    def force(self, k: np.ndarray | tuple[float, float]) -> np.ndarray:
        """Total model contact force on the body, A @ k + b, (N, 3), world frame, N."""
        return self.force_on_body(k).sum(axis=1)

    def torque(self, k: np.ndarray | tuple[float, float]) -> np.ndarray:
        """Total model contact torque on the body about its geometric centre, (N, 3), world, N m."""
        arm = self.geometry.point - self.pose[:, None, :3]  # (N, 2, 3)
        return np.cross(arm, self.force_on_body(k)).sum(axis=1)


def beam_rotation(theta: np.ndarray) -> np.ndarray:
    """Ry(theta), beam frame to world, shape theta.shape + (3, 3); theta >= 0 tips it forward."""
    c, s = np.cos(theta), np.sin(theta)
    zero, one = np.zeros_like(c), np.ones_like(c)
    return np.stack([c, zero, s, zero, one, zero, -s, zero, c], axis=-1).reshape(*c.shape, 3, 3)


def ellipsoid_normal(point_body: np.ndarray, semi_axes: tuple[float, float, float]) -> np.ndarray:
    """Eq 4: n = (b^2 c^2 x, a^2 c^2 y, a^2 b^2 z), normalised; (..., 3) body frame in and out."""
    a, b, c = semi_axes
    n = point_body * np.array([b * b * c * c, a * a * c * c, a * a * b * b])
    return n / np.linalg.norm(n, axis=-1, keepdims=True)


def hinge_points(beams: BeamParams) -> np.ndarray:
    """World hinge point of beam 1 and 2 (rows), (2, 3), m."""
    return np.array([[beams.hinge_x, beams.centre_y(i), 0.0] for i in (1, 2)])


def contact_geometry(
    pose: np.ndarray,
    theta: np.ndarray,
    *,
    body: BodyParams = DEFAULT_BODY,
    beams: BeamParams = DEFAULT_BEAMS,
) -> ContactGeometry:
    """Contact point, normal, gap and lever arm of the body with each beam's plate.

    pose (N, 5) = (X, Y, Z, alpha, beta) of the body's geometric centre and orientation;
    theta (N, 2) beam angles, rad. See the module docstring for the candidate features.
    """
    pose = _array(pose, "pose", (5,))
    theta = _array(theta, "theta", (2,))
    if theta.shape[0] != pose.shape[0]:
        raise ValueError(f"pose and theta need the same N, got {pose.shape} and {theta.shape}")
    semi = np.array(body.semi_axes)
    centre = pose[:, :3]
    rot = body_rotation(pose[:, 3], pose[:, 4])  # (N, 3, 3)
    rot_b = beam_rotation(theta)  # (N, 2, 3, 3)
    hinge = hinge_points(beams)  # (2, 3)
    half_h, half_w, length = beams.thickness / 2, beams.width / 2, beams.length

    # Scaled body coordinates of a beam-frame point q: s = v + M q (unit sphere = body surface).
    to_body = np.einsum("nji,nbjk->nbik", rot, rot_b)  # R^T Ry(theta), (N, 2, 3, 3)
    m_mat = to_body / semi[None, None, :, None]
    v = np.einsum("nji,nbj->nbi", rot, hinge[None] - centre[:, None]) / semi  # (N, 2, 3)

    candidates = []  # (gap, body-frame point) per feature, each (N, 2) and (N, 2, 3)

    # Rear face: support point along the face's inward normal Ry(theta) e_x.
    u_body = to_body[..., 0]  # (N, 2, 3)
    support = u_body * semi**2 / np.sqrt(np.sum(u_body**2 * semi**2, axis=-1, keepdims=True))
    offset = np.einsum("nbji,nbj->nbi", rot_b, centre[:, None] - hinge[None])  # centre, beam frame
    q = np.einsum("nbji,nbj->nbi", to_body, support) + offset
    face_gap = -half_h - q[..., 0]
    inside = (np.abs(q[..., 1]) <= half_w) & (q[..., 2] >= 0) & (q[..., 2] <= length)
    candidates.append((np.where(inside, face_gap, np.inf), support))

    # Edges of the rear face, as segments q0 + t e, t in [0, t_max], in beam coordinates.
    side = np.sign([beams.centre_y(1), beams.centre_y(2)])  # +1 left beam, -1 right beam
    for name in ("inner", "outer", "top"):
        if name != "top":
            y_edge = -side * half_w if name == "inner" else side * half_w  # (2,)
            q0 = np.stack([np.full(2, -half_h), y_edge, np.zeros(2)], axis=-1)
            direction, t_max = np.array([0.0, 0.0, 1.0]), length
        else:
            q0 = np.tile([-half_h, -half_w, length], (2, 1))
            direction, t_max = np.array([0.0, 1.0, 0.0]), 2 * half_w
        u0 = v + np.einsum("nbij,bj->nbi", m_mat, q0)
        ue = np.einsum("nbij,j->nbi", m_mat, direction)
        t = np.clip(-np.sum(u0 * ue, -1) / np.sum(ue * ue, -1), 0.0, t_max)
        s = u0 + t[..., None] * ue
        rho = np.maximum(np.linalg.norm(s, axis=-1), 1e-12)
        point = semi * s / rho[..., None]  # body frame, on the surface
        line = semi * s  # the edge point, body frame
        normal = ellipsoid_normal(point, body.semi_axes)
        candidates.append((np.sum((line - point) * normal, axis=-1), point))

    gaps = np.stack([g for g, _ in candidates], axis=-1)  # (N, 2, 4)
    feature = np.argmin(gaps, axis=-1)
    gap = np.take_along_axis(gaps, feature[..., None], axis=-1)[..., 0]
    points = np.stack([p for _, p in candidates], axis=-2)  # (N, 2, 4, 3)
    point_body = np.take_along_axis(points, feature[..., None, None], axis=-2)[..., 0, :]

    normal = np.einsum("nij,nbj->nbi", rot, ellipsoid_normal(point_body, body.semi_axes))
    point = centre[:, None] + np.einsum("nij,nbj->nbi", rot, point_body)
    arm = point - hinge[None]
    lever = arm[..., 2] * normal[..., 0] - arm[..., 0] * normal[..., 2]
    return ContactGeometry(
        point=_frozen(point),
        normal=_frozen(normal),
        gap=_frozen(gap),
        lever=_frozen(lever),
        feature=_frozen(feature),
    )


def contact_model(
    pose: np.ndarray,
    theta: np.ndarray,
    omega: np.ndarray,
    *,
    body: BodyParams = DEFAULT_BODY,
    beams: BeamParams = DEFAULT_BEAMS,
    position_error: PositionError = "none",
    rule: ContactRule = DEFAULT_RULE,
) -> ContactModel:
    """The affine model F(k) = A @ k + b of the total contact force on the body (eqs 3-4).

    pose (N, 5) = (X, Y, Z, alpha, beta), theta (N, 2) rad, omega (N, 2) rad/s: the sensed body
    pose (geometric centre, R = Rx(alpha) Ry(beta)) and beam angles and rates. ``position_error``
    "y_zero" makes the model assume Y = 0 whatever the sensed Y (paper section 2.4.2). Stiffness
    and the beams' geometry come from ``beams`` except k1, k2, which are the unknowns.
    """
    if position_error not in POSITION_ERRORS:
        raise ValueError(f"position_error must be one of {POSITION_ERRORS}, got {position_error!r}")
    pose = np.array(_array(pose, "pose", (5,)), dtype=float)
    theta = _array(theta, "theta", (2,))
    omega = _array(omega, "omega", (2,))
    if not pose.shape[0] == theta.shape[0] == omega.shape[0]:
        raise ValueError(
            f"pose, theta and omega need the same N, got {pose.shape}, {theta.shape}, {omega.shape}"
        )
    if position_error == "y_zero":
        pose[:, 1] = 0.0
    geometry = contact_geometry(pose, theta, body=body, beams=beams)

    tolerance = np.where(theta > rule.deflection_evidence, rule.deflected_tolerance, rule.tolerance)
    touching = geometry.gap <= tolerance
    contact = touching & (geometry.lever >= rule.min_lever)
    lever = np.where(contact, geometry.lever, 1.0)
    weight = 0.5 * beams.mass * GRAVITY * beams.length * np.sin(theta)
    scale_k = np.where(contact, -theta / lever, 0.0)  # (N, 2)
    scale_b = np.where(contact, -(beams.damping * omega - weight) / lever, 0.0)
    per_beam_a = scale_k[..., None] * geometry.normal  # (N, 2, 3)
    per_beam_b = scale_b[..., None] * geometry.normal
    return ContactModel(
        A=_frozen(np.swapaxes(per_beam_a, 1, 2)),
        b=_frozen(per_beam_b.sum(axis=1)),
        contact=_frozen(contact),
        touching=_frozen(touching),
        geometry=geometry,
        pose=_frozen(pose),
        theta=_frozen(theta),
        omega=_frozen(omega),
        per_beam_A=_frozen(per_beam_a),
        per_beam_b=_frozen(per_beam_b),
    )


@dataclass(frozen=True)
class ContactLoad:
    """The model's total contact force and torque on the body of one sample at a known stiffness.

    force (3,) world frame, N; torque (3,) about the body's geometric centre, world frame, N m.
    """

    force: tuple[float, float, float]
    torque: tuple[float, float, float]


def contact_load(
    pose: tuple[float, float, float, float, float],
    theta: tuple[float, float],
    omega: tuple[float, float],
    k: tuple[float, float],
    *,
    body: BodyParams = DEFAULT_BODY,
    beams: BeamParams = DEFAULT_BEAMS,
    position_error: PositionError = "none",
    rule: ContactRule = DEFAULT_RULE,
) -> ContactLoad:
    """``contact_model`` of one sample, evaluated at ``k``: ``model.force(k)[0]`` and
    ``model.torque(k)[0]`` (eqs 3-4, the same features, contact rule and signs), by
    :class:`SampleContact` of these parameters (made once per set of parameters)."""
    return sample_contact(body, beams, position_error, rule)(pose, theta, omega, k)


@functools.lru_cache(maxsize=32)
def sample_contact(
    body: BodyParams = DEFAULT_BODY,
    beams: BeamParams = DEFAULT_BEAMS,
    position_error: PositionError = "none",
    rule: ContactRule = DEFAULT_RULE,
) -> SampleContact:
    """The :class:`SampleContact` of these parameters, shared by all who ask for it."""
    return SampleContact(body=body, beams=beams, position_error=position_error, rule=rule)


Vec3 = tuple[float, float, float]
EDGE_REACH_MARGIN = 1e-6  # m added to SampleContact's bound on an edge's reach


class SampleContact:
    """The contact model's force and torque on the body of one sample at a known stiffness (the
    call), for a controller that evaluates one sample at a time: ``contact_model(...).force(k)[0]``
    and ``.torque(k)[0]`` of the same parameters.

    Scalar float arithmetic, the same operations in the same order as the array version: on
    (1, 2, 3) arrays numpy's per-call overhead costs far more than the arithmetic. The body's,
    beams' and rule's constants (semi-axes, eq 4's normal weights, hinge points, the plate's
    edges) are worked out here once, so a call does only the arithmetic that depends on the
    sample. A beam whose k_i is NaN contributes nothing when it is not in contact, as in
    :meth:`ContactModel.force_on_body`."""

    def __init__(
        self,
        *,
        body: BodyParams = DEFAULT_BODY,
        beams: BeamParams = DEFAULT_BEAMS,
        position_error: PositionError = "none",
        rule: ContactRule = DEFAULT_RULE,
    ) -> None:
        if position_error not in POSITION_ERRORS:
            raise ValueError(
                f"position_error must be one of {POSITION_ERRORS}, got {position_error!r}"
            )
        self.y_zero = position_error == "y_zero"
        self.rule = rule
        self.weight_scale = 0.5 * beams.mass * GRAVITY * beams.length  # times sin theta
        self.damping = beams.damping
        a, b, c = body.semi_axes
        self.semi = (a, b, c)
        self.normal_weights = (b * b * c * c, a * a * c * c, a * a * b * b)  # eq 4
        # (r0, r1): beyond r0 + r1 tolerance from the centre an edge's gap exceeds the tolerance
        # (see _beam_contact); r0 with a margin far above rounding.
        self.edge_reach = (max(a, b, c) + EDGE_REACH_MARGIN, max(a, b, c) / min(a, b, c))
        half_h, half_w, length = beams.thickness / 2, beams.width / 2, beams.length
        self.plate = (half_h, half_w, length)
        hinges = []
        for i in (1, 2):
            hy = beams.centre_y(i)
            side = 1.0 if hy > 0 else -1.0 if hy < 0 else 0.0
            edges = (  # (start in beam coordinates, along ez (True) or ey (False), length)
                (-side * half_w, 0.0, True, length),  # inner vertical edge
                (side * half_w, 0.0, True, length),  # outer vertical edge
                (-half_w, length, False, 2 * half_w),  # top edge
            )
            hinges.append((beams.hinge_x, hy, edges))
        self.hinges = tuple(hinges)

    def __call__(
        self,
        pose: tuple[float, float, float, float, float],
        theta: tuple[float, float],
        omega: tuple[float, float],
        k: tuple[float, float],
    ) -> ContactLoad:
        x, y, z, alpha, beta = pose
        if self.y_zero:
            y = 0.0
        sa, ca, sb, cb = math.sin(alpha), math.cos(alpha), math.sin(beta), math.cos(beta)
        rot = ((cb, 0.0, sb), (sa * sb, ca, -sa * cb), (-ca * sb, sa, ca * cb))  # R, body to world
        rule = self.rule
        fx = fy = fz = tx = ty = tz = 0.0
        for i in (0, 1):
            th = theta[i]
            tolerance = (
                rule.deflected_tolerance if th > rule.deflection_evidence else rule.tolerance
            )
            contact = self._beam_contact(x, y, z, rot, th, i, tolerance)
            if contact is None:
                continue
            point, normal, lever, gap = contact
            if not (gap <= tolerance and lever >= rule.min_lever):
                continue
            weight = self.weight_scale * math.sin(th)
            scale_k = -th / lever
            scale_b = -(self.damping * omega[i] - weight) / lever
            ki = k[i]
            n0, n1, n2 = normal
            f0 = scale_k * n0 * ki + scale_b * n0
            f1 = scale_k * n1 * ki + scale_b * n1
            f2 = scale_k * n2 * ki + scale_b * n2
            arm0, arm1, arm2 = point[0] - x, point[1] - y, point[2] - z
            fx, fy, fz = fx + f0, fy + f1, fz + f2
            tx += arm1 * f2 - arm2 * f1
            ty += arm2 * f0 - arm0 * f2
            tz += arm0 * f1 - arm1 * f0
        return ContactLoad(force=(fx, fy, fz), torque=(tx, ty, tz))

    def _beam_contact(
        self,
        x: float,
        y: float,
        z: float,
        rot: tuple[Vec3, Vec3, Vec3],
        theta: float,
        beam: int,
        tolerance: float,
    ) -> tuple[Vec3, Vec3, float, float] | None:
        """One beam of :func:`contact_geometry` in scalars: (world point, world normal, lever,
        gap) of the body centred at (x, y, z) with rotation ``rot``; None where the gap is
        certainly above ``tolerance`` (the beam is not in contact).

        Points are handled in the body frame: p_body = R^T (p_world - centre), and scaled by the
        semi-axes (s = p_body / semi) the ellipsoid is the unit sphere.

        The edges are skipped when the rear face's gap exceeds ``tolerance`` and the face's
        rectangle is far from the centre: an edge candidate's gap is (rho - 1) (p . n) with p
        its surface point, n the unit normal there and rho the edge point's scaled distance, so
        with the rectangle at least D from the centre it is at least (D / a_max - 1) c_min
        (rho >= D / a_max, p . n >= c_min); beyond D = a_max (1 + tolerance / c_min) every edge
        is above the tolerance, and so is the beam's least gap."""
        a, b, c = self.semi
        wa, wb, wc = self.normal_weights
        half_h, half_w, length = self.plate
        hx, hy, edges = self.hinges[beam]
        (r00, r01, r02), (r10, r11, r12), (r20, r21, r22) = rot
        ct, st = math.cos(theta), math.sin(theta)
        # Beam frame -> world: Ry(theta) columns ex = (ct, 0, -st), ey = (0, 1, 0),
        # ez = (st, 0, ct). Their body-frame images (R^T times each): the columns of
        # to_body = R^T Ry(theta).
        ex0, ex1, ex2 = r00 * ct - r20 * st, r01 * ct - r21 * st, r02 * ct - r22 * st
        ey0, ey1, ey2 = r10, r11, r12
        ez0, ez1, ez2 = r00 * st + r20 * ct, r01 * st + r21 * ct, r02 * st + r22 * ct
        # The hinge in the body frame.
        dx, dy, dz = hx - x, hy - y, -z
        h0 = r00 * dx + r10 * dy + r20 * dz
        h1 = r01 * dx + r11 * dy + r21 * dz
        h2 = r02 * dx + r12 * dy + r22 * dz

        # Rear face: the ellipsoid's support point along the face's inward normal (body ex).
        norm = math.sqrt(ex0 * ex0 * a * a + ex1 * ex1 * b * b + ex2 * ex2 * c * c)
        p0, p1, p2 = ex0 * a * a / norm, ex1 * b * b / norm, ex2 * c * c / norm
        q0, q1, q2 = p0 - h0, p1 - h1, p2 - h2  # support point from the hinge, body frame
        qx = ex0 * q0 + ex1 * q1 + ex2 * q2  # ... in beam coordinates
        qy = ey0 * q0 + ey1 * q1 + ey2 * q2
        qz = ez0 * q0 + ez1 * q1 + ez2 * q2
        inside = abs(qy) <= half_w and qz >= 0 and qz <= length
        best_gap = -half_h - qx if inside else math.inf
        best = (p0, p1, p2)
        if best_gap > tolerance:
            # The centre's squared distance from the rear face's rectangle, in beam coordinates.
            along, across = ct * (x - hx) - st * z + half_h, abs(y - hy) - half_w
            up = st * (x - hx) + ct * z
            up = -up if up < 0.0 else up - length if up > length else 0.0
            across = across if across > 0.0 else 0.0
            base, per_tolerance = self.edge_reach
            reach = base + per_tolerance * tolerance
            if along * along + across * across + up * up > reach * reach:
                return None

        for y0, z0, vertical, t_max in edges:
            # Scaled body coordinates of the edge's start and direction.
            u0 = (h0 - half_h * ex0 + y0 * ey0 + z0 * ez0) / a
            u1 = (h1 - half_h * ex1 + y0 * ey1 + z0 * ez1) / b
            u2 = (h2 - half_h * ex2 + y0 * ey2 + z0 * ez2) / c
            if vertical:
                e0, e1, e2 = ez0 / a, ez1 / b, ez2 / c
            else:
                e0, e1, e2 = ey0 / a, ey1 / b, ey2 / c
            t = -(u0 * e0 + u1 * e1 + u2 * e2) / (e0 * e0 + e1 * e1 + e2 * e2)
            t = 0.0 if t < 0.0 else t_max if t > t_max else t
            s0, s1, s2 = u0 + t * e0, u1 + t * e1, u2 + t * e2
            rho = math.sqrt(s0 * s0 + s1 * s1 + s2 * s2)
            if rho < 1e-12:
                rho = 1e-12
            pt0, pt1, pt2 = a * s0 / rho, b * s1 / rho, c * s2 / rho  # on the surface
            n0, n1, n2 = pt0 * wa, pt1 * wb, pt2 * wc
            n_norm = math.sqrt(n0 * n0 + n1 * n1 + n2 * n2)
            # gap: from the surface point to the edge point (semi * s) along the normal
            gap = ((a * s0 - pt0) * n0 + (b * s1 - pt1) * n1 + (c * s2 - pt2) * n2) / n_norm
            if gap < best_gap:  # the first of equal gaps, as argmin
                best_gap, best = gap, (pt0, pt1, pt2)

        p0, p1, p2 = best
        n0, n1, n2 = p0 * wa, p1 * wb, p2 * wc
        n_norm = math.sqrt(n0 * n0 + n1 * n1 + n2 * n2)
        n0, n1, n2 = n0 / n_norm, n1 / n_norm, n2 / n_norm
        normal = (
            r00 * n0 + r01 * n1 + r02 * n2,
            r10 * n0 + r11 * n1 + r12 * n2,
            r20 * n0 + r21 * n1 + r22 * n2,
        )
        point = (
            x + r00 * p0 + r01 * p1 + r02 * p2,
            y + r10 * p0 + r11 * p1 + r12 * p2,
            z + r20 * p0 + r21 * p1 + r22 * p2,
        )
        lever = point[2] * normal[0] - (point[0] - hx) * normal[2]  # hinge at Z = 0
        return point, normal, lever, best_gap


def touching_deflection(
    pose: np.ndarray,
    *,
    body: BodyParams = DEFAULT_BODY,
    beams: BeamParams = DEFAULT_BEAMS,
    theta_max: float = math.radians(89.0),
    scan_step: float = math.radians(1.0),
    iterations: int = 50,
) -> np.ndarray:
    """Angle of each beam pushed ahead of the body: its plate just touches the body, (N, 2), rad.

    The largest theta in [0, theta_max] at which this module's contact gap crosses zero: a scan in
    ``scan_step`` steps finds the last penetrating angle, bisection refines it. 0 where no angle
    penetrates (the plate does not reach the body), NaN where theta_max still penetrates. Used to
    synthesise sensed data consistent with contact; whether a beam is pushed at all (the PE
    landscape's engagement rule) is not decided here.
    """
    pose = _array(pose, "pose", (5,))
    n = pose.shape[0]

    def gap(th: np.ndarray) -> np.ndarray:
        return contact_geometry(pose, th, body=body, beams=beams).gap

    grid = np.linspace(0.0, theta_max, max(2, math.ceil(theta_max / scan_step) + 1))
    penetrating = np.stack([gap(np.full((n, 2), th)) < 0 for th in grid])  # (G, N, 2)
    last = len(grid) - 1 - np.argmax(penetrating[::-1], axis=0)  # last penetrating index
    any_penetration = penetrating.any(axis=0)
    stuck = penetrating[-1]
    lo = grid[np.minimum(last, len(grid) - 2)]
    hi = grid[np.minimum(last + 1, len(grid) - 1)]
    for _ in range(iterations):
        mid = 0.5 * (lo + hi)
        clear = gap(mid) >= 0
        hi = np.where(clear, mid, hi)
        lo = np.where(clear, lo, mid)
    return np.where(~any_penetration, 0.0, np.where(stuck, np.nan, hi))


def _stiffness(k: np.ndarray | tuple[float, float]) -> np.ndarray:
    k = np.asarray(k, dtype=float)
    if k.shape != (2,):
        raise ValueError(f"k must be (k1, k2), shape (2,), got shape {k.shape}")
    return k


def _array(x: np.ndarray, name: str, tail: tuple[int, ...]) -> np.ndarray:
    x = np.asarray(x, dtype=float)
    if x.ndim != 1 + len(tail) or x.shape[1:] != tail:
        raise ValueError(f"{name} must have shape (N, {', '.join(map(str, tail))}), got {x.shape}")
    if not np.all(np.isfinite(x)):
        raise ValueError(f"{name} must be finite, got {np.count_nonzero(~np.isfinite(x))} bad")
    return x


def _frozen(x: np.ndarray) -> np.ndarray:
    x = np.ascontiguousarray(x)
    x.setflags(write=False)
    return x
