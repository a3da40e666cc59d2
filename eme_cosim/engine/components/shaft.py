"""Shaft (spool): power balance and rotor dynamics.

The rotor accelerates with the net power: ``J omega d(omega)/dt = P_turb eta_mech - P_comp``,
so with n in rpm (omega = 2 pi n / 60)::

    dn/dt = (P_turb * eta_mech - P_comp) / (J * omega) * 60 / (2 pi)
"""

from ...data.conversions import RPM_RAD_S as _RPM_TO_RAD_S
from ..watched import Watched


class Shaft(Watched):
    """A spool connecting turbine(s) and compressor(s).

    Parameters
    ----------
    inertia_kg_m2 : float
        Polar moment of inertia of the whole spool [kg m²].
    eta_mech : float
        Mechanical efficiency applied to the turbine power (bearings, accessories).
    n_design_rpm : float
        Design mechanical speed [rpm] (normalises the speed unknowns).
    """

    def __init__(self, inertia_kg_m2, eta_mech, n_design_rpm):
        self.inertia = float(inertia_kg_m2)
        self.eta_mech = float(eta_mech)
        self.n_design = float(n_design_rpm)

    def net_power(self, p_turbine_w, p_compressor_w):
        """Net power into the rotor [W].

        Parameters
        ----------
        p_turbine_w : float
            Power the turbine delivers [W] (before the mechanical efficiency).
        p_compressor_w : float
            Power the compressor absorbs [W].
        """
        return p_turbine_w * self.eta_mech - p_compressor_w

    def speed_derivative(self, n_rpm, p_turbine_w, p_compressor_w):
        """dn/dt [rpm/s] from the power imbalance at speed *n_rpm*.

        Parameters
        ----------
        n_rpm : float
            Spool speed [rpm].
        p_turbine_w : float
            Power the turbine delivers [W] (before the mechanical efficiency).
        p_compressor_w : float
            Power the compressor absorbs [W].
        """
        omega = n_rpm * _RPM_TO_RAD_S
        return self.net_power(p_turbine_w, p_compressor_w) / (self.inertia * omega) / _RPM_TO_RAD_S

    def speed_derivative_net(self, n_rpm, net_power_w):
        """dn/dt [rpm/s] from the net power [W] (turbine x eta_mech - compressor).

        Parameters
        ----------
        n_rpm : float
            Spool speed [rpm].
        net_power_w : float
            Net power into the rotor [W].
        """
        return net_power_w / (self.inertia * n_rpm * _RPM_TO_RAD_S) / _RPM_TO_RAD_S
