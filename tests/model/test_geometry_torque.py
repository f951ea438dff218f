"""Geometry, spring torque and stiffness against independent routes.

Routes: a numpy Newton continuation of the loop closure (geometry), finite differences of U and of
tau_B, the paper's moment-arm form, and a force balance on the coupler (statics).
"""

import casadi as ca
import numpy as np
import pytest

from cfb_pin.model.design import TABLE_II
from cfb_pin.model.evaluator import evaluate
from cfb_pin.model.geometry import installation, pose
from cfb_pin.model.torque import branch_stiffness, branch_torque, moment_arm_torque, spring_state, torque_sensitivity

FLEXIONS = np.linspace(0.0, 1.0, 41)


def branch_functions():
    s = ca.SX.sym("flexion")
    x = ca.SX.sym("x", 11)
    install = installation(x)
    current = pose(s, x, install)
    moment_torque, arm, ratio = moment_arm_torque(s, x, install)
    return ca.Function(
        "branch",
        [s, x],
        [
            spring_state(s, x, install).potential,
            branch_torque(s, x, install),
            branch_stiffness(s, x, install),
            moment_torque,
            current.P,
            current.Q,
            current.theta,
            current.psi,
            spring_state(s, x, install).force,
            torque_sensitivity(s, x),
        ],
    )


BRANCH = branch_functions()


def values(flexion, design):
    out = BRANCH(flexion, design)
    return [np.asarray(v).ravel() if v.numel() > 1 else float(v) for v in out]


def designs(feasible):
    return [TABLE_II.to_array()] + list(feasible[:8])


def newton_theta(design, flexions):
    """Input angle theta along the flexions by Newton continuation of |l2 u(theta) + l1 u(phi) - E| = l3."""
    l1, l2, l3, l4, theta0 = design[:5]
    E = np.array([l4, 0.0])
    phi0 = float(pose(0.0, ca.DM(design)).phi)  # the crossed assembly's coupler angle
    theta, result = theta0, []
    for flexion in flexions:
        phi = phi0 + flexion
        for _ in range(50):
            P = l2 * np.array([np.cos(theta), np.sin(theta)])
            r = P + l1 * np.array([np.cos(phi), np.sin(phi)]) - E
            f = r @ r - l3**2
            df = 2 * r @ (l2 * np.array([-np.sin(theta), np.cos(theta)]))
            step = f / df
            theta -= step
            if abs(step) < 1e-15:
                break
        result.append(theta)
    return np.array(result)


def test_closure_lengths_and_residual_along_workspace(feasible_designs):
    for design in designs(feasible_designs):
        e = evaluate(design)
        P = np.c_[e.samples["Px"], e.samples["Py"]]
        Q = np.c_[e.samples["Qx"], e.samples["Qy"]]
        E = np.array([design[3], 0.0])
        assert np.max(e.samples["closure_residual"]) < 1e-9
        np.testing.assert_allclose(np.linalg.norm(P, axis=1), design[1], rtol=0, atol=1e-9)
        np.testing.assert_allclose(np.linalg.norm(Q - P, axis=1), design[0], rtol=0, atol=1e-9)
        np.testing.assert_allclose(np.linalg.norm(Q - E, axis=1), design[2], rtol=0, atol=1e-9)
        # the coupler turns by exactly the flexion
        phi = np.unwrap(np.arctan2(Q[:, 1] - P[:, 1], Q[:, 0] - P[:, 0]))
        np.testing.assert_allclose(phi - phi[0], e.flexion, atol=1e-12)


def test_pose_matches_newton_continuation_from_installation(feasible_designs):
    for design in designs(feasible_designs):
        theta_newton = newton_theta(design, FLEXIONS)
        theta_closed = np.array([values(f, design)[6] for f in FLEXIONS])
        np.testing.assert_allclose(np.unwrap(theta_closed), theta_newton, atol=1e-11)


def test_installation_is_crossed_and_stays_crossed(feasible_designs):
    for design in designs(feasible_designs):
        e = evaluate(design)
        O, E = np.zeros(2), np.array([design[3], 0.0])
        P = np.c_[e.samples["Px"], e.samples["Py"]]
        Q = np.c_[e.samples["Qx"], e.samples["Qy"]]
        for p, q in zip(P, Q):  # segments OP and EQ intersect: solve O + s (P - O) = E + r (Q - E)
            s, r = np.linalg.solve(np.c_[p - O, E - q], E - O)
            assert 0 <= s <= 1 and 0 <= r <= 1
        np.testing.assert_allclose(P[0], design[1] * np.array([np.cos(design[4]), np.sin(design[4])]), atol=1e-12)


def test_branch_is_continuous_with_installation(feasible_designs):
    for design in designs(feasible_designs):
        fine = np.linspace(0, 1, 2001)
        P = np.array([values(f, design)[4] for f in fine])
        steps = np.linalg.norm(np.diff(P, axis=0), axis=1)
        # |dP/d dtheta| is bounded: no jump to the other assembly branch anywhere
        assert steps.max() < 5 * np.median(steps) + 1e-9
        assert steps.max() < design[1] * 0.01


def test_crossed_choice_rejects_the_open_assembly():
    # Mirror Q0 to the other circle intersection: the open four-bar. The installation must pick the crossed one.
    install = installation(ca.DM(TABLE_II.to_array()))
    assert float(install.crossing_margin) < 0
    P0, Q0 = np.asarray(install.P0).ravel(), np.asarray(install.Q0).ravel()
    E = np.array([TABLE_II.l4, 0.0])
    axis = (E - P0) / np.linalg.norm(E - P0)
    foot = P0 + axis * ((Q0 - P0) @ axis)
    Q_open = 2 * foot - Q0
    s, r = np.linalg.solve(np.c_[P0, E - Q_open], E)
    assert not (0 <= s <= 1 and 0 <= r <= 1)


def statics_torque(design, P, Q, force):
    """Holding torque on the coupler from the force balance of the coupler (two-force links l2, l3).

    Unknowns: axial forces f2 (along OP), f3 (along EQ) and the applied couple tau. Spring force on pin P
    pulls toward E with magnitude F_s (tension positive).
    """
    E = np.array([design[3], 0.0])
    u2 = P / np.linalg.norm(P)
    u3 = (Q - E) / np.linalg.norm(Q - E)
    spring = force * (E - P) / np.linalg.norm(E - P)
    arm = Q - P
    A = np.array([[u2[0], u3[0], 0.0], [u2[1], u3[1], 0.0], [0.0, arm[0] * u3[1] - arm[1] * u3[0], 1.0]])
    f2, f3, tau = np.linalg.solve(A, -np.array([spring[0], spring[1], 0.0]))
    return tau


def test_torque_four_routes_agree(feasible_designs):
    h = 1e-5
    for design in designs(feasible_designs):
        scale = max(1.0, max(abs(values(f, design)[1]) for f in FLEXIONS))
        for f in FLEXIONS[1:-1]:
            U, tau, K, tau_arm, P, Q, theta, psi, force, _ = values(f, design)
            U_plus, U_minus = values(f + h, design)[0], values(f - h, design)[0]
            tau_fd = (U_plus - U_minus) / (2 * h)
            assert abs(tau - tau_fd) < 1e-6 * scale
            assert abs(tau - tau_arm) < 1e-10 * scale
            assert abs(tau - statics_torque(design, P, Q, force)) < 1e-10 * scale


def test_stiffness_is_derivative_of_torque(feasible_designs):
    h = 1e-5
    for design in designs(feasible_designs):
        for f in FLEXIONS[1:-1]:
            K = values(f, design)[2]
            K_fd = (values(f + h, design)[1] - values(f - h, design)[1]) / (2 * h)
            assert abs(K - K_fd) < 1e-5 * max(1.0, abs(K))


def test_design_sensitivities_match_finite_differences():
    design = TABLE_II.to_array()
    for f in (0.2, 0.7):
        sensitivity = values(f, design)[9]
        for i in range(11):
            h = 1e-6 * max(1.0, abs(design[i]))
            up, down = design.copy(), design.copy()
            up[i] += h
            down[i] -= h
            fd = (values(f, up)[1] - values(f, down)[1]) / (2 * h)
            assert abs(sensitivity[i] - fd) < 1e-5 * max(1.0, abs(fd))


def test_spring_is_free_at_installation_and_l0_is_76mm():
    e = evaluate(TABLE_II)
    assert abs(e.l0 - 76.000) < 1e-3
    assert e.samples["spring_length"][0] == pytest.approx(e.l0, abs=1e-12)
    assert abs(e.torque[0]) < 1e-12
