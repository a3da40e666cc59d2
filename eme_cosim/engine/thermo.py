"""Gas properties of air and of lean Jet-A/JP combustion products, varying with T and FAR.

Source of the species data: NASA 9-coefficient polynomials of McBride, Zehe & Gordon,
"NASA Glenn Coefficients for Calculating Thermodynamic Properties of Individual Species",
NASA/TP-2002-211556 (the CEA ``thermo.inp`` data base), for N2, O2, Ar, CO2 and H2O, in the
200-1000 K and 1000-6000 K ranges, as shipped in om-pycycle 4.4.0
(``pycycle/thermo/cea/thermo_data/janaf.py``, Apache-2.0). Enthalpies are absolute
(they include the enthalpy of formation at 298.15 K), so the combustor energy balance needs
no heating value: the fuel's enthalpy of formation is part of the :class:`Fuel`.

Dry air is the composition pyCycle uses (``CEA_AIR_COMPOSITION``, element moles per gram:
N 5.39157698e-2, O 1.44860137e-2, Ar 3.23319235e-4, C 1.10132233e-5), i.e. mole fractions
N2 0.78084, O2 0.20948 (less the O in CO2), Ar 0.00934, CO2 0.00032.

Combustion is complete and lean (no dissociation, negligible below ~2000 K at these
pressures): per kg of fuel CH_y the mixture gains CO2 and H2O and loses O2. Because the
product composition per kg of air is linear in the fuel-air ratio f, every mixture property
per kg of mixture is ``(X_air(T) + f X_delta(T)) / (1 + f)`` with precomputed polynomial
coefficients for air and for the change per kg of fuel; see :func:`mixture`.

Everything is scalar ``math`` code on tuples: this module sits in the engine's inner loop.
"""

import math

from ..data.summation import total
from ..errors import OutOfDomainError

#: Universal gas constant [J/(mol K)] (CODATA 2018).
R_UNIVERSAL = 8.314462618

#: Molar masses [kg/mol] (as in the CEA data base).
MOLAR_MASS = {"N2": 28.01348e-3, "O2": 31.9988e-3, "Ar": 39.948e-3, "CO2": 44.0095e-3,
              "H2O": 18.01528e-3, "C": 12.0107e-3, "H": 1.00794e-3}

#: NASA 9-coefficient sets (a1..a7, b1, b2) for 200-1000 K and 1000-6000 K,
#: McBride et al. NASA/TP-2002-211556, copied from om-pycycle 4.4.0 janaf.py.
NASA9 = {
    "N2": ((22103.71497, -381.846182, 6.08273836, -0.00853091441, 1.384646189e-05,
            -9.62579362e-09, 2.519705809e-12, 710.846086, -10.76003316),
           (587712.406, -2239.249073, 6.06694922, -0.00061396855, 1.491806679e-07,
            -1.923105485e-11, 1.061954386e-15, 12832.10415, -15.86639599)),
    "O2": ((-34255.6342, 484.700097, 1.119010961, 0.00429388924, -6.83630052e-07,
            -2.0233727e-09, 1.039040018e-12, -3391.45487, 18.4969947),
           (-1037939.022, 2344.830282, 1.819732036, 0.001267847582, -2.188067988e-07,
            2.053719572e-11, -8.19346705e-16, -16890.10929, 17.38716506)),
    "Ar": ((0.0, 0.0, 2.5, 0.0, 0.0, 0.0, 0.0, -745.375, 4.37967491),
           (20.10538475, -0.0599266107, 2.500069401, -3.99214116e-08, 1.20527214e-11,
            -1.819015576e-15, 1.078576636e-19, -744.993961, 4.37918011)),
    "CO2": ((49436.5054, -626.411601, 5.30172524, 0.002503813816, -2.127308728e-07,
             -7.68998878e-10, 2.849677801e-13, -45281.9846, -7.04827944),
            (117696.2419, -1788.791477, 8.29152319, -9.22315678e-05, 4.86367688e-09,
             -1.891053312e-12, 6.33003659e-16, -39083.5059, -26.52669281)),
    "H2O": ((-39479.6083, 575.573102, 0.931782653, 0.00722271286, -7.34255737e-06,
             4.95504349e-09, -1.336933246e-12, -33039.7431, 17.24205775),
            (1034972.096, -2412.698562, 4.64611078, 0.002291998307, -6.83683048e-07,
             9.42646893e-11, -4.82238053e-15, -13842.86509, -7.97814851)),
}

T_SWITCH_K = 1000.0
T_MIN_K = 200.0
T_MAX_K = 3000.0

#: Newton iterations of :func:`t_from_h` and :func:`t_isentropic`: converged once a
#: correction is below THERMO_TOL_K (quadratic convergence: the remaining error is then
#: < 1e-11 K), given up after THERMO_MAX_ITER (the compiled cycle takes both from here).
THERMO_TOL_K = 1e-6
THERMO_MAX_ITER = 30

#: Element moles per kg of dry air (pyCycle CEA_AIR_COMPOSITION, per gram x 1000).
_AIR_ELEMENTS_MOL_KG = {"N": 53.9157698, "O": 14.4860137, "Ar": 0.323319235, "C": 0.0110132233}


def _air_species_mol_kg():
    el = _AIR_ELEMENTS_MOL_KG
    return {"N2": el["N"] / 2.0, "Ar": el["Ar"], "CO2": el["C"],
            "O2": (el["O"] - 2.0 * el["C"]) / 2.0}


class Fuel:
    """A hydrocarbon fuel CH_y burnt completely and lean.

    Parameters
    ----------
    name : str
        Label.
    h_to_c : float
        Hydrogen to carbon atom ratio y.
    h_formation_j_kg : float
        Absolute enthalpy of the fuel as supplied [J/kg] (its enthalpy of formation at
        298.15 K, plus sensible/latent terms if any).
    """

    def __init__(self, name, h_to_c, h_formation_j_kg):
        self.name = name
        self.h_to_c = float(h_to_c)
        self.h_j_kg = float(h_formation_j_kg)
        mol_c = 1.0 / (MOLAR_MASS["C"] + self.h_to_c * MOLAR_MASS["H"])   # mol C per kg fuel
        #: Species change [mol] per kg of fuel burnt.
        self.delta_mol_kg = {"CO2": mol_c, "H2O": 0.5 * self.h_to_c * mol_c,
                             "O2": -(1.0 + 0.25 * self.h_to_c) * mol_c}
        air = _air_species_mol_kg()
        #: Stoichiometric fuel-air ratio [kg fuel / kg air].
        self.far_stoich = air["O2"] / -self.delta_mol_kg["O2"]

    def __repr__(self):
        return f"Fuel({self.name!r}, H/C={self.h_to_c}, h={self.h_j_kg:.6g} J/kg)"


#: Jet-A as C12H23 (H/C 1.9167), liquid, enthalpy of formation -303.403 kJ/mol at 298.15 K
#: (CEA thermo.inp "Jet-A(L)", McBride et al. 2002); M = 167.31 g/mol -> -1.8134 MJ/kg.
#: Implied lower heating value at 298.15 K: 43.2 MJ/kg (see tests).
JET_A = Fuel("Jet-A(L) C12H23", 23.0 / 12.0,
             -303403.0 / (12 * MOLAR_MASS["C"] + 23 * MOLAR_MASS["H"]))

#: pyCycle's JP-7 (janaf.py: C 2.00, H 4.0044 per unit; reactant enthalpy 0 Btu/lbm, i.e.
#: the elements' reference state) -- used to reproduce pyCycle's turbojet benchmark.
JP7_PYCYCLE = Fuel("JP-7 (pyCycle convention)", 4.0044 / 2.0, 0.0)


def _combine(species_mol_kg):
    """Sum of n_i * R * coefficients_i for both ranges: J/(kg K) scaled coefficients."""
    ranges = []
    for r in range(2):
        coeffs = [0.0] * 9
        for name, n in species_mol_kg.items():
            a = NASA9[name][r]
            for k in range(9):
                coeffs[k] += n * R_UNIVERSAL * a[k]
        ranges.append(tuple(coeffs))
    gas_const = total(species_mol_kg.values()) * R_UNIVERSAL
    return ranges[0], ranges[1], gas_const


AIR_LOW, AIR_HIGH, AIR_R = _combine(_air_species_mol_kg())


class Mixture:
    """Coefficients of one air/combustion-product mixture, per kg of mixture.

    Parameters
    ----------
    far : float
        Fuel-air ratio [kg/kg].
    low, high : tuple of float
        NASA-9 coefficients times R_specific for 200-1000 K and 1000-6000 K.
    gas_const : float
        Specific gas constant [J/(kg K)], stored as ``R``.

    Attributes
    ----------
    far : float
        Fuel-air ratio [kg/kg].
    low, high : tuple of float
        NASA-9 coefficients times R_specific for 200-1000 K and 1000-6000 K.
    R : float
        Specific gas constant [J/(kg K)].
    """

    __slots__ = ("far", "low", "high", "R")

    def __init__(self, far, low, high, gas_const):
        self.far = far
        self.low = low
        self.high = high
        self.R = gas_const


_DELTA_CACHE = {}


def _delta(fuel):
    # keyed by the Fuel object itself (identity hash; the key keeps it alive, so no id reuse)
    if fuel not in _DELTA_CACHE:
        _DELTA_CACHE[fuel] = _combine(fuel.delta_mol_kg)
    return _DELTA_CACHE[fuel]


AIR = Mixture(0.0, AIR_LOW, AIR_HIGH, AIR_R)

# Recently built mixtures by (far, fuel): the converged match is re-evaluated for outputs and
# the linearisation revisits the same points, so repeats are common.
_MIX_CACHE = {}


def mixture(far, fuel=JET_A):
    """The :class:`Mixture` of dry air with the products of burning *far* kg fuel per kg air.

    Parameters
    ----------
    far : float
        Fuel-air ratio [kg/kg], 0 <= far < stoichiometric.
    fuel : Fuel
    """
    if far == 0.0:
        return AIR
    if not (0.0 < far < fuel.far_stoich):
        raise OutOfDomainError(f"fuel-air ratio is {far!r}; expected 0..{fuel.far_stoich:.4f} "
                               f"(lean combustion of {fuel.name})")
    key = (far, fuel)
    hit = _MIX_CACHE.get(key)
    if hit is not None:
        return hit
    dlow, dhigh, dR = _delta(fuel)
    inv = 1.0 / (1.0 + far)
    # list comprehensions, not generators: this runs twice per cycle evaluation
    low = tuple([(a + far * d) * inv for a, d in zip(AIR_LOW, dlow)])
    high = tuple([(a + far * d) * inv for a, d in zip(AIR_HIGH, dhigh)])
    mix = Mixture(far, low, high, (AIR_R + far * dR) * inv)
    if len(_MIX_CACHE) > 64:
        _MIX_CACHE.clear()
    _MIX_CACHE[key] = mix
    return mix


def cp(t_k, mix):
    """Specific heat at constant pressure [J/(kg K)] at *t_k* [K].

    Parameters
    ----------
    t_k : float
        Static or total temperature [K].
    mix : Mixture
        The gas (fuel-air ratio and NASA-9 coefficients).
    """
    a = mix.low if t_k < T_SWITCH_K else mix.high
    ti = 1.0 / t_k
    return (a[0] * ti + a[1]) * ti + a[2] + t_k * (a[3] + t_k * (a[4] + t_k * (a[5] + t_k * a[6])))


def enthalpy(t_k, mix):
    """Absolute specific enthalpy [J/kg] at *t_k* [K] (formation enthalpy included).

    Parameters
    ----------
    t_k : float
        Static or total temperature [K].
    mix : Mixture
        The gas (fuel-air ratio and NASA-9 coefficients).
    """
    a = mix.low if t_k < T_SWITCH_K else mix.high
    ti = 1.0 / t_k
    return (-a[0] * ti + a[1] * math.log(t_k) + a[7]
            + t_k * (a[2] + t_k * (a[3] / 2.0 + t_k * (a[4] / 3.0 + t_k * (a[5] / 4.0
                                                                         + t_k * a[6] / 5.0)))))


def entropy0(t_k, mix):
    """Standard-state specific entropy s°(T) [J/(kg K)] at 1 bar (pressure term excluded).

    Parameters
    ----------
    t_k : float
        Static or total temperature [K].
    mix : Mixture
        The gas (fuel-air ratio and NASA-9 coefficients).
    """
    a = mix.low if t_k < T_SWITCH_K else mix.high
    ti = 1.0 / t_k
    return (-0.5 * a[0] * ti * ti - a[1] * ti + a[2] * math.log(t_k) + a[8]
            + t_k * (a[3] + t_k * (a[4] / 2.0 + t_k * (a[5] / 3.0 + t_k * a[6] / 4.0))))


def h_cp(t_k, mix):
    """``(enthalpy [J/kg], cp [J/(kg K)])`` at *t_k* [K], sharing the work.

    Parameters
    ----------
    t_k : float
        Static or total temperature [K].
    mix : Mixture
        The gas (fuel-air ratio and NASA-9 coefficients).
    """
    a = mix.low if t_k < T_SWITCH_K else mix.high
    ti = 1.0 / t_k
    h = (-a[0] * ti + a[1] * math.log(t_k) + a[7]
         + t_k * (a[2] + t_k * (a[3] / 2.0 + t_k * (a[4] / 3.0 + t_k * (a[5] / 4.0
                                                                      + t_k * a[6] / 5.0)))))
    c = (a[0] * ti + a[1]) * ti + a[2] + t_k * (a[3] + t_k * (a[4] + t_k * (a[5] + t_k * a[6])))
    return h, c


def gamma(t_k, mix):
    """Ratio of specific heats at *t_k* [K].

    Parameters
    ----------
    t_k : float
        Static or total temperature [K].
    mix : Mixture
        The gas (fuel-air ratio and NASA-9 coefficients).
    """
    c = cp(t_k, mix)
    return c / (c - mix.R)


def _check_t(t_k, what):
    if not (T_MIN_K <= t_k <= T_MAX_K):
        raise OutOfDomainError(f"{what}: temperature {t_k!r} K; expected {T_MIN_K}-{T_MAX_K} K "
                               f"(range of the NASA polynomials used)")


def t_from_h(h_j_kg, mix, t_guess_k=1000.0):
    """Temperature [K] with ``enthalpy(T) == h_j_kg`` (Newton, to < 1e-10 K).

    Parameters
    ----------
    h_j_kg : float
        Absolute specific enthalpy [J/kg].
    mix : Mixture
        The gas (fuel-air ratio and NASA-9 coefficients).
    t_guess_k : float, optional
        Start of the Newton iteration [K].

    Raises
    ------
    OutOfDomainError
        If the temperature falls outside 200-3000 K.
    """
    # h_cp inlined (same operations in the same order): the inner loop of every component
    low, high = mix.low, mix.high
    log = math.log
    tol, ntol = THERMO_TOL_K, -THERMO_TOL_K
    t = t_guess_k
    for _ in range(THERMO_MAX_ITER):
        a0, a1, a2, a3, a4, a5, a6, a7, _ = low if t < T_SWITCH_K else high
        ti = 1.0 / t
        h = (-a0 * ti + a1 * log(t) + a7
             + t * (a2 + t * (a3 / 2.0 + t * (a4 / 3.0 + t * (a5 / 4.0 + t * a6 / 5.0)))))
        c = (a0 * ti + a1) * ti + a2 + t * (a3 + t * (a4 + t * (a5 + t * a6)))
        dt = (h_j_kg - h) / c
        t += dt
        if t < T_MIN_K or t > T_MAX_K:
            _check_t(t, "t_from_h")
        if ntol < dt < tol:     # quadratic convergence: remaining error < 1e-11 K
            return t
    raise OutOfDomainError(f"t_from_h: no temperature for h = {h_j_kg!r} J/kg")


def s_cp(t_k, mix):
    """``(s°(T) [J/(kg K)], cp [J/(kg K)])`` at *t_k* [K], sharing the work.

    Parameters
    ----------
    t_k : float
        Static or total temperature [K].
    mix : Mixture
        The gas (fuel-air ratio and NASA-9 coefficients).
    """
    a = mix.low if t_k < T_SWITCH_K else mix.high
    ti = 1.0 / t_k
    s = (-0.5 * a[0] * ti * ti - a[1] * ti + a[2] * math.log(t_k) + a[8]
         + t_k * (a[3] + t_k * (a[4] / 2.0 + t_k * (a[5] / 3.0 + t_k * a[6] / 4.0))))
    c = (a[0] * ti + a[1]) * ti + a[2] + t_k * (a[3] + t_k * (a[4] + t_k * (a[5] + t_k * a[6])))
    return s, c


def t_isentropic(t1_k, pressure_ratio, mix, t_guess_k=None):
    """Temperature [K] after an isentropic change by *pressure_ratio* (p2/p1) from *t1_k*.

    Solves ``s°(T2) = s°(T1) + R ln(p2/p1)`` by Newton (ds/dT = cp/T). Newton converges
    quadratically, so stopping once a correction is below 1e-6 K leaves an error < 1e-11 K.

    Parameters
    ----------
    t1_k : float
        Temperature before the change [K].
    pressure_ratio : float
        p2/p1 (above 1 for a compression).
    mix : Mixture
        The gas (fuel-air ratio and NASA-9 coefficients).
    t_guess_k : float, optional
        Start of the Newton iteration [K]; by default the perfect-gas value with gamma at *t1_k*.
    """
    # s_cp inlined (same operations in the same order): the inner loop of every component
    low, high = mix.low, mix.high
    log = math.log
    a0, a1, a2, a3, a4, a5, a6, _, a8 = low if t1_k < T_SWITCH_K else high
    ti = 1.0 / t1_k
    s1 = (-0.5 * a0 * ti * ti - a1 * ti + a2 * log(t1_k) + a8
          + t1_k * (a3 + t1_k * (a4 / 2.0 + t1_k * (a5 / 3.0 + t1_k * a6 / 4.0))))
    c1 = (a0 * ti + a1) * ti + a2 + t1_k * (a3 + t1_k * (a4 + t1_k * (a5 + t1_k * a6)))
    target = s1 + mix.R * log(pressure_ratio)
    if t_guess_k is None:
        # perfect-gas first guess with gamma at the inlet temperature
        g = c1 / (c1 - mix.R)
        t = t1_k * pressure_ratio ** ((g - 1.0) / g)
    else:
        t = t_guess_k
    tol, ntol = THERMO_TOL_K, -THERMO_TOL_K
    for _ in range(THERMO_MAX_ITER):
        a0, a1, a2, a3, a4, a5, a6, _, a8 = low if t < T_SWITCH_K else high
        ti = 1.0 / t
        s = (-0.5 * a0 * ti * ti - a1 * ti + a2 * log(t) + a8
             + t * (a3 + t * (a4 / 2.0 + t * (a5 / 3.0 + t * a6 / 4.0))))
        c = (a0 * ti + a1) * ti + a2 + t * (a3 + t * (a4 + t * (a5 + t * a6)))
        dt = (target - s) * t / c
        t += dt
        if t < T_MIN_K or t > T_MAX_K:
            _check_t(t, "t_isentropic")
        if ntol < dt < tol:
            return t
    raise OutOfDomainError(f"t_isentropic: no solution from {t1_k!r} K, PR {pressure_ratio!r}")
