"""The named closed-loop scenarios (``eme-cosim control scenarios`` lists them).

A scenario gives the power lever ``PLA(t)`` and the EPR set-point offset ``EPR_offset(t)``
(physical EPR, added to the schedule's EPR_ref), its duration, the start of the move the
metrics are measured from, and the output that move is aimed at.
"""

import numpy as np

from ..errors import InputDataError


def _ramp(t, t0, duration, a, b):
    if duration <= 0:
        return np.where(t < t0, a, b)
    return a + (b - a) * np.clip((t - t0) / duration, 0.0, 1.0)


#: name -> (description, duration [s], move start [s], aimed output, PLA(t), EPR_offset(t));
#: the metrics window ends at :data:`WINDOW_END` (default: the end of the run).
SCENARIOS = {
    "burst": ("PLA 0.2 -> 0.9 in 1 s at t = 2 s, hold (TTECTrA's burst)", 10.0, 2.0, "n_LC",
              lambda t: _ramp(t, 2.0, 1.0, 0.2, 0.9), lambda t: 0.0 * t),
    "chop": ("PLA 0.9 -> 0.2 in 1 s at t = 2 s, hold", 10.0, 2.0, "n_LC",
             lambda t: _ramp(t, 2.0, 1.0, 0.9, 0.2), lambda t: 0.0 * t),
    "steps": ("PLA 0.2 -> 0.25 (t = 2 s) -> 0.5 (t = 7 s) -> 0.55 (t = 12 s): small and "
              "large steps; metrics on the first", 17.0, 2.0, "n_LC",
              lambda t: np.piecewise(
                  t, [t < 2, (t >= 2) & (t < 7), (t >= 7) & (t < 12), t >= 12], [0.2, 0.25, 0.5, 0.55]),
              lambda t: 0.0 * t),
    "epr-step": ("EPR set point +0.05 at t = 2 s at constant PLA 0.5 (the decoupling test)",
                 10.0, 2.0, "EPR", lambda t: 0.5 + 0.0 * t,
                 lambda t: np.where(t < 2.0, 0.0, 0.05)),
    "step-low": ("PLA 0.0 -> 0.05 as a step at t = 2 s: a small step at the bottom of the "
                 "operating line (idle)", 6.0, 2.0, "n_LC",
                 lambda t: _ramp(t, 2.0, 0.0, 0.0, 0.05), lambda t: 0.0 * t),
    "step-high": ("PLA 0.95 -> 1.0 as a step at t = 2 s: a small step at the top of the "
                  "operating line", 6.0, 2.0, "n_LC",
                  lambda t: _ramp(t, 2.0, 0.0, 0.95, 1.0), lambda t: 0.0 * t),
    "limit": ("PLA 0.2 -> 1.0 as a step at t = 2 s: would overshoot T_t4 without its limit "
              "loop", 10.0, 2.0, "n_LC", lambda t: _ramp(t, 2.0, 0.0, 0.2, 1.0),
              lambda t: 0.0 * t),
}

WINDOW_END = {"steps": 7.0}


class Scenario:
    """One named scenario.

    Parameters
    ----------
    name : str
        A key of :data:`SCENARIOS`.
    """

    def __init__(self, name):
        if name not in SCENARIOS:
            raise InputDataError(f"scenario is {name!r}; expected one of "
                                 f"{', '.join(SCENARIOS)}")
        (self.description, self.duration_s, self.move_s, self.output, self._pla,
         self._offset) = SCENARIOS[name]
        self.name = name
        self.window_end_s = WINDOW_END.get(name, self.duration_s)

    def pla(self, t):
        """PLA at time(s) *t*.

        Parameters
        ----------
        t : float or array_like
        """
        return np.asarray(self._pla(np.asarray(t, dtype=float)), dtype=float)

    def epr_offset(self, t):
        """EPR set-point offset at time(s) *t*.

        Parameters
        ----------
        t : float or array_like
        """
        return np.asarray(self._offset(np.asarray(t, dtype=float)), dtype=float)
