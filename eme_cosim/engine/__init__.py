"""Reference nonlinear component-level (NCL) engine models: thermo, maps, components, solver.

Self-contained for vendoring into FMU resources: relative imports only; numpy and the
standard library besides ``..errors`` and ``..data``.

- :func:`load_turbofan` / :class:`Turbofan`: the two-spool mixed-exhaust reference engine
  (steady state, transient, linearisation; see ``docs/CONTRACTS.md``).
- :class:`TransientSimulator`: time stepping with get/set state.
- :class:`Turbojet`: single-spool engine from the same components (pyCycle benchmark).
"""

from .operating_point import OperatingPoint
from .transient import TransientSimulator
from .turbofan import OUTPUTS, UNITS, Turbofan, load_turbofan
from .turbojet import Turbojet

__all__ = ["OUTPUTS", "UNITS", "OperatingPoint", "TransientSimulator", "Turbofan", "Turbojet",
           "load_turbofan"]
