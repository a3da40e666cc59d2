"""One-dimensional compressible flow relations for a locally perfect gas.

Used where a static state is needed (mixer inlets, nozzle throat). The ratio of specific
heats comes from the real-gas cp of :mod:`.thermo` at the total temperature, which is
accurate to well under 0.1 % in flow and static pressure over these temperature drops.
"""

import math


def flow_function(mach, g):
    """Corrected flow per area ``W sqrt(R Tt) / (Pt A sqrt(g))`` at Mach *mach*, gamma *g*."""
    return mach * (1.0 + 0.5 * (g - 1.0) * mach * mach) ** (-0.5 * (g + 1.0) / (g - 1.0))


def mach_from_flow(q, g):
    """Subsonic Mach number with ``flow_function(M, g) == q``.

    Returns ``(mach, supercritical)``. When *q* exceeds the choked value the stream cannot
    pass the area subsonically; the result is then M = 1 and ``supercritical=True`` so the
    caller can extend its residual continuously instead of failing mid-iteration.
    """
    q_max = flow_function(1.0, g)
    if q >= q_max:
        return 1.0, True
    mach = q / q_max * 0.5 if q < 0.5 * q_max else 0.5
    gm = 0.5 * (g - 1.0)
    expo = -0.5 * (g + 1.0) / (g - 1.0)
    for _ in range(50):
        base = 1.0 + gm * mach * mach
        f = mach * base ** expo
        # d/dM [M base^e] = base^(e-1) (base + 2 e gm M^2)
        df = base ** (expo - 1.0) * (base + 2.0 * expo * gm * mach * mach)
        step = (f - q) / df
        new = mach - step
        if new <= 0.0:
            new = 0.5 * mach
        elif new >= 1.0:
            new = 0.5 * (mach + 1.0)
        if abs(new - mach) < 1e-8:   # quadratic: remaining error ~1e-16
            return new, False
        mach = new
    return mach, False


def static_pressure(pt_pa, mach, g):
    """Static pressure [Pa] from total pressure and Mach number."""
    return pt_pa * (1.0 + 0.5 * (g - 1.0) * mach * mach) ** (-g / (g - 1.0))


def static_temperature(tt_k, mach, g):
    """Static temperature [K] from total temperature and Mach number."""
    return tt_k / (1.0 + 0.5 * (g - 1.0) * mach * mach)


def critical_pressure_ratio(g):
    """Total-to-static pressure ratio at M = 1."""
    return (0.5 * (g + 1.0)) ** (g / (g - 1.0))


def mach_from_pressure_ratio(pt_over_ps, g):
    """Mach number of an isentropic expansion from total to static pressure ratio."""
    return math.sqrt(max(0.0, 2.0 / (g - 1.0) * (pt_over_ps ** ((g - 1.0) / g) - 1.0)))
