"""Mass properties of a Pinocchio model at one configuration (SI), the root link's inertia included.

Pinocchio puts the root link's inertia on the universe joint, which ``computeTotalMass``, ``centerOfMass`` and
``ccrba`` skip; :func:`mass_properties` adds it back, so the branch's ground link (l4 bar) counts.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from .kinematics import as_configuration

__all__ = ["MassProperties", "mass_properties", "inertia_problem"]


@dataclass(frozen=True)
class MassProperties:
    """Mass properties of the whole model at one configuration, SI.

    Attributes:
        mass: Total mass including the root link, kg.
        centre_of_mass: World position of the centre of mass, m (3,).
        equivalent_inertia: Moment of inertia about the axis through ``reference`` along ``axis``, kg m^2
            (I_eq of MODEL.md s. 6 for the default output axis z through the origin).
        centroidal_inertia: 6x6 spatial inertia about the centre of mass, world axes (from ``ccrba``, with
            the root link's inertia folded in), kg and kg m^2.
        centroidal_momentum_matrix: ``data.Ag`` from ``ccrba`` (6, nv): maps v to the centroidal momentum
            of the moving bodies.
    """

    mass: float
    centre_of_mass: np.ndarray
    equivalent_inertia: float
    centroidal_inertia: np.ndarray
    centroidal_momentum_matrix: np.ndarray


def mass_properties(loop_model, q, reference=(0.0, 0.0, 0.0), axis=(0.0, 0.0, 1.0)) -> MassProperties:
    """Mass, centre of mass, I_eq about an axis and centroidal inertia at q, computed by Pinocchio's ``ccrba``.

    Args:
        loop_model: A :class:`cfb_pin.multibody.loader.LoopModel` (or anything with its ``model`` and ``name``).
        q: Configuration (normally closed by :meth:`cfb_pin.multibody.kinematics.LoopClosure.solve_closure`).
        reference: A point of the axis of I_eq, m (default the origin, the output axis / pivot O).
        axis: Direction of that axis (default z).
    """
    model = loop_model.model
    q = as_configuration(model, q, loop_model.name)
    data = model.createData()
    pin.ccrba(model, data, q, np.zeros(model.nv))
    moving_mass = float(data.Ig.mass)  # ccrba leaves data.mass[0] unset
    root = model.inertias[0]
    if moving_mass > 0:
        total = pin.Inertia(moving_mass, data.com[0].copy(), data.Ig.inertia.copy()) + root
    else:
        total = pin.Inertia(root)
    centre = total.lever.copy()
    rotational = total.inertia.copy()
    axis = np.asarray(axis, dtype=float)
    axis = axis / np.linalg.norm(axis)
    arm = np.cross(centre - np.asarray(reference, dtype=float), axis)
    equivalent = float(axis @ rotational @ axis + total.mass * arm @ arm)
    centroidal = pin.Inertia(total.mass, np.zeros(3), rotational).matrix()
    return MassProperties(
        mass=float(total.mass),
        centre_of_mass=centre,
        equivalent_inertia=equivalent,
        centroidal_inertia=centroidal,
        centroidal_momentum_matrix=data.Ag.copy(),
    )


def inertia_problem(mass: float, inertia, tolerance: float = 1e-9) -> str | None:
    """Why a body's mass and rotational inertia (3x3 about its centre of mass) are not physical, or None.

    A physical body has mass > 0 and a symmetric positive definite inertia whose principal moments obey the
    triangle inequality I_a + I_b >= I_c (each moment is a sum of two squared coordinates over the body).

    Args:
        mass: kg (any consistent unit).
        inertia: (3, 3) inertia tensor, kg m^2.
        tolerance: Relative slack of the positivity and triangle tests (rounding of written files).
    """
    inertia = np.asarray(inertia, dtype=float)
    if not mass > 0:
        return f"its mass is {mass:g}, not > 0"
    if inertia.shape != (3, 3) or not np.all(np.isfinite(inertia)):
        return "its inertia is not a finite 3x3 tensor"
    moments = np.linalg.eigvalsh(0.5 * (inertia + inertia.T))
    scale = max(float(np.max(np.abs(moments))), np.finfo(float).tiny)
    if moments[0] <= tolerance * scale:
        return (
            f"its inertia tensor is not positive definite (principal moments {', '.join(f'{m:.3g}' for m in moments)})"
        )
    if moments[0] + moments[1] < moments[2] * (1 - tolerance):
        return (
            f"its principal moments {', '.join(f'{m:.3g}' for m in moments)} break the triangle inequality "
            f"I1 + I2 >= I3"
        )
    return None
