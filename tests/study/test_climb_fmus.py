"""The envelope report's climb as FMUs side by side through the harness."""

import numpy as np

from eme_cosim.data.locations import models_dir
from eme_cosim.eme.family import EMEFamily
from eme_cosim.eme.model import EMEModel
from eme_cosim.engine import load_turbofan
from eme_cosim.study.envelope import climb_as_fmus
from eme_cosim.study.family import OUTPUTS, climb_profile, ncl_climb


def test_climb_as_fmus_equals_the_in_process_runs():
    """NCL (exported with flight inputs), family and corrected FMUs through the harness: the
    EME FMUs give their models' simulate to 1e-12; the NCL FMU the in-process simulator's
    outputs, EPR (direct feedthrough of the inputs and the flight condition) included."""
    folder = models_dir() / "envelope"
    family = EMEFamily.load(folder / "ncl_nhc_an_family.json")
    corrected = EMEModel.load(folder / "ncl_nhc_an_corrected.json")
    climb = climb_profile(10.0, dt_s=0.1)
    grid, ncl, eme, sls, doc = climb_as_fmus(climb, corrected, family)
    assert np.array_equal(grid["time"], climb["time"])
    assert doc["reference"] == "NCL" and doc["candidates"] == ["family", "corrected"]
    for got, model in ((eme, family), (sls, corrected)):
        want = model.simulate(grid, dt_max_s=0.01)
        for n in OUTPUTS:
            assert np.max(np.abs(got[n] - want[n]) / np.abs(want[n])) < 1e-12, n
    ref = ncl_climb(load_turbofan(), grid)
    # not bit for bit: the harness steps by exactly 0.1 s, ncl_climb by the differences of
    # the grid's times, which differ from 0.1 s by ulps (measured 2.6e-13 relative at most;
    # before issue 11 the FMU read EPR at the previous step's condition, 0.18 apart)
    for n in OUTPUTS:
        assert np.max(np.abs(ncl[n] - ref[n]) / np.abs(ref[n])) < 1e-11, n
