"""cfb_pin: design and validation of crossed four-bar elastic branches for antagonistic VSAs."""

__version__ = "0.1.0"

from .design import DEFAULT_BOUNDS, PARAMETER_NAMES, TABLE_II, Bounds, Design, get_preset  # noqa: E402
from .design_io import load_design, save_design  # noqa: E402
from .evaluator import BatchEvaluator, Evaluation, evaluate  # noqa: E402
from .exceptions import CfbPinError, ConfigError, DesignError, OptionalDependencyError, UrdfError  # noqa: E402
from .problem import PAPER_WEIGHTS, Constraints, Penalty, Problem, Scales, Weights  # noqa: E402
from .structure import Material  # noqa: E402
from .target import PAPER_TARGET, PAPER_WORKSPACE, Target, Workspace  # noqa: E402

__all__ = [
    "__version__",
    "Bounds", "Design", "DEFAULT_BOUNDS", "PARAMETER_NAMES", "TABLE_II", "get_preset", "load_design", "save_design",
    "evaluate", "BatchEvaluator", "Evaluation",
    "CfbPinError", "ConfigError", "DesignError", "OptionalDependencyError", "UrdfError",
    "Problem", "Weights", "Scales", "Constraints", "Penalty", "PAPER_WEIGHTS", "Material",
    "Target", "Workspace", "PAPER_TARGET", "PAPER_WORKSPACE",
]
