"""One-dimensional compressible flow relations for a locally perfect gas.

Used where a static state is needed (mixer inlets, nozzle throat). The ratio of specific
heats comes from the real-gas cp of :mod:`.thermo` at the total temperature, which is
accurate to well under 0.1 % in flow and static pressure over these temperature drops.
"""

import math

#: The Mach-number Newton iterations (:func:`mach_from_flow`, :func:`mach_from_impulse`) stop
#: once a step is below MACH_TOL (quadratic: the remaining error is then ~1e-16) and after
#: at most MACH_FLOW_MAX_ITER and MACH_IMPULSE_MAX_ITER steps (the compiled cycle takes them
#: from here).
MACH_TOL = 1e-8
MACH_FLOW_MAX_ITER = 50
MACH_IMPULSE_MAX_ITER = 60
#: Start of :func:`mach_from_impulse`'s Newton: ``min(MACH_IMPULSE_START, 2 / phi)`` (2/phi is
#: the low-Mach asymptote of the impulse function; the cap keeps the start subsonic).
MACH_IMPULSE_START = 0.9


def flow_function(mach, g):
    """Corrected flow per area ``W sqrt(R Tt) / (Pt A sqrt(g))`` at Mach *mach*, gamma *g*.

    Parameters
    ----------
    mach : float
        Mach number.
    g : float
        Ratio of specific heats.
    """
    return mach * (1.0 + 0.5 * (g - 1.0) * mach * mach) ** (-0.5 * (g + 1.0) / (g - 1.0))


def mach_from_flow(q, g):
    """Subsonic Mach number with ``flow_function(M, g) == q``.

    Returns ``(mach, supercritical)``. When *q* exceeds the choked value the stream cannot
    pass the area subsonically; the result is then M = 1 and ``supercritical=True`` so the
    caller can extend its residual continuously instead of failing mid-iteration.

    Parameters
    ----------
    q : float
        Corrected flow per area, as :func:`flow_function` returns it.
    g : float
        Ratio of specific heats.
    """
    q_max = flow_function(1.0, g)
    if q >= q_max:
        return 1.0, True
    mach = q / q_max * 0.5 if q < 0.5 * q_max else 0.5
    gm = 0.5 * (g - 1.0)
    expo = -0.5 * (g + 1.0) / (g - 1.0)
    # Newton, inlined (a closure called per step cost a third of this hot path, run twice
    # in the mixer of every cycle evaluation)
    tol = MACH_TOL
    for _ in range(MACH_FLOW_MAX_ITER):
        m = mach
        base = 1.0 + gm * m * m
        # d/dM [M base^e] = base^(e-1) (base + 2 e gm M^2)
        f, df = m * base ** expo - q, base ** (expo - 1.0) * (base + 2.0 * expo * gm * m * m)
        new = _bounded_subsonic(mach, mach - f / df)
        if abs(new - mach) < tol:   # quadratic: remaining error ~1e-16
            return new, False
        mach = new
    return mach, False


def mach_from_impulse(phi, g):
    """Subsonic M with ``(1 + g M²) / (M sqrt(1 + (g-1)/2 M²)) == phi`` (decreasing in M).

    *phi* is the impulse function ``(ps A + W V) / (W sqrt(R Tt) / sqrt(g))`` of a stream.
    Returns ``(mach, supercritical)``: below the sonic value the result is M = 1 with
    ``supercritical=True``.

    Parameters
    ----------
    phi : float
        Impulse function of the stream.
    g : float
        Ratio of specific heats.
    """
    phi_1 = math.sqrt(2.0 * (g + 1.0))
    if phi <= phi_1:
        return 1.0, True
    gm = 0.5 * (g - 1.0)
    sqrt = math.sqrt
    # Newton, inlined: 9-10 steps from this start, in the mixer of every cycle evaluation
    mach = min(MACH_IMPULSE_START, 1.0 / phi * 2.0)
    tol = MACH_TOL
    for _ in range(MACH_IMPULSE_MAX_ITER):
        m = mach
        b = 1.0 + gm * m * m
        sb = sqrt(b)
        f = (1.0 + g * m * m) / (m * sb)
        df = (2.0 * g * m * m * sb - (1.0 + g * m * m) * (sb + m * m * gm / sb)) / (m * m * b)
        new = _bounded_subsonic(mach, mach - (f - phi) / df)
        if abs(new - mach) < tol:
            return new, False
        mach = new
    return mach, False


def _bounded_subsonic(mach, new):
    """The Newton iterate *new* from *mach*, kept inside (0, 1).

    A step that would leave the subsonic interval is replaced by bisection towards the
    violated bound, so the iterate never reaches the singular M = 0 or the sonic point.

    Parameters
    ----------
    mach : float
        Current iterate in (0, 1).
    new : float
        The Newton iterate from it.
    """
    if new <= 0.0:
        return 0.5 * mach
    if new >= 1.0:
        return 0.5 * (mach + 1.0)
    return new


def static_pressure(pt_pa, mach, g):
    """Static pressure [Pa] from total pressure and Mach number.

    Parameters
    ----------
    pt_pa : float
        Total pressure [Pa].
    mach : float
        Mach number.
    g : float
        Ratio of specific heats.
    """
    return pt_pa * (1.0 + 0.5 * (g - 1.0) * mach * mach) ** (-g / (g - 1.0))


def static_temperature(tt_k, mach, g):
    """Static temperature [K] from total temperature and Mach number.

    Parameters
    ----------
    tt_k : float
        Total temperature [K].
    mach : float
        Mach number.
    g : float
        Ratio of specific heats.
    """
    return tt_k / (1.0 + 0.5 * (g - 1.0) * mach * mach)


def critical_pressure_ratio(g):
    """Total-to-static pressure ratio at M = 1."""
    return (0.5 * (g + 1.0)) ** (g / (g - 1.0))


def mach_from_pressure_ratio(pt_over_ps, g):
    """Mach number of an isentropic expansion from total to static pressure ratio.

    Parameters
    ----------
    pt_over_ps : float
        Total over static pressure (at least 1).
    g : float
        Ratio of specific heats.
    """
    return math.sqrt(max(0.0, 2.0 / (g - 1.0) * (pt_over_ps ** ((g - 1.0) / g) - 1.0)))
