"""Duct: adiabatic total-pressure loss (bypass duct, inter-compressor duct, jet pipe)."""

from ..station import Station
from ..watched import Watched


class Duct(Watched):
    """Adiabatic duct with fixed relative total-pressure loss.

    Parameters
    ----------
    dp_qp : float
        Relative total-pressure loss (Pt_in - Pt_out) / Pt_in.
    """

    def __init__(self, dp_qp=0.0):
        if not 0.0 <= dp_qp < 1.0:
            raise ValueError(f"dp_qp is {dp_qp!r}; expected 0 <= dp_qp < 1")
        self.dp_qp = float(dp_qp)

    def run(self, st):
        """Outlet station (same W, Tt, ht, composition; Pt reduced)."""
        return Station(st.W, st.Tt, st.Pt * (1.0 - self.dp_qp), st.ht, st.mix)
