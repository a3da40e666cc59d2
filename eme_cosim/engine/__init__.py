"""Reference nonlinear component-level (NCL) engine models: thermo, maps, components, solver.

Self-contained for vendoring into FMU resources: relative imports only; numpy, scipy and the
standard library besides ``..errors`` and ``..data``.
"""

from .operating_point import OperatingPoint
from .turbofan import OUTPUTS, UNITS, Turbofan, load_turbofan

__all__ = ["OUTPUTS", "UNITS", "OperatingPoint", "Turbofan", "load_turbofan"]
