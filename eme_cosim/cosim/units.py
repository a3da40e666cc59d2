"""Units of FMU variables: when two FMUs' values can be compared, and how to convert them.

A unit is described as in FMI 2.0's ``<UnitDefinitions>``: exponents of the SI base units
``kg, m, s, A, K, mol, cd, rad`` with ``factor`` and ``offset`` such that
``value_in_base_units = factor * value + offset``. An FMU that declares a unit with a
``<BaseUnit>`` is taken at its word; other unit names are looked up in :data:`UNITS`, the one
table of the unit names the harness knows (SI and the common engine-deck units: rpm, degC,
kPa, bar, psi, lb/s, ...). Two units with the same exponents are convertible
(:func:`conversion`); anything else is refused with :class:`UnitMismatch`.
"""

from ..data.conversions import DEGR_K, FOOT_M, INCH_M, LBF_N, LBM_KG, PSI_PA, RPM_RAD_S
from ..errors import InputDataError

#: Order of the SI base-unit exponents (FMI 2.0 ``BaseUnit`` attributes).
BASE = ("kg", "m", "s", "A", "K", "mol", "cd", "rad")


def _dims(**exponents):
    return tuple(int(exponents.get(b, 0)) for b in BASE)


_ONE = _dims()
_SPEED = _dims(rad=1, s=-1)
_PRESSURE = _dims(kg=1, m=-1, s=-2)
_FORCE = _dims(kg=1, m=1, s=-2)
_MASS_FLOW = _dims(kg=1, s=-1)
_AREA = _dims(m=2)

#: ``unit name -> (exponents, factor, offset)``, ``base = factor * value + offset``.
UNITS = {
    "1": (_ONE, 1.0, 0.0), "%": (_ONE, 0.01, 0.0), "-": (_ONE, 1.0, 0.0),
    "rad/s": (_SPEED, 1.0, 0.0), "1/s": (_dims(s=-1), 1.0, 0.0),
    "rpm": (_SPEED, RPM_RAD_S, 0.0), "rev/min": (_SPEED, RPM_RAD_S, 0.0),
    "K": (_dims(K=1), 1.0, 0.0), "degC": (_dims(K=1), 1.0, 273.15),
    "degR": (_dims(K=1), DEGR_K, 0.0), "degF": (_dims(K=1), DEGR_K, 273.15 - 160.0 / 9.0),
    "Pa": (_PRESSURE, 1.0, 0.0), "kPa": (_PRESSURE, 1e3, 0.0), "MPa": (_PRESSURE, 1e6, 0.0),
    "bar": (_PRESSURE, 1e5, 0.0), "psi": (_PRESSURE, PSI_PA, 0.0),
    "N": (_FORCE, 1.0, 0.0), "kN": (_FORCE, 1e3, 0.0), "lbf": (_FORCE, LBF_N, 0.0),
    "kg/s": (_MASS_FLOW, 1.0, 0.0), "kg/h": (_MASS_FLOW, 1.0 / 3600.0, 0.0),
    "lb/s": (_MASS_FLOW, LBM_KG, 0.0), "lbm/s": (_MASS_FLOW, LBM_KG, 0.0),
    "m2": (_AREA, 1.0, 0.0), "m^2": (_AREA, 1.0, 0.0), "cm2": (_AREA, 1e-4, 0.0),
    "in2": (_AREA, INCH_M ** 2, 0.0), "ft2": (_AREA, FOOT_M ** 2, 0.0),
    "m": (_dims(m=1), 1.0, 0.0), "s": (_dims(s=1), 1.0, 0.0), "kg": (_dims(kg=1), 1.0, 0.0),
    "W": (_dims(kg=1, m=2, s=-3), 1.0, 0.0), "kW": (_dims(kg=1, m=2, s=-3), 1e3, 0.0),
}


class UnitMismatch(InputDataError):
    """Two variables compared or connected have units that do not convert into each other."""


def definitions(model_description):
    """``unit name -> (exponents, factor, offset)`` from an FMU's ``<UnitDefinitions>``.

    Parameters
    ----------
    model_description : fmpy.model_description.ModelDescription
        As read by fmpy; units without a ``<BaseUnit>`` are left out.

    Returns
    -------
    dict
    """
    found = {}
    for unit in getattr(model_description, "unitDefinitions", None) or []:
        base = getattr(unit, "baseUnit", None)
        if base is None:
            continue
        found[unit.name] = (tuple(int(getattr(base, b, 0) or 0) for b in BASE),
                            float(base.factor if base.factor is not None else 1.0),
                            float(base.offset if base.offset is not None else 0.0))
    return found


def _spec(unit, declared):
    if unit in declared:
        return declared[unit]
    return UNITS.get(unit)


def _dims_text(dims):
    parts = [f"{b}^{e}" if e != 1 else b for b, e in zip(BASE, dims) if e]
    return "*".join(parts) or "1"


def conversion(from_unit, to_unit, from_declared=None, to_declared=None, what="value"):
    """How to express a value in *from_unit* in *to_unit*: ``(factor, offset)`` or ``None``.

    Parameters
    ----------
    from_unit, to_unit : str
        Unit names (``""``: not declared).
    from_declared, to_declared : dict, optional
        :func:`definitions` of the FMUs the units come from (preferred over :data:`UNITS`).
    what : str
        Names the compared variables in an error message.

    Returns
    -------
    tuple of float or None
        ``None`` when the values compare directly (the same unit, or a unit not declared by
        one side); else ``(a, b)`` with ``value_to = a * value_from + b``.

    Raises
    ------
    UnitMismatch
        When the units measure different quantities, or one is unknown to both the FMU's
        unit definitions and :data:`UNITS`.
    """
    from_declared, to_declared = from_declared or {}, to_declared or {}
    if not from_unit or not to_unit:
        return None
    src, dst = _spec(from_unit, from_declared), _spec(to_unit, to_declared)
    if from_unit == to_unit and (src is None or dst is None or src == dst):
        return None
    for unit, spec in ((from_unit, src), (to_unit, dst)):
        if spec is None:
            raise UnitMismatch(f"{what}: unit {unit!r} is not declared with a BaseUnit in "
                               f"the FMU and not one the harness knows; expected one of "
                               f"{', '.join(sorted(UNITS))}, or the same unit on both sides")
    if src[0] != dst[0]:
        raise UnitMismatch(f"{what}: unit {from_unit!r} ({_dims_text(src[0])}) cannot be "
                           f"converted to {to_unit!r} ({_dims_text(dst[0])}); expected units "
                           f"of the same quantity (check the name map)")
    # base = f1 x + o1 = f2 y + o2  ->  y = (f1 / f2) x + (o1 - o2) / f2
    a, b = src[1] / dst[1], (src[2] - dst[2]) / dst[1]
    if a == 1.0 and b == 0.0:
        return None
    return a, b
