"""The actuator check: analytic antagonistic model against Pinocchio statics of the actuator URDF, and verdicts."""

from __future__ import annotations

import numpy as np
import pytest

from cfb_pin.model.actuator_spec import spec_from_dict
from cfb_pin.model.antagonistic import output_stiffness, output_torque
from cfb_pin.model.design import TABLE_II
from cfb_pin.validation.actuator_check import actuator_map, check_actuator

SPEC = {
    "stiffness": {"min": 0.025, "max": 0.12, "unit": "N m/rad"},
    "deflection": {"max": 0.15},
    "torque": {"max": 0.015, "unit": "N m"},
    "mass": {"budget": 120.0},
    "preload": {"max": 0.8},
    "check": {"preloads": 3, "deflections": 3},
}


@pytest.fixture(scope="module")
def table_ii_check():
    return check_actuator(TABLE_II, spec_from_dict(SPEC))


def test_analytic_model_and_pinocchio_statics_agree_to_1e_9(table_ii_check):
    grid = table_ii_check.map
    scale_t, scale_k = np.max(np.abs(grid.torque)), np.max(np.abs(grid.stiffness))
    assert np.max(np.abs(grid.multibody_torque - grid.torque)) / scale_t < 1e-9
    assert np.max(np.abs(grid.multibody_stiffness - grid.stiffness)) / scale_k < 1e-9
    # the analytic grid is the antagonistic model of MODEL.md s. 10 (carriers +-e, output at delta)
    E, D = np.meshgrid(grid.preload, grid.deflection, indexing="ij")
    np.testing.assert_allclose(grid.torque, -output_torque(TABLE_II, E, -E, D), rtol=1e-14, atol=1e-14)
    np.testing.assert_allclose(grid.stiffness, output_stiffness(TABLE_II, E, -E, D), rtol=1e-14)
    # and its stiffness is the slope of its torque (central differences, an independent route)
    h = 1e-6
    slope = (
        actuator_map(TABLE_II, grid.preload, grid.deflection + h, multibody=False).torque
        - actuator_map(TABLE_II, grid.preload, grid.deflection - h, multibody=False).torque
    ) / (2 * h)
    np.testing.assert_allclose(slope, grid.stiffness, rtol=1e-7)


def test_requirement_lines(table_ii_check):
    verdicts = {r.name: r for r in table_ii_check.requirements}
    assert list(verdicts) == [
        "stiffness_max",
        "stiffness_min",
        "torque",
        "flexion_workspace",
        "dead_points",
        "mass",
        "multibody_agreement",
    ]
    grid = table_ii_check.map
    assert verdicts["torque"].value == pytest.approx(np.max(np.abs(grid.torque)), rel=1e-9)
    assert verdicts["torque"].passed == (verdicts["torque"].value >= 15.0)
    assert verdicts["mass"].value == pytest.approx(grid.multibody_mass) and verdicts["mass"].passed
    assert 2 * table_ii_check.branch_mass < grid.multibody_mass  # the URDF adds the output and Oldham parts
    assert verdicts["flexion_workspace"].passed and verdicts["dead_points"].passed
    assert verdicts["multibody_agreement"].passed
    k_high_end = grid.stiffness[-1]
    assert verdicts["stiffness_min"].value == pytest.approx(np.max(np.abs(k_high_end / 25.0 - 1)))
    for r in table_ii_check.requirements:
        assert r.line().startswith(("PASS ", "FAIL ")) and r.name in r.line()
    assert table_ii_check.passed == all(r.passed for r in table_ii_check.requirements)
    document = table_ii_check.to_dict()
    assert document["spec"]["units"]["stiffness"] == "N mm/rad" and len(document["map"]["torque"]) == 3


def test_failing_requirements_are_reported():
    spec = spec_from_dict({**SPEC, "torque": {"max": 1.0, "unit": "N m"}, "mass": {"budget": 50.0}})
    check = check_actuator(TABLE_II, spec, multibody=False)
    verdicts = {r.name: r for r in check.requirements}
    assert not verdicts["torque"].passed and not verdicts["mass"].passed and not check.passed
    assert "multibody_agreement" not in verdicts
    assert verdicts["mass"].line().startswith("FAIL mass: required <= 50 g")
    wide = spec_from_dict({**SPEC, "preload": {"min": 0.4, "max": 1.3}})
    assert not {r.name: r for r in check_actuator(TABLE_II, wide, multibody=False).requirements}["stiffness_min"].passed
