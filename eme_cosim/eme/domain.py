"""The EME domain policy: where a model may be evaluated, in one place for every runtime.

Two rules, used by :meth:`.model.EMEModel.simulate`, the Python FMU slave
(``fmu_src/eme_slave.py``, through the vendored copy of this module) and the native FMU's
generated C (``fmu/native_codegen.py`` writes these numbers into the source):

- **Scheduling variables.** The manifold polynomials are evaluated wherever alpha is
  (extrapolation). Up to :data:`DOMAIN_MARGIN` of each range outside the identified
  ``model.domain`` the model extrapolates with a warning; beyond it the point is refused
  (:meth:`.model.EMEModel.check_domain`).
- **Inputs.** Every input has a *hard* range, outside which the input is refused, and a
  *soft* range, outside which (inside the hard range) the model extrapolates with a warning
  (:func:`input_ranges`). For a scheduling input the soft range is its identified domain and
  the hard range that domain widened by :data:`DOMAIN_MARGIN` of its span on each side; an
  input that is not a scheduling variable has the unit interval of its normalisation (the
  steady data's range) instead of a domain; the soft range is wider by a rounding
  (:data:`DOMAIN_ROUNDING_ULPS`). A value that is not finite is refused, and so is
  a negative value of a physical amount (a model with a physical scaling: fuel flow, nozzle
  area).

Ranges are in the model's input units: physical when the model has a scaling, else the
normalised units the model works in (the paper presets).

Runtime module: numpy and the standard library only (vendored into FMUs; :meth:`InputRange.accepts`
is on their per-step path and uses plain floats).
"""

import math
import sys

import numpy as np

#: Extrapolation allowed beyond the identified alpha domain, as a fraction of each range.
DOMAIN_MARGIN = 0.1
#: Rounding of a physical value, in ulps, that is no extrapolation: data corrected to a
#: flight condition carry ``x k / k``, one rounding of the correction's division off ``x``
#: (an ulp or less). An identified domain end within it of the normalisation's own 0 or 1 is
#: that end (:func:`.identify.identified_domain`), and a soft input range is this much wider
#: (:func:`input_ranges`): a record's fuel flow 1.5905999999999998 kg/s against the steady
#: data's 1.5906 warned in every validation run of a family member.
DOMAIN_ROUNDING_ULPS = 4


class InputRange:
    """What one input may be (the interface of the FMUs' ``InputGuard`` rules).

    Parameters
    ----------
    name : str
        Variable name used in messages (the model's input or the FMU variable).
    unit : str
        Unit for messages.
    hard_low, hard_high : float
        Values outside are refused.
    soft_low, soft_high : float
        Values outside (but inside the hard range) are accepted with a warning.
    physical : bool
        The value is a physical amount that cannot be negative (fuel flow, area).
    """

    soft_label = "identified range"

    def __init__(self, name, unit, hard_low, hard_high, soft_low, soft_high, physical):
        self.name, self.unit = name, unit
        self.hard_low, self.hard_high = float(hard_low), float(hard_high)
        self.soft_low, self.soft_high = float(soft_low), float(soft_high)
        self.physical = bool(physical)
        #: smallest accepted value: the hard low, cut at 0 for a physical amount
        self.accept_low = max(self.hard_low, 0.0) if self.physical else self.hard_low

    def accepts(self, value):
        """True when :meth:`problem` finds nothing (its fast path, no message built).

        Parameters
        ----------
        value : float
        """
        return (isinstance(value, float) and math.isfinite(value)
                and self.accept_low <= value <= self.hard_high)

    def allowed_text(self):
        """``[low, high] unit`` of the hard range, for messages."""
        return f"[{self.hard_low:.6g}, {self.hard_high:.6g}] {self.unit}"

    def problem(self, value):
        """A message if *value* must be refused, else None.

        Parameters
        ----------
        value : float
        """
        if not isinstance(value, float) or not math.isfinite(value):
            return (f"input {self.name} = {value!r} {self.unit} is not finite; expected a "
                    f"finite value in {self.allowed_text()}")
        if self.physical and value < 0.0:
            return (f"input {self.name} = {value!r} {self.unit} is negative; expected a "
                    f"value in {self.allowed_text()}")
        if not self.hard_low <= value <= self.hard_high:
            return (f"input {self.name} = {value!r} {self.unit} is outside the allowed range "
                    f"{self.allowed_text()}")
        return None

    def warning(self, value):
        """A message if *value* is accepted but outside the soft range, else None.

        Parameters
        ----------
        value : float
        """
        if self.soft_low <= value <= self.soft_high:
            return None
        return (f"input {self.name} = {value!r} {self.unit} is outside the {self.soft_label} "
                f"[{self.soft_low:.6g}, {self.soft_high:.6g}] {self.unit}; extrapolating")


def input_ranges(model, names=None, units=None):
    """The hard and soft range of every input of *model*, in its input units.

    Parameters
    ----------
    model : EMEModel
    names : sequence of str, optional
        Names for the messages, in ``model.inputs`` order (default the model's input names;
        the FMU slave passes its variable names).
    units : sequence of str, optional
        Units for the messages (default the model's units, ``(normalised)`` without scaling).

    Returns
    -------
    list of InputRange
        In ``model.inputs`` order.
    """
    physical = model.scaling is not None
    names = list(model.inputs) if names is None else list(names)
    if units is None:
        units = [model.units.get(n, "1") if physical else "(normalised)" for n in model.inputs]
    ranges = []
    for input_name, label, unit in zip(model.inputs, names, units):
        low, high = model.domain[input_name] if input_name in model.alpha else (0.0, 1.0)
        span = high - low
        values = (low - DOMAIN_MARGIN * span, high + DOMAIN_MARGIN * span, low, high)
        if physical:
            values = [float(model.to_phys(input_name, v)) for v in values]
        rounding = DOMAIN_ROUNDING_ULPS * sys.float_info.epsilon * max(abs(values[2]),
                                                                       abs(values[3]))
        values = (values[0], values[1], values[2] - rounding, values[3] + rounding)
        ranges.append(InputRange(label, unit, *values, physical=physical))
    return ranges


def first_refused(ranges, columns):
    """Where the first refused value of an input table is (vectorised :meth:`InputRange.problem`).

    Parameters
    ----------
    ranges : sequence of InputRange
    columns : sequence of numpy.ndarray
        One column of values per range.

    Returns
    -------
    tuple or None
        ``(row, index of the range)`` of the earliest refused value, else None.
    """
    first = None
    for k, (rng, values) in enumerate(zip(ranges, columns)):
        values = np.asarray(values, dtype=float)
        with np.errstate(invalid="ignore"):
            bad = ~((values >= rng.accept_low) & (values <= rng.hard_high))
        rows = np.flatnonzero(bad)
        if rows.size and (first is None or rows[0] < first[0]):
            first = (int(rows[0]), k)
    return first


def outside_soft(ranges, columns):
    """``(row, index of the range)`` of the first value of each input outside its soft
    range (a list, in input order), for the extrapolation warnings.

    Parameters
    ----------
    ranges : sequence of InputRange
    columns : sequence of numpy.ndarray
    """
    found = []
    for k, (rng, values) in enumerate(zip(ranges, columns)):
        values = np.asarray(values, dtype=float)
        rows = np.flatnonzero((values < rng.soft_low) | (values > rng.soft_high))
        if rows.size:
            found.append((int(rows[0]), k))
    return found
