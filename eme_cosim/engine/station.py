"""Flow station: the total state of a gas stream between two components."""


class Station:
    """Total (stagnation) state of a stream, SI units.

    Parameters
    ----------
    w_kg_s : float
        Mass flow [kg/s].
    tt_k : float
        Total temperature [K].
    pt_pa : float
        Total pressure [Pa].
    ht_j_kg : float
        Total specific enthalpy [J/kg] (absolute, see :mod:`.thermo`).
    mix : thermo.Mixture
        Gas composition (fuel-air ratio) and its property coefficients.
    """

    __slots__ = ("W", "Tt", "Pt", "ht", "mix")

    def __init__(self, w_kg_s, tt_k, pt_pa, ht_j_kg, mix):
        self.W = w_kg_s
        self.Tt = tt_k
        self.Pt = pt_pa
        self.ht = ht_j_kg
        self.mix = mix

    @property
    def far(self):
        """Fuel-air ratio [kg fuel / kg air]."""
        return self.mix.far

    def as_dict(self):
        """``{"W": kg/s, "Tt": K, "Pt": Pa, "ht": J/kg, "FAR": 1}``."""
        return {"W": self.W, "Tt": self.Tt, "Pt": self.Pt, "ht": self.ht, "FAR": self.mix.far}

    def __repr__(self):
        return (f"Station(W={self.W:.6g} kg/s, Tt={self.Tt:.6g} K, Pt={self.Pt:.6g} Pa, "
                f"FAR={self.mix.far:.5g})")
