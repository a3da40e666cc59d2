"""pytest helpers: ``assert_fmus_close(reference, candidate, inputs, ...)``.

A CI suite checks that one FMU still matches another within limits::

    from eme_cosim.testing import assert_fmus_close

    def test_eme_matches_ncl(tmp_path):
        assert_fmus_close("NCL.fmu", "EME.fmu", "inputs.csv", rmse=0.01, max_abs=0.05,
                          band={"abs": 0.05, "shift_s": 0.5}, report_dir=tmp_path / "r")

It passes silently when every compared output is within the limits, and raises
``AssertionError`` with a table of the failing outputs and metrics and the path of the report
it wrote otherwise.
"""

import tempfile

from .cosim.api import validate
from .cosim.compare import Band


def assert_fmus_close(reference, candidate, inputs, rmse=None, max_abs=None, band=None,
                      report_dir=None, r2=None, step_s=0.01, maps=None, outputs=None,
                      ranges=None):
    """Assert that *candidate* matches *reference* on *inputs* within the given limits.

    Parameters
    ----------
    reference, candidate : path-like
        The FMUs.
    inputs : Table, mapping or path-like
        ``time`` and one column per input (see :func:`eme_cosim.cosim.validate`).
    rmse, max_abs : float, optional
        Largest RMSE and largest absolute error allowed (normalised units).
    band : bool, dict or Band, optional
        Require every sample inside the tolerance band: ``True`` (the default band), a
        :class:`eme_cosim.cosim.Band` or ``{"abs", "rel", "shift_s"}``.
    report_dir : path-like, optional
        Where the report is written (always, when given); without it, a failure writes it to
        a new temporary folder.
    r2 : float, optional
        Smallest R² allowed.
    step_s : float
        Communication step [s].
    maps : mapping, optional
        Name maps per FMU.
    outputs : sequence of str, optional
        Outputs to compare (default every shared one).
    ranges : mapping or path-like, optional
        Normalisation ranges.

    Raises
    ------
    AssertionError
        Listing every output and metric beyond its limit, and the report folder.
    """
    limits = {k: v for k, v in (("rmse", rmse), ("max_abs", max_abs), ("r2", r2))
              if v is not None}
    band_setting = None
    if band is not None and band is not False:
        limits["band"] = True
        band_setting = None if band is True else band
    if not limits:
        raise ValueError("assert_fmus_close: no limit given; expected rmse, max_abs, r2 "
                         "or band")
    result = validate(reference, candidate, inputs, step_s=step_s, maps=maps, outputs=outputs,
                      ranges=ranges, band=band_setting if band_setting is not None else Band())
    failed = result.failure_table(limits)
    if report_dir is not None or failed:
        if report_dir is None:
            report_dir = tempfile.mkdtemp(prefix="eme_cosim_assert_")
        index = result.write_report(report_dir, limits=limits,
                                    title=f"assert_fmus_close: {candidate} vs {reference}")
    if failed:
        raise AssertionError(f"{candidate} does not match {reference} within the limits:\n"
                             f"{failed}\nreport: {index}")
