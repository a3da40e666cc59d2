"""Reference nonlinear component-level (NCL) engine models: thermo, maps, components, solver.

Self-contained for vendoring into FMU resources: relative imports only; numpy and the
standard library besides ``..errors`` and ``..data``.

- :func:`load_turbofan` / :class:`Turbofan`: the two-spool mixed-exhaust reference engine
  (steady state, transient, linearisation; see ``docs/CONTRACTS.md``).
- :class:`TransientSimulator`: time stepping with get/set state.
- :class:`Turbojet`: single-spool engine from the same components (pyCycle benchmark).

The names are loaded on first use (PEP 562): importing a light submodule such as
``engine.ambient`` (the CLI's envelope bounds) must not pull in the turbofan, its maps and
scipy, which cost most of the CLI's start-up time.
"""

import importlib

#: public name -> the submodule that defines it
_EXPORTS = {
    "OperatingPoint": "operating_point",
    "TransientSimulator": "transient",
    "OUTPUTS": "turbofan",
    "UNITS": "turbofan",
    "Turbofan": "turbofan",
    "load_turbofan": "turbofan",
    "Turbojet": "turbojet",
}

__all__ = sorted(_EXPORTS)


def __getattr__(name):
    """Import the submodule defining ``name`` on first access and return the attribute."""
    module = _EXPORTS.get(name)
    if module is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(importlib.import_module(f".{module}", __name__), name)
    globals()[name] = value
    return value


def __dir__():
    """The module's names, including the lazily loaded public ones."""
    return sorted(set(globals()) | set(_EXPORTS))
