"""Normalisation of engine variables to 0..1, as in the paper (Section 3.1).

Inputs map the paper's ranges to 0..1; outputs map the min..max of the steady grid to 0..1.
A :class:`Normalisation` holds ``name -> (low, high)`` in physical units and converts both
ways. This module depends on numpy only: it is vendored into FMU resources.
"""

import math

import numpy as np

from ..errors import ModelFileError
from .names import name_problem, shown

#: The paper's input rectangle (Section 3.1): fuel flow [kg/s] and nozzle throat area [m²].
PAPER_INPUT_RANGES = {"W_f": (1.5906, 2.4060), "A_n": (0.2577, 0.3144)}


class Normalisation:
    """Affine maps ``x_norm = (x - low) / (high - low)`` for named variables.

    Parameters
    ----------
    ranges : mapping of str to (float, float)
        ``name -> (low, high)`` in physical units, ``high > low``, both finite.
    """

    def __init__(self, ranges):
        self.ranges = {}
        for name, pair in ranges.items():
            label = name if name_problem(name) is None else shown(name)
            # numbers only: float() would also take "1e3" strings, booleans and numpy arrays
            if not (isinstance(pair, (list, tuple)) and len(pair) == 2
                    and all(isinstance(v, (int, float, np.floating, np.integer))
                            and not isinstance(v, (bool, np.bool_)) for v in pair)):
                raise ModelFileError(f"scaling range of {label} is {shown(pair)}; "
                                     f"expected [low, high] numbers")
            low, high = float(pair[0]), float(pair[1])
            if not (math.isfinite(low) and math.isfinite(high) and high > low
                    and math.isfinite(high - low)):
                raise ModelFileError(f"scaling range of {label} is [{low!r}, {high!r}]; "
                                     f"expected finite low < high with a finite span")
            self.ranges[name] = (low, high)

    def __contains__(self, name):
        return name in self.ranges

    def span(self, name):
        """``high - low`` of *name* in physical units."""
        low, high = self.ranges[name]
        return high - low

    def to_norm(self, name, value):
        """Physical value(s) of *name* to normalised units.

        Parameters
        ----------
        name : str
            A variable with a range.
        value : float or array_like
            Physical value(s).
        """
        low, high = self.ranges[name]
        return (np.asarray(value, dtype=float) - low) / (high - low)

    def to_phys(self, name, value_norm):
        """Normalised value(s) of *name* to physical units.

        Parameters
        ----------
        name : str
            A variable with a range.
        value_norm : float or array_like
            Normalised value(s).
        """
        low, high = self.ranges[name]
        return low + np.asarray(value_norm, dtype=float) * (high - low)

    def to_dict(self):
        """JSON-ready ``{name: [low, high]}``."""
        return {name: [low, high] for name, (low, high) in self.ranges.items()}

    @classmethod
    def from_dict(cls, data):
        """Inverse of :meth:`to_dict`."""
        if not isinstance(data, dict):
            raise ModelFileError(f"scaling is {type(data).__name__}; expected an object "
                                 f"{{name: [low, high]}}")
        return cls(data)

    @classmethod
    def from_data(cls, columns, names):
        """Ranges of *names* taken as min..max of the arrays in *columns*."""
        return cls({n: (float(np.min(columns[n])), float(np.max(columns[n]))) for n in names})

    def __repr__(self):
        return f"Normalisation({self.ranges!r})"
