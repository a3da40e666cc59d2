"""Combustor: fuel addition with an absolute-enthalpy energy balance and a pressure loss.

Energy balance (absolute enthalpies, :mod:`..thermo`)::

    (W3 + Wf) h4 = W3 h3 + Wf h_fuel - (1 - eta_b) Wf LHV

so heat release follows from the species' enthalpies of formation; the combustion
efficiency eta_b removes the unburnt share of the lower heating value (LHV at 298.15 K).
"""

from .. import thermo
from ...errors import OutOfDomainError
from ..station import Station


class Combustor:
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

    def run(self, st_in, w_fuel_kg_s):
        """Outlet station for fuel flow *w_fuel_kg_s* [kg/s] (inlet must be unburnt air)."""
        if st_in.mix.far != 0.0:
            raise OutOfDomainError(f"combustor inlet fuel-air ratio is {st_in.mix.far!r}; "
                                   f"expected 0 (air)")
        far = w_fuel_kg_s / st_in.W
        mix = thermo.mixture(far, self.fuel)
        w_out = st_in.W + w_fuel_kg_s
        h_out = (st_in.W * st_in.ht + w_fuel_kg_s * self.fuel.h_j_kg
                 - (1.0 - self.efficiency) * w_fuel_kg_s * self.lhv_j_kg) / w_out
        tt_out = thermo.t_from_h(h_out, mix, st_in.Tt + far * 4.0e4)
        return Station(w_out, tt_out, st_in.Pt * (1.0 - self.dp_qp), h_out, mix)
