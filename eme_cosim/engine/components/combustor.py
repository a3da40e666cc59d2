"""Combustor: fuel addition with an absolute-enthalpy energy balance and a pressure loss.

Energy balance (absolute enthalpies, :mod:`..thermo`)::

    (W3 + Wf) h4 = W3 h3 + Wf h_fuel - (1 - eta_b) Wf LHV

so heat release follows from the species' enthalpies of formation; the combustion
efficiency eta_b removes the unburnt share of the lower heating value (LHV at 298.15 K).
"""

from .. import thermo
from ...errors import ConvergenceError, OutOfDomainError
from ..station import Station
from ..watched import Watched

#: Newton on the fuel flow that gives a combustor exit temperature: start at this fuel-air
#: ratio, relative finite-difference step, stop when the step is below FUEL_TOL_KG_S.
FUEL_START_FAR = 0.025
FUEL_FD_REL = 1e-4
FUEL_TOL_KG_S = 1e-12
FUEL_MAX_ITER = 50
#: Start of the exit-temperature Newton (:func:`..thermo.t_from_h`): the inlet temperature plus
#: this rise per unit fuel-air ratio [K] (about LHV / cp of the products).
TT_START_RISE_K_PER_FAR = 4.0e4


class Combustor(Watched):
    """Burner.

    Parameters
    ----------
    fuel : thermo.Fuel
    dp_qp : float
        Relative total-pressure loss.
    efficiency : float
        Combustion efficiency eta_b.
    """

    def __init__(self, fuel, dp_qp, efficiency=1.0):
        self.fuel = fuel
        self.dp_qp = float(dp_qp)
        self.efficiency = float(efficiency)
        t_ref = 298.15
        far = 0.01
        mx = thermo.mixture(far, fuel)
        #: Lower heating value at 298.15 K [J/kg] implied by the species data.
        self.lhv_j_kg = (thermo.enthalpy(t_ref, thermo.AIR) + far * fuel.h_j_kg
                         - (1.0 + far) * thermo.enthalpy(t_ref, mx)) / far

    def fuel_for_t4(self, st_in, t4_k):
        """Fuel flow [kg/s] that gives exit total temperature *t4_k* for inlet *st_in*.

        Newton with a finite-difference slope (the exit temperature is monotonic in fuel
        flow); converged when the step is below :data:`FUEL_TOL_KG_S`.

        Parameters
        ----------
        st_in : Station
            Combustor inlet (air).
        t4_k : float
            Target exit total temperature [K].

        Returns
        -------
        float

        Raises
        ------
        ConvergenceError
            If no fuel flow within :data:`FUEL_MAX_ITER` steps gives *t4_k* (never returns
            an unconverged value).
        """
        w_f = st_in.W * FUEL_START_FAR
        step = float("nan")
        for it in range(1, FUEL_MAX_ITER + 1):
            try:
                t = self.run(st_in, w_f).Tt
                t2 = self.run(st_in, w_f * (1.0 + FUEL_FD_REL)).Tt
                step = (t4_k - t) / ((t2 - t) / (w_f * FUEL_FD_REL))
            except (ValueError, OverflowError, ZeroDivisionError) as exc:
                raise ConvergenceError(f"no fuel flow gives T_t4 = {t4_k!r} K: the combustor "
                                       f"cannot be evaluated at W_f={w_f!r} kg/s ({exc})",
                                       inputs={"T_t4": t4_k}, iterations=it,
                                       unknowns=[w_f]) from None
            w_f += step
            if abs(step) < FUEL_TOL_KG_S:
                return w_f
        raise ConvergenceError(f"no fuel flow gives T_t4 = {t4_k!r} K: last step {step!r} kg/s "
                               f"after {FUEL_MAX_ITER} iterations; expected |step| < "
                               f"{FUEL_TOL_KG_S:g} kg/s", inputs={"T_t4": t4_k},
                               iterations=FUEL_MAX_ITER, unknowns=[w_f])

    def run(self, st_in, w_fuel_kg_s):
        """Outlet station for fuel flow *w_fuel_kg_s* [kg/s] (inlet must be unburnt air).

        Parameters
        ----------
        st_in : Station
            Inlet station (compressor exit, unburnt air).
        w_fuel_kg_s : float
            Fuel flow [kg/s].
        """
        if st_in.mix.far != 0.0:
            raise OutOfDomainError(f"combustor inlet fuel-air ratio is {st_in.mix.far!r}; "
                                   f"expected 0 (air)")
        far = w_fuel_kg_s / st_in.W
        mix = thermo.mixture(far, self.fuel)
        w_out = st_in.W + w_fuel_kg_s
        h_out = (st_in.W * st_in.ht + w_fuel_kg_s * self.fuel.h_j_kg
                 - (1.0 - self.efficiency) * w_fuel_kg_s * self.lhv_j_kg) / w_out
        tt_out = thermo.t_from_h(h_out, mix, st_in.Tt + far * TT_START_RISE_K_PER_FAR)
        return Station(w_out, tt_out, st_in.Pt * (1.0 - self.dp_qp), h_out, mix)
