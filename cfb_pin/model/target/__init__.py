"""Target torque curves of a branch and the flexion workspace they are fitted over (MODEL.md s. 5 and 13).

A target is known to the compiled model only through its values tau_ref(dtheta_j) at the workspace
samples (:meth:`Target.values`), a parameter vector of the evaluator: a new target on the same
workspace needs no recompilation. Kinds: :class:`PolynomialTarget` (sum_i a_i dtheta^i, i >= 1),
:class:`SampledTarget` (points joined by a shape-preserving cubic, PCHIP) and :class:`StiffnessTarget`
(a stiffness profile K_ref, polynomial or sampled, integrated from tau_ref(0) = 0).
"""

from .base import Target
from .polynomial import PolynomialTarget
from .sampled import SampledTarget
from .stiffness import StiffnessTarget
from .tables import PAPER_TARGET, PAPER_WORKSPACE, TARGET_KEYS, get_target_preset, target_from_table
from .workspace import MAX_WORKSPACE_SAMPLES, Workspace

__all__ = [
    "MAX_WORKSPACE_SAMPLES",
    "Workspace",
    "Target",
    "PolynomialTarget",
    "SampledTarget",
    "StiffnessTarget",
    "TARGET_KEYS",
    "PAPER_TARGET",
    "PAPER_WORKSPACE",
    "get_target_preset",
    "target_from_table",
]
