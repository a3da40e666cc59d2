"""A second FMI importer: libcosimpy (OSP libcosim on the FMI Library) gives fmpy's results."""

import numpy as np
import pytest

from drive import run_fmpy
from eme_cosim.cosim.libcosim_runner import libcosim_time_points, run_libcosim
from eme_cosim.data.paths import normalised_path, standard_path

pytest.importorskip("libcosimpy")

IMPORTER_TOL = 1e-9  # normalised units
STEP_S = 0.01
N_STEPS = 3000  # 30 s: through the 10-s and 20-s steps of path12


def _compare(fmu_path, inputs, outputs, spans):
    lib = run_libcosim(fmu_path, inputs, outputs, STEP_S, N_STEPS)
    # the same communication points as libcosim (see libcosim_runner)
    fm = run_fmpy(fmu_path, inputs, outputs, STEP_S, read_after_step=True,
                  time_s=libcosim_time_points(STEP_S, N_STEPS))
    err = np.max(np.abs(lib - fm), axis=0) / np.asarray(spans)
    assert np.all(err <= IMPORTER_TOL), dict(zip(outputs, err))
    assert np.ptp(fm[:, 0]) > 0  # a real transient (the path steps at 10 s)


@pytest.mark.parametrize("name", ["paper_nhc_an", "paper_wf_an"])
def test_libcosim_equals_fmpy_for_eme_fmu(preset_fmus, name):
    _, wf, an = normalised_path("path12", STEP_S)
    outputs = ["n_HC_norm", "n_LC_norm", "EPR_norm", "alpha_A_n_norm", "A_1_1"]
    _compare(preset_fmus[name].path, {"W_f_norm": wf[:N_STEPS], "A_n_norm": an[:N_STEPS]},
             outputs, [1.0] * len(outputs))


def test_libcosim_equals_fmpy_for_physical_eme_fmu(synthetic_fmu):
    table = standard_path("path12", STEP_S)
    outputs = ["n_HC", "n_LC", "EPR"]
    ranges = synthetic_fmu.interface.normalisation_ranges()
    _compare(synthetic_fmu.path, {"W_f": table["W_f"][:N_STEPS], "A_n": table["A_n"][:N_STEPS]},
             outputs, [ranges[o][1] - ranges[o][0] for o in outputs])


@pytest.mark.slow
def test_libcosim_equals_fmpy_for_ncl_fmu(ncl_fmu):
    table = standard_path("path12", STEP_S)
    outputs = ["n_HC", "n_LC", "EPR", "T_t4", "F_n", "SM_HPC"]
    ranges = ncl_fmu.interface.normalisation_ranges()
    _compare(ncl_fmu.path, {"W_f": table["W_f"][:N_STEPS], "A_n": table["A_n"][:N_STEPS]},
             outputs, [ranges[o][1] - ranges[o][0] for o in outputs])


def test_an_interrupt_swallowed_inside_a_step_is_raised_after_it(preset_fmus):
    """Ctrl-C that arrived during a libcosim step (recorded by :mod:`eme_cosim.interrupts`,
    e.g. swallowed by a Python FMU's step) is raised after that step, not run over."""
    from eme_cosim import interrupts
    _, wf, an = normalised_path("path12", STEP_S)
    interrupts.PENDING.set()
    try:
        with pytest.raises(KeyboardInterrupt):
            run_libcosim(preset_fmus["paper_wf_an"].path,
                         {"W_f_norm": wf[:N_STEPS], "A_n_norm": an[:N_STEPS]}, ["EPR_norm"],
                         STEP_S, N_STEPS)
        assert not interrupts.PENDING.is_set()
    finally:
        interrupts.PENDING.clear()


def test_libcosim_equals_fmpy_for_the_envelope_family_fmu(family_fmu_session):
    """The family FMU with the flight condition changing every step (a 10-s climb through
    grid cells, a corrected fuel-flow step) gives libcosim's and fmpy's results alike."""
    from eme_cosim.data.flight import similarity
    n = 1000
    t = np.arange(n) * STEP_S
    h, ma = np.linspace(1000.0, 7000.0, n), np.linspace(0.3, 0.7, n)
    scale = np.array([d * np.sqrt(th) for th, d in (similarity(a, b, 10.0)
                                                    for a, b in zip(h, ma))])
    inputs = {"W_f": np.where(t < 2.0, 1.8, 2.2) * scale, "A_n": np.full(n, 0.29), "H": h,
              "Ma": ma, "dT_ISA": np.full(n, 10.0)}
    outputs = ["n_HC", "n_LC", "EPR"]
    lib = run_libcosim(family_fmu_session.path, inputs, outputs, STEP_S, n)
    fm = run_fmpy(family_fmu_session.path, inputs, outputs, STEP_S, read_after_step=True,
                  time_s=libcosim_time_points(STEP_S, n))
    ranges = family_fmu_session.interface.normalisation_ranges()
    err = np.max(np.abs(lib - fm), axis=0) / np.array([ranges[o][1] - ranges[o][0]
                                                       for o in outputs])
    assert np.all(err <= IMPORTER_TOL), dict(zip(outputs, err))
    assert np.ptp(fm[:, 1]) > 0.01 * (ranges["n_LC"][1] - ranges["n_LC"][0])
