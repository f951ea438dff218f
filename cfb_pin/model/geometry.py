"""Closed-form crossed four-bar geometry in CasADi expressions of (flexion, design) (MODEL.md s. 3).

Every function here takes CasADi symbols (SX/MX) or numbers and returns CasADi expressions, so the
same mathematics feeds the single-design API, the compiled batch evaluator and IPOPT.

Conventions: O = (0, 0) and E = (l4, 0) are the ground pivots; l2 joins O-P, the coupler l1 joins
P-Q, l3 joins E-Q. theta, psi, phi are the angles of OP, EQ and PQ; the flexion coordinate is
dtheta = phi - phi0, the coupler's rotation relative to the ground link.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import casadi as ca

from .design import PARAMETER_NAMES

__all__ = [
    "DEAD_POINT_ANGLE",
    "DISTANCE_FLOOR",
    "DesignSymbols",
    "Installation",
    "Pose",
    "unpack",
    "cross2",
    "safe_norm",
    "circle_intersection",
    "installation_from_vector",
    "installation",
    "pose",
]

#: Minimum transmission angle: |sin(psi - theta)| and |sin(psi - phi)| must be >= sin(20 deg).
DEAD_POINT_ANGLE = math.radians(20.0)
#: Floor (mm^2) under squared distances that are divided by, so infeasible designs stay finite.
DISTANCE_FLOOR = 1e-12


@dataclass(frozen=True)
class DesignSymbols:
    """The 11 design parameters as CasADi scalars (or floats), by name."""

    l1: object
    l2: object
    l3: object
    l4: object
    theta0: object
    k: object
    b: object
    t: object
    t_g: object
    alpha_o: object
    rho_h: object


def unpack(x) -> DesignSymbols:
    """Split an 11-vector (CasADi or array-like) into named parameters."""
    if isinstance(x, DesignSymbols):
        return x
    return DesignSymbols(*[x[i] for i in range(len(PARAMETER_NAMES))])


def cross2(a, b):
    """z component of the planar cross product a x b."""
    return a[0] * b[1] - a[1] * b[0]


def _vec(x, y):
    return ca.vertcat(x, y)


def safe_norm(v):
    """Euclidean norm with its square floored at DISTANCE_FLOOR, so it and its derivatives stay finite."""
    return ca.sqrt(ca.fmax(ca.dot(v, v), DISTANCE_FLOOR))


def circle_intersection(c1, r1, c2, r2, side):
    """Intersection of circle(c1, r1) and circle(c2, r2).

    Args:
        c1, c2: Centres (2-vectors), mm.
        r1, r2: Radii, mm.
        side: +1 for the point left of c1->c2 (cross(c2 - c1, p - c1) > 0), -1 for the right one.

    Returns:
        (point, discriminant): the point (2-vector, mm) and h^2 / r1^2, where h is the distance of the
        points from the centre line. The circles meet iff the discriminant is > 0; where it is not,
        h is floored at sqrt(DISTANCE_FLOOR) so the point and its derivatives stay finite.
    """
    # Divisions are written as products with reciprocals: the reciprocals of design constants are then
    # computed once per design (common subexpressions), which matters in the compiled batch evaluator.
    delta = c2 - c1
    d = safe_norm(delta)
    inverse_d = 1 / d
    a = (r1**2 - r2**2 + d**2) * (0.5 * inverse_d)
    h2 = r1**2 - a**2
    # Floored (not clamped to 0) so that the AD derivatives of infeasible designs stay finite.
    h = ca.sqrt(ca.fmax(h2, DISTANCE_FLOOR))
    unit = delta * inverse_d
    normal = _vec(-unit[1], unit[0])
    point = c1 + a * unit + side * h * normal
    return point, h2 * (1 / r1**2)


def _crossing_margins(P, Q, E, l2, l3, l4):
    """Signed margins (<= 0 when segments OP and EQ intersect) for the crossed assembly.

    Two segments intersect iff each one's endpoints lie on opposite sides of the other's line. The
    margins are the products of the normalised orientations (sines), one per segment.
    """
    EQ = Q - E
    side_O = cross2(EQ, -E) * (1 / (l3 * l4))
    side_P = cross2(EQ, P - E) * (1 / (l3 * l2))
    side_E = cross2(P, E) * (1 / (l2 * l4))
    side_Q = cross2(P, Q) * (1 / (l2 * l3))
    return side_O * side_P, side_E * side_Q


@dataclass(frozen=True)
class Installation:
    """The installed pose (dtheta = 0) of a branch; fields are CasADi expressions.

    Attributes:
        P0: Pin P (top of l2), mm.
        Q0: Pin Q (top of l3), mm.
        coupler_direction: Unit vector u(phi0) along P0->Q0.
        phi0: Coupler angle at installation, rad.
        discriminant: Normalised discriminant of the Q0 circle intersection (> 0 where it exists).
        crossing_margin: <= 0 when the chosen Q0 gives a crossed assembly.
        branch_side: +1/-1, the side of the flexion circle intersection that continues installation.
        spring_length: Installed spring length l0 = |P0 - E|, mm (None when rebuilt from a vector).
        free_length: Spring free length l0 + delta, mm, with the free-length offset delta (MODEL.md s. 14;
            delta = 0: the spring is free at installation).
    """

    P0: object
    Q0: object
    coupler_direction: object
    phi0: object
    discriminant: object
    crossing_margin: object
    branch_side: object
    spring_length: object
    free_length: object

    def vector(self):
        """(u0x, u0y, branch_side, phi0, l0 + delta): what :func:`pose` and the spring need, as a 5-vector."""
        u0 = self.coupler_direction
        return ca.vertcat(u0[0], u0[1], self.branch_side, self.phi0, self.free_length)


def installation(x, free_length_offset=0.0) -> Installation:
    """Installed pose: P0 = l2 u(theta0), Q0 the crossed circle(P0, l1) / circle(E, l3) intersection.

    Args:
        x: Design vector (11), units of the design vector.
        free_length_offset: delta = spring free length - installed length l0, mm (number or CasADi scalar).
    """
    p = unpack(x)
    E = _vec(p.l4, 0)
    P0 = p.l2 * _vec(ca.cos(p.theta0), ca.sin(p.theta0))
    candidates = []
    for side in (1, -1):
        Q0, disc = circle_intersection(P0, p.l1, E, p.l3, side)
        candidates.append((Q0, disc, ca.fmax(*_crossing_margins(P0, Q0, E, p.l2, p.l3, p.l4))))
    (Qa, disc, margin_a), (Qb, _, margin_b) = candidates
    take_a = margin_a <= margin_b
    Q0 = ca.if_else(take_a, Qa, Qb)
    crossing = ca.if_else(take_a, margin_a, margin_b)
    coupler = (Q0 - P0) / p.l1
    phi0 = ca.atan2(coupler[1], coupler[0])
    # P0 is an intersection of circle(O, l2) and circle(C0, l3) with C0 = E - (Q0 - P0); remember its side.
    C0 = E - (Q0 - P0)
    side = ca.sign(cross2(C0, P0))
    side = ca.if_else(side == 0, 1, side)
    rest = safe_norm(P0 - E)
    return Installation(
        P0=P0,
        Q0=Q0,
        coupler_direction=coupler,
        phi0=phi0,
        discriminant=disc,
        crossing_margin=crossing,
        branch_side=side,
        spring_length=rest,
        free_length=rest + free_length_offset,
    )


def installation_from_vector(vector) -> Installation:
    """Rebuild the part of an :class:`Installation` that :func:`pose` needs from :meth:`Installation.vector`.

    Lets a per-sample function take the installation as an input instead of recomputing it per sample.
    Fields not carried by the vector (P0, Q0, discriminant, crossing margin, installed length) are None.
    """
    return Installation(
        P0=None,
        Q0=None,
        coupler_direction=vector[0:2],
        phi0=vector[3],
        discriminant=None,
        crossing_margin=None,
        branch_side=vector[2],
        spring_length=None,
        free_length=vector[4],
    )


@dataclass(frozen=True)
class Pose:
    """The branch pose at one flexion; fields are CasADi expressions.

    Attributes:
        flexion: dtheta, rad.
        P, Q: Moving pins, mm.
        theta, psi, phi: Angles of OP, EQ and PQ, rad.
        closure_residual: |l2 u(theta) + l1 u(phi) - l3 u(psi) - l4 e_x|, mm.
        discriminant: Normalised discriminant of the circle(O, l2) / circle(C, l3) intersection.
        crossing_margins: (segment EQ test, segment OP test), each <= 0 when OP and EQ cross.
        sin_input: sin(psi - theta) (dead point when l2 drives).
        sin_coupler: sin(psi - phi) (dead point when the coupler drives).
    """

    flexion: object
    P: object
    Q: object
    theta: object
    psi: object
    phi: object
    closure_residual: object
    discriminant: object
    crossing_margins: tuple
    sin_input: object
    sin_coupler: object


def pose(flexion, x, install: Installation | None = None) -> Pose:
    """Closed-form pose at flexion dtheta (rad): P from circle(O, l2) and circle(E - l1 u(phi), l3)."""
    p = unpack(x)
    install = installation(x) if install is None else install
    E = _vec(p.l4, 0)
    c, s = ca.cos(flexion), ca.sin(flexion)
    u0 = install.coupler_direction
    coupler = _vec(c * u0[0] - s * u0[1], s * u0[0] + c * u0[1])  # u(phi0 + dtheta)
    centre = E - p.l1 * coupler
    P, disc = circle_intersection(_vec(0, 0), p.l2, centre, p.l3, install.branch_side)
    Q = P + p.l1 * coupler
    theta = ca.atan2(P[1], P[0])
    psi = ca.atan2(Q[1], Q[0] - p.l4)
    phi = install.phi0 + flexion
    loop = (
        p.l2 * _vec(ca.cos(theta), ca.sin(theta))
        + p.l1 * _vec(ca.cos(phi), ca.sin(phi))
        - p.l3 * _vec(ca.cos(psi), ca.sin(psi))
        - E
    )
    EQ = Q - E
    return Pose(
        flexion=flexion,
        P=P,
        Q=Q,
        theta=theta,
        psi=psi,
        phi=phi,
        closure_residual=ca.norm_2(loop),
        discriminant=disc,
        crossing_margins=_crossing_margins(P, Q, E, p.l2, p.l3, p.l4),
        sin_input=cross2(P, EQ) * (1 / (p.l2 * p.l3)),
        sin_coupler=cross2(Q - P, EQ) * (1 / (p.l1 * p.l3)),
    )
