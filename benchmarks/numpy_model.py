"""The batch evaluator's mathematics as plain vectorised numpy over (designs x samples): the speed baseline.

Written out from docs/MODEL.md (installation, closed-form pose, spring torque by the chain rule in
place of AD, mass properties, objective and margins) with every array of shape (designs, samples),
the way one would vectorise the model without a code generator. ``bench_evaluate.py`` times it beside
the compiled code and prints how far its results are from the compiled ones.
"""

from __future__ import annotations

import numpy as np

from cfb_pin.model.geometry import DISTANCE_FLOOR
from cfb_pin.model.mass_properties import GEAR_HOLE_LIMIT
from cfb_pin.model.objective import CONSTRAINT_NAMES, METRIC_NAMES
from cfb_pin.model.problem import PROBLEM_PARAMETER_NAMES, Problem

__all__ = ["numpy_metrics"]


def _norm(x, y):
    return np.sqrt(np.maximum(x * x + y * y, DISTANCE_FLOOR))


def _circle(c1, r1, c2, r2, side, dc2=None):
    """Intersection of circle(c1, r1) and circle(c2, r2) (and its derivative when c2 moves with dc2)."""
    dx, dy = c2[0] - c1[0], c2[1] - c1[1]
    d = _norm(dx, dy)
    a = (r1 * r1 - r2 * r2 + d * d) / (2 * d)
    h2 = r1 * r1 - a * a
    h = np.sqrt(np.maximum(h2, DISTANCE_FLOOR))
    ux, uy = dx / d, dy / d
    point = (c1[0] + a * ux - side * h * uy, c1[1] + a * uy + side * h * ux)
    if dc2 is None:
        return point, h2 / (r1 * r1), None
    dd = np.where(dx * dx + dy * dy > DISTANCE_FLOOR, (dx * dc2[0] + dy * dc2[1]) / d, 0.0)
    da = dd - (r1 * r1 - r2 * r2 + d * d) * dd / (2 * d * d)
    dh = np.where(h2 > DISTANCE_FLOOR, -a * da / h, 0.0)
    dux, duy = (dc2[0] - ux * dd) / d, (dc2[1] - uy * dd) / d
    dpoint = (da * ux + a * dux - side * (dh * uy + h * duy), da * uy + a * duy + side * (dh * ux + h * dux))
    return point, h2 / (r1 * r1), dpoint


def _crossing(P, Q, l2, l3, l4):
    eqx, eqy = Q[0] - l4, Q[1]
    side_o = (eqx * 0 - eqy * -l4) / (l3 * l4)
    side_p = (eqx * P[1] - eqy * (P[0] - l4)) / (l3 * l2)
    side_e = (P[0] * 0 - P[1] * l4) / (l2 * l4)
    side_q = (P[0] * Q[1] - P[1] * Q[0]) / (l2 * l3)
    return side_o * side_p, side_e * side_q


def _installation(l1, l2, l3, l4, theta0):
    P0 = (l2 * np.cos(theta0), l2 * np.sin(theta0))
    (Qa, disc, _), (Qb, _, _) = (_circle(P0, l1, (l4, 0.0), l3, side) for side in (1, -1))
    margin_a, margin_b = (np.maximum(*_crossing(P0, Q, l2, l3, l4)) for Q in (Qa, Qb))
    take_a = margin_a <= margin_b
    Q0 = (np.where(take_a, Qa[0], Qb[0]), np.where(take_a, Qa[1], Qb[1]))
    u0 = ((Q0[0] - P0[0]) / l1, (Q0[1] - P0[1]) / l1)
    side = np.sign((l4 - (Q0[0] - P0[0])) * P0[1] - (0 - (Q0[1] - P0[1])) * P0[0])
    side = np.where(side == 0, 1.0, side)
    return P0, u0, side, disc, np.where(take_a, margin_a, margin_b)


def _pose(flexion, l1, l2, l3, l4, u0, side):
    """P, Q and dP/d(flexion) at every sample."""
    c, s = np.cos(flexion), np.sin(flexion)
    u = (c * u0[0] - s * u0[1], s * u0[0] + c * u0[1])
    centre, dcentre = (l4 - l1 * u[0], -l1 * u[1]), (l1 * u[1], -l1 * u[0])
    P, disc, dP = _circle((0.0, 0.0), l2, centre, l3, side, dcentre)
    return P, (P[0] + l1 * u[0], P[1] + l1 * u[1]), dP, disc


def _mass_properties(P, Q, l1, l2, l3, l4, b, t, t_g, alpha_o, rho_h, rho):
    """Total mass, centre of mass and I_eq about O of the five components."""
    outer, hole = alpha_o * l4 / 2, rho_h * l4 / 2
    gear = rho * np.pi * (outer**2 - hole**2) * t_g
    bars = [
        (l1, ((P[0] + Q[0]) / 2, (P[1] + Q[1]) / 2)),
        (l2, (P[0] / 2, P[1] / 2)),
        (l3, ((l4 + Q[0]) / 2, Q[1] / 2)),
        (l4, (l4 / 2, 0.0 * l4)),
    ]
    masses = [rho * b * t * length for length, _ in bars]
    mass = sum(masses) + gear
    inertia = gear * (outer**2 + hole**2) / 2
    com_x = com_y = 0.0
    for m, (length, (cx, cy)) in zip(masses, bars):
        inertia = inertia + m * (length**2 + b**2) / 12 + m * (cx * cx + cy * cy)
        com_x, com_y = com_x + m * cx, com_y + m * cy
    return mass, (com_x / mass, com_y / mass), inertia


def numpy_metrics(population: np.ndarray, problem: Problem, free_length_offset: float = 0.0):
    """(metrics, margins) of a population, columns METRIC_NAMES and CONSTRAINT_NAMES, in plain numpy."""
    par = dict(zip(PROBLEM_PARAMETER_NAMES, problem.parameters()))
    l1, l2, l3, l4, theta0, k, b, t, t_g, alpha_o, rho_h = (population[:, i : i + 1] for i in range(11))
    flexion = problem.workspace.flexions()[None, :]
    reference = problem.reference()[None, :]
    P0, u0, side, disc0, crossing0 = _installation(l1, l2, l3, l4, theta0)
    rest = _norm(P0[0] - l4, P0[1])
    P, Q, dP, disc = _pose(flexion, l1, l2, l3, l4, u0, side)
    length = _norm(P[0] - l4, P[1])
    dlength = np.where((P[0] - l4) ** 2 + P[1] ** 2 > DISTANCE_FLOOR, ((P[0] - l4) * dP[0] + P[1] * dP[1]) / length, 0)
    error = k * (length - rest - free_length_offset) * dlength - reference
    rmse = np.sqrt(np.sum(error**2, axis=1) / flexion.size)
    max_error = np.max(np.abs(error), axis=1)
    torque_term = (max_error if par["minimax"] > 0.5 else rmse) / np.max(np.abs(reference))
    rho = par["density"]
    _, com, inertia = _mass_properties(P, Q, l1, l2, l3, l4, b, t, t_g, alpha_o, rho_h, rho)
    P00, Q00, _, _ = _pose(np.zeros((1, 1)), l1, l2, l3, l4, u0, side)
    mass, com0, _ = _mass_properties(P00, Q00, l1, l2, l3, l4, b, t, t_g, alpha_o, rho_h, rho)
    d_g = np.mean(np.sqrt((com[0] - com0[0]) ** 2 + (com[1] - com0[1]) ** 2), axis=1)
    i_mean = np.mean(inertia, axis=1)
    inertia_term = i_mean / par["inertia_ref"] + par["com_offset_weight"] * d_g / par["com_offset_ref"]
    mass_term = mass[:, 0] / par["mass_ref"]
    w = problem.weights.as_tuple()
    objective = w[0] * torque_term + w[1] * inertia_term + w[2] * mass_term
    eq, op = _crossing(P, Q, l2, l3, l4)
    eqx = Q[0] - l4
    sin_input = (P[0] * Q[1] - P[1] * eqx) / (l2 * l3)
    sin_coupler = ((Q[0] - P[0]) * Q[1] - (Q[1] - P[1]) * eqx) / (l1 * l3)
    margins = {
        "shortest_link": np.maximum(np.maximum(l1 - l2, l1 - l3), l1 - l4)[:, 0],
        "grashof": (l1 + l4 - l2 - l3)[:, 0],
        "spring_length": (np.abs(rest - par["spring_length"]) - par["spring_deviation"])[:, 0],
        "installation_closure": -disc0[:, 0],
        "installation_crossed": crossing0[:, 0],
        "closure": np.max(-disc, axis=1),
        "crossed": np.max(np.maximum(eq, op), axis=1),
        "dead_point_input": np.max(par["sin2_dead_point"] - sin_input**2, axis=1),
        "dead_point_coupler": np.max(par["sin2_dead_point"] - sin_coupler**2, axis=1),
        "gear_hole": (rho_h - GEAR_HOLE_LIMIT)[:, 0],
        "torque_band": max_error - par["torque_band"],
    }
    margins = np.column_stack([margins[name] for name in CONSTRAINT_NAMES])
    violation = np.sum(np.maximum(margins, 0), axis=1)
    feasible = violation <= 0
    penalty = np.where(feasible, 0.0, par["penalty_offset"] + par["penalty_scale"] * violation)
    values = {
        "J": objective, "J_T": torque_term, "J_I": inertia_term, "J_M": mass_term, "E_T": rmse,
        "max_torque_error": max_error, "I_mean": i_mean, "M": mass[:, 0], "d_G": d_g, "l0": rest[:, 0],
        "violation": violation, "feasible": feasible.astype(float), "penalized": objective + penalty,
    }  # fmt: skip
    return np.column_stack([values[name] for name in METRIC_NAMES]), margins
