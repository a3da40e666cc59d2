"""Co-simulation of FMUs with fmpy: run them side by side, compare, report.

``from eme_cosim.cosim import validate`` is the Python API (:mod:`.api`); the parts are
:mod:`.runner` (one FMU instance), :mod:`.sidebyside` (the lockstep run), :mod:`.units`,
:mod:`.compare` (metrics, normalisation, bands), :mod:`.limits` (pass/fail) and
:mod:`.report` (the report folder).
"""

from .api import Validation, validate
from .compare import Band

__all__ = ["Band", "Validation", "validate"]
