"""A branch whose spring is preloaded at installation (free length l0 + delta), swept in Pinocchio."""

from __future__ import annotations

import numpy as np
import pytest

from cfb_pin.model.antagonistic import branch_curve
from cfb_pin.model.design import TABLE_II
from cfb_pin.model.target import Workspace
from cfb_pin.validation.checks import quasi_static_sweep


@pytest.mark.parametrize("delta", [0.5, -0.8])
def test_preloaded_multibody_sweep_equals_the_analytic_as_built_torque(delta):
    workspace = Workspace(0.0, 1.0, 21)
    report = quasi_static_sweep(TABLE_II, workspace, free_length_offset=delta)
    scale = np.max(np.abs(report.analytic_torque))
    assert report.max_difference <= 1e-9 * scale
    # the preload is really there: tau(0) = -k delta d_e(0) != 0, and the curve moved from the delta = 0 one
    assert abs(report.torque[0]) > 1e-3
    assert np.max(np.abs(report.torque - branch_curve(TABLE_II).torque(workspace.flexions()))) > 1e-2
