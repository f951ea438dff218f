"""The spring free-length offset delta (MODEL.md s. 14): F = k (l_s - (l0 + delta)), default 0 changes nothing."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from cfb_pin import PAPER_WORKSPACE, TABLE_II, BatchEvaluator, DesignError, evaluate
from cfb_pin.model.antagonistic import branch_curve
from cfb_pin.model.evaluator import design_function
from cfb_pin.model.geometry import installation, pose
from cfb_pin.model.torque import branch_torque, moment_arm_torque, spring_state


def test_zero_offset_reproduces_the_table_ii_numbers_bit_for_bit(problem):
    nominal = evaluate(TABLE_II, problem)
    explicit = evaluate(TABLE_II, problem, free_length_offset=0.0)
    for name in ("E_T", "I_mean", "M", "d_G", "l0", "J"):
        assert getattr(explicit, name) == getattr(nominal, name)
    np.testing.assert_array_equal(explicit.torque, nominal.torque)
    # MODEL.md s. 12 test vector
    assert nominal.l0 == pytest.approx(76.0002, abs=1e-4)
    assert nominal.E_T == pytest.approx(0.24464, abs=1e-5)
    assert nominal.J == pytest.approx(0.046155, abs=1e-6)


@pytest.mark.parametrize("delta", [-0.7, 0.3, 1.5])
def test_offset_torque_equals_the_moment_arm_route(delta):
    """tau(delta) = k (l_s - l0 - delta) d_e with d_e from implicit differentiation of the closure."""
    s = ca.SX.sym("s")
    x = ca.DM(TABLE_II.to_array())
    install = installation(x, delta)
    f = ca.Function("f", [s], [branch_torque(s, x, install), *moment_arm_torque(s, x, install)[:2]])
    plain = ca.Function("g", [s], [spring_state(s, x, installation(x)).length])
    l0 = float(installation(x).spring_length)
    for flexion in (0.0, 0.37, 0.95):
        torque, moment_form, arm = (float(v) for v in f(flexion))
        expected = TABLE_II.k * (float(plain(flexion)) - l0 - delta) * arm
        assert torque == pytest.approx(expected, rel=1e-10, abs=1e-12)
        assert moment_form == pytest.approx(expected, rel=1e-10, abs=1e-12)
    # At installation the preloaded spring pushes: tau(0) = -k delta d_e(0), and the free length is l0 + delta.
    assert float(installation(x, delta).free_length) == pytest.approx(l0 + delta, abs=1e-12)


def test_offset_is_linear_in_delta_and_matches_finite_differences_of_the_potential():
    x = ca.DM(TABLE_II.to_array())
    s = ca.SX.sym("s")
    delta = 0.4
    potential = ca.Function("U", [s], [spring_state(s, x, installation(x, delta)).potential])
    curve = branch_curve(TABLE_II, delta)
    for flexion in (0.1, 0.5, 0.9):
        h = 1e-6
        fd = (float(potential(flexion + h)) - float(potential(flexion - h))) / (2 * h)
        assert curve.torque(flexion) == pytest.approx(fd, rel=1e-6)
    tau0, tau1, tau2 = (branch_curve(TABLE_II, d).torque(0.5) for d in (0.0, delta, 2 * delta))
    assert tau2 - tau1 == pytest.approx(tau1 - tau0, rel=1e-9)
    assert float(pose(0.5, x).P[0]) == pytest.approx(float(pose(0.5, x, installation(x, delta)).P[0]))


def test_batch_offsets_per_row_and_shared_match_the_single_design_route(problem):
    rows = np.tile(TABLE_II.to_array(), (6, 1))
    deltas = np.array([0.0, 0.5, -0.5, 1.0, 0.25, -1.25])
    singles = np.array([evaluate(TABLE_II, problem, free_length_offset=d).E_T for d in deltas])
    with BatchEvaluator(problem, threads=2) as compiled:
        assert compiled.evaluate(rows, free_length_offsets=deltas)["E_T"] == pytest.approx(singles, rel=1e-12)
        shared = compiled.evaluate(rows, free_length_offsets=0.5)["E_T"]
        assert shared == pytest.approx(np.full(6, singles[1]), rel=1e-12)
        default = compiled.evaluate(rows)["E_T"]
        np.testing.assert_array_equal(default, compiled.evaluate(rows, free_length_offsets=0)["E_T"])
    vm = BatchEvaluator(problem, compiled=False, threads=1)
    assert vm.evaluate(rows, free_length_offsets=deltas)["E_T"] == pytest.approx(singles, rel=1e-12)
    # l0 stays the installed length; the spring-length design rule does not move with delta
    assert vm.evaluate(rows, free_length_offsets=deltas)["l0"] == pytest.approx(np.full(6, 76.00018906790072))


def test_design_function_names_the_offset_input():
    assert design_function(PAPER_WORKSPACE).name_in() == ["x", "weights", "params", "reference", "free_length_offset"]


@pytest.mark.parametrize("bad", [np.zeros(3), [np.nan, 0, 0, 0], "x"])
def test_bad_offsets_are_refused(problem, batch_evaluator, bad):
    rows = np.tile(TABLE_II.to_array(), (4, 1))
    with pytest.raises(DesignError, match="free_length_offset"):
        batch_evaluator.evaluate(rows, free_length_offsets=bad)
