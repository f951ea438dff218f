"""As built, not as drawn: tolerances, Monte-Carlo yield, Sobol' indices, linear propagation, allocation (mm)."""

from .tolerances import DEFAULT_TOLERANCES, TOLERANCE_NAMES, ToleranceSpec, load_tolerances

__all__ = ["DEFAULT_TOLERANCES", "TOLERANCE_NAMES", "ToleranceSpec", "load_tolerances"]
