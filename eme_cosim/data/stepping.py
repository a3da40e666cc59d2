"""The sub-stepping rule: how an interval is split into equal internal steps.

An interval ``h`` (a communication step, a row interval of a simulated table) is covered by
``n = max(1, ceil(h / dt_max - SUBSTEP_SLACK))`` equal steps of ``h / n``, so no step exceeds
``dt_max``. The slack of 1e-9 (relative to ``dt_max``) keeps an interval of exactly ``dt_max``
(or one that rounding puts a few ulps above it, e.g. 0.1 / 10 x 10) one step instead of two.

One copy, here in the data layer, because everything that integrates takes it: the EME model
(:meth:`eme_cosim.eme.model.EMEModel.simulate`, vectorised over the rows), the corrected
models and envelope families (:func:`eme_cosim.eme.corrected.simulate_corrected`), the NCL
transient (:mod:`eme_cosim.engine.transient`) and the Python FMU slaves (through the vendored
``data/`` and ``fmu_runtime.substeps``). ``data/`` is vendored into every FMU; this module
needs numpy and the standard library only.
"""

import math

import numpy as np

#: Slack subtracted from ``h / dt_max`` before rounding up (see module docstring).
SUBSTEP_SLACK = 1e-9


def substeps(interval, dt_max):
    """Number and size of the equal sub-steps covering *interval* (scalar form).

    Parameters
    ----------
    interval : float
        The interval to cover (> 0), in the unit of *dt_max*.
    dt_max : float
        Largest sub-step (> 0).

    Returns
    -------
    tuple
        ``(n, interval / n)``, ``n`` an int >= 1.
    """
    n = max(1, int(math.ceil(interval / dt_max - SUBSTEP_SLACK)))
    return n, interval / n


def substep_counts(intervals, dt_max):
    """Sub-step count of every interval (vectorised form of :func:`substeps`).

    Parameters
    ----------
    intervals : numpy.ndarray
        Intervals (> 0).
    dt_max : float or numpy.ndarray
        Largest sub-step.

    Returns
    -------
    numpy.ndarray
        Float counts >= 1 (float, so an enormous count does not overflow an integer; callers
        compare the total with their limit before converting).
    """
    return np.maximum(1.0, np.ceil(np.asarray(intervals) / dt_max - SUBSTEP_SLACK))
