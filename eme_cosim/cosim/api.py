"""The harness as a Python API: :func:`validate` runs FMUs side by side and returns a
:class:`Validation` with the per-output metrics, the band verdicts and ``write_report``.

>>> from eme_cosim.cosim import validate                       # doctest: +SKIP
>>> v = validate("NCL.fmu", "EME.fmu", "inputs.csv", maps={"EME.fmu": {"Wf": "W_f"}})
>>> v.metrics["candidates"]["EME"]["outputs"]["n_HC"]["rmse"]
>>> v.failures({"rmse": 0.01, "band": True})
>>> v.write_report("reports/val")
"""

import os
import pathlib

from ..data.table import Table
from ..errors import InputDataError
from .compare import Band, check_comparable, check_ranges, compare, read_ranges
from .limits import check_limits, failure_table, failures
from .report import write_report as _write_report
from .sidebyside import read_inputs, run_side_by_side


def _table(inputs):
    """*inputs* as a Table: a Table or mapping of arrays, or the path of an input CSV."""
    if isinstance(inputs, (str, os.PathLike)):
        return read_inputs(inputs)
    if isinstance(inputs, Table):
        return inputs
    if hasattr(inputs, "keys"):
        return Table((k, inputs[k]) for k in inputs.keys())
    raise InputDataError(f"inputs is a {type(inputs).__name__}; expected a Table, a mapping "
                         f"of columns (time and one per input) or the path of an input CSV")


def _band(band):
    if band is None or band is True:
        return Band()
    if isinstance(band, Band):
        return band
    if isinstance(band, dict):
        unknown = set(band) - {"abs", "rel", "shift_s"}
        if unknown:
            raise InputDataError(f"band: unknown setting(s) {', '.join(sorted(unknown))}; "
                                 f"expected abs, rel, shift_s")
        return Band(**band)
    raise InputDataError(f"band is {band!r}; expected a Band, a dict of abs, rel, shift_s, "
                         f"or True")


class Validation:
    """The result of :func:`validate`.

    Parameters
    ----------
    result : SideBySide
        The recorded run.
    outputs : sequence of str or None
        Outputs compared (``None``: every shared one).
    ranges : dict or None
        Normalisation ranges given.
    band : Band
        The tolerance band.

    Attributes
    ----------
    result : SideBySide
    metrics : dict
        As in ``metrics.json``: ``metrics["candidates"][NAME]["outputs"][OUTPUT]`` holds
        ``sse, rmse, r2, max_abs, fit_percent, plateau_errors, band, unit, normalisation``.
    """

    def __init__(self, result, outputs, ranges, band):
        self.result, self.outputs, self.ranges, self.band = result, outputs, ranges, band
        self.metrics = compare(result, outputs, ranges, band)

    def output_metrics(self, candidate=None):
        """``{output: metrics}`` of one candidate (by file stem; default the only one).

        Parameters
        ----------
        candidate : str, optional
            The candidate's file stem.

        Returns
        -------
        dict
        """
        names = list(self.metrics["candidates"])
        if candidate is None:
            if len(names) != 1:
                raise InputDataError(f"{len(names)} candidates ({', '.join(names)}); name one")
            candidate = names[0]
        if candidate not in self.metrics["candidates"]:
            raise InputDataError(f"no candidate {candidate!r}; expected one of "
                                 f"{', '.join(names)}")
        return self.metrics["candidates"][candidate]["outputs"]

    def failures(self, limits):
        """Every limit exceeded (:func:`eme_cosim.cosim.limits.failures`).

        Parameters
        ----------
        limits : mapping
            ``{"rmse": 0.01, "max_abs": 0.05, "band": True, ...}``.

        Returns
        -------
        list of dict
        """
        return failures(self.metrics, check_limits(limits))

    def failure_table(self, limits):
        """The exceeded limits as a plain-text table (empty string when none is).

        Parameters
        ----------
        limits : mapping
            As for :meth:`failures`.

        Returns
        -------
        str
        """
        rows = self.failures(limits)
        return failure_table(rows) if rows else ""

    def write_report(self, out_dir, title="FMU side-by-side validation", limits=None):
        """Write the report folder (see :func:`eme_cosim.cosim.report.write_report`).

        Parameters
        ----------
        out_dir : path-like
            The report folder (new, empty, or a previous report).
        title : str
            Heading of ``index.html``.
        limits : mapping, optional
            Limits whose verdict the report shows.

        Returns
        -------
        pathlib.Path
            ``out_dir / "index.html"``.
        """
        _write_report(self.result, out_dir, title=title, metrics=self.metrics,
                      outputs=self.outputs, ranges=self.ranges, band=self.band,
                      limits=check_limits(limits) if limits else None)
        return pathlib.Path(out_dir) / "index.html"


def validate(reference, candidates, inputs, step_s=0.01, maps=None, outputs=None,
             ranges=None, band=None, record_linear=False, progress=None):
    """Run *reference* and *candidates* side by side and compare them.

    Parameters
    ----------
    reference : path-like
        The reference FMU.
    candidates : path-like or sequence of path-like
        One or several candidate FMUs (distinct file stems).
    inputs : Table, mapping or path-like
        ``time`` [s] and one column per input, in the reference's units (an input CSV path
        is read with :func:`eme_cosim.cosim.sidebyside.read_inputs`).
    step_s : float
        Communication step [s].
    maps : mapping, optional
        ``{FMU path, file name or stem: {FMU variable: common name}}``.
    outputs : sequence of str, optional
        Outputs to compare (default every shared one).
    ranges : mapping or path-like, optional
        Normalisation ranges ``{output: (low, high)}`` (reference units) or a JSON file.
    band : Band, dict or True, optional
        Tolerance band (default :class:`eme_cosim.cosim.compare.Band`).
    record_linear : bool
        Also record the EME FMUs' local-linear-model outputs.
    progress : eme_cosim.progress.Progress, optional
        Advanced once per communication point.

    Returns
    -------
    Validation
    """
    if isinstance(candidates, (str, os.PathLike)):
        candidates = [candidates]
    candidates = list(candidates)
    if not candidates:
        raise InputDataError("no candidate FMU; expected at least one")
    if isinstance(ranges, (str, os.PathLike)):
        ranges = read_ranges(ranges)
    elif ranges is not None:
        ranges = check_ranges(ranges)
    if outputs is not None:
        outputs = [outputs] if isinstance(outputs, str) else list(outputs)
    band = _band(band)
    result = run_side_by_side(reference, candidates, _table(inputs), step_s=step_s,
                              progress=progress, record_linear=record_linear, maps=maps,
                              before_run=check_comparable(outputs, ranges))
    return Validation(result, outputs, ranges, band)
