"""The variable registry: every named engine and controller variable, its unit and meaning.

One copy of what a variable *is* (name -> unit, description, symbol, station), read by the
engine (``engine.turbofan.UNITS``), the CLI (units of identified models), the FMU interface
(units and descriptions of the FMI variables) and the modelDescription writer (the
``UnitDefinitions`` of the units used here), and by the controller FMU and the SSP writer.
Stations are SAE ARP755 numbers (2 fan face, 13 fan exit, 25 HPC face, 3 HPC exit,
4 combustor exit, 45 LPT face, 5 LPT exit, 16 bypass duct, 7 mixer exit, 8 nozzle throat).

This module imports nothing but the standard library: it is vendored into FMU resources with
the rest of ``data/``.
"""

import dataclasses

from .conversions import RPM_RAD_S
# the flight condition, in this order everywhere (CSV columns, FMU variables, flight profiles):
# altitude [m], Mach number, ISA temperature offset [K]; data.flight keeps the tuple (the
# committed envelope models' provenance digests that file), registered below
from .flight import FLIGHT_COLUMNS  # noqa: F401


@dataclasses.dataclass(frozen=True)
class Variable:
    """One named variable.

    Parameters
    ----------
    name : str
        Name in CSV columns, model files and FMUs (``W_f``).
    unit : str
        Physical unit, a key of :data:`UNIT_DEFINITIONS`.
    description : str
        One line for the FMU's modelDescription and reports.
    symbol : str
        Matplotlib mathtext for plot labels (``$W_f$``).
    station : str or None
        The SAE ARP755 station(s) it belongs to (``"4"``, ``"7/2"`` for a ratio), or ``None``
        for a shaft or lever quantity.
    """

    name: str
    unit: str
    description: str
    symbol: str
    station: object = None


#: The registry, by name (engine inputs, engine outputs, controller commands, then the flight
#: condition).
VARIABLES = {v.name: v for v in (
    Variable("W_f", "kg/s", "fuel mass flow into the combustor", "$W_f$", "3-4"),
    Variable("A_n", "m2", "nozzle throat area (station 8)", "$A_n$", "8"),
    Variable("n_HC", "rpm", "high-pressure spool speed (HPC, HPT)", "$n_{HC}$"),
    Variable("n_LC", "rpm", "low-pressure spool speed (fan, LPT)", "$n_{LC}$"),
    Variable("EPR", "1", "engine pressure ratio p_t7/p_t2", "EPR", "7/2"),
    Variable("PR_C", "1", "overall compression pressure ratio p_t3/p_t2", "$PR_C$", "3/2"),
    Variable("T_t4", "K", "combustor exit total temperature (station 4)", "$T_{t4}$", "4"),
    Variable("F_n", "N", "net thrust", "$F_n$", "8"),
    Variable("SM_fan", "%", "fan surge margin", "$SM_{fan}$", "2-13"),
    Variable("SM_HPC", "%", "HPC surge margin", "$SM_{HPC}$", "25-3"),
    Variable("PLA", "1", "power lever angle, 0..1 (clamped)", "PLA"),
    Variable("EPR_offset", "1", "offset added to the scheduled EPR set point",
             "$\\Delta$EPR"),
    # the flight condition (station 0: free stream), ICAO standard atmosphere (data.flight)
    Variable("H", "m", "geopotential (pressure) altitude of the flight condition (ICAO ISA)",
             "$H$", "0"),
    Variable("Ma", "1", "flight Mach number", "$Ma$", "0"),
    Variable("dT_ISA", "K", "ambient temperature offset from the ISA standard day",
             "$\\Delta T_{ISA}$", "0"),
)}

#: The engine's inputs (the paper's u = [W_f, A_n]), in this order everywhere.
ENGINE_INPUTS = ("W_f", "A_n")
#: The engine's states (spool speeds).
ENGINE_STATES = ("n_HC", "n_LC")
#: The NCL engine's outputs, in this order everywhere.
ENGINE_OUTPUTS = ("n_HC", "n_LC", "EPR", "PR_C", "T_t4", "F_n", "SM_fan", "SM_HPC")

#: ``unit name -> FMI BaseUnit attributes`` (SI exponents and factor to the SI base): the
#: modelDescription's ``UnitDefinitions`` and the SSP's units.
UNIT_DEFINITIONS = {
    "kg/s": {"kg": "1", "s": "-1"},
    "m": {"m": "1"},
    "m2": {"m": "2"},
    "rpm": {"rad": "1", "s": "-1", "factor": repr(RPM_RAD_S)},
    "K": {"K": "1"},
    "N": {"kg": "1", "m": "1", "s": "-2"},
    "%": {"factor": "0.01"},
    "1": {},
    "s": {"s": "1"},
    "1/s": {"s": "-1"},
}

#: Units an FMU variable may have (those with a definition).
KNOWN_UNITS = tuple(UNIT_DEFINITIONS)


def units_of(names):
    """``{name: unit}`` of registered *names*, in their order.

    Parameters
    ----------
    names : iterable of str
        Registered variable names.

    Returns
    -------
    dict
    """
    return {name: VARIABLES[name].unit for name in names}


#: Units of the engine's variables (inputs, then outputs): ``engine.turbofan.UNITS``.
ENGINE_UNITS = units_of(ENGINE_INPUTS + ENGINE_OUTPUTS)

#: Descriptions of every registered variable.
DESCRIPTIONS = {name: v.description for name, v in VARIABLES.items()}
