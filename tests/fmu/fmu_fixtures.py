"""FMU fixtures shared by tests/fmu, tests/cosim and tests/cli: each FMU built once per session."""

import pathlib

import pytest

from synthetic import write_synthetic_model

HERE = pathlib.Path(__file__).resolve().parent

REPO_ROOT = HERE.parents[1]
PRESETS = REPO_ROOT / "models" / "presets"
PRESET_NAMES = ("paper_nhc_an", "paper_wf_an")


@pytest.fixture(scope="session")
def fmu_dir(tmp_path_factory):
    """A session folder for built FMUs."""
    return tmp_path_factory.mktemp("fmus")


@pytest.fixture(scope="session")
def synthetic_model_path(fmu_dir):
    """A scaled synthetic EME model file (physical interface)."""
    return write_synthetic_model(fmu_dir / "synthetic.json")


@pytest.fixture(scope="session")
def synthetic_fmu(fmu_dir, synthetic_model_path):
    """BuildResult of the synthetic model's FMU."""
    from eme_cosim.fmu.pythonfmu_build import build_eme_fmu
    return build_eme_fmu(synthetic_model_path, fmu_dir / "synthetic.fmu")


@pytest.fixture(scope="session")
def preset_fmus(fmu_dir):
    """``{preset name: BuildResult}`` of the paper presets' FMUs (normalised interface)."""
    from eme_cosim.fmu.pythonfmu_build import build_eme_fmu
    return {name: build_eme_fmu(PRESETS / f"{name}.json", fmu_dir / f"{name}.fmu")
            for name in PRESET_NAMES}


@pytest.fixture(scope="session")
def ncl_fmu(fmu_dir):
    """BuildResult of the NCL turbofan FMU."""
    from eme_cosim.fmu.pythonfmu_build import build_ncl_fmu
    return build_ncl_fmu(fmu_dir / "NCL.fmu", dt_s=0.01)


@pytest.fixture(scope="session")
def family_fmu_session(fmu_dir):
    """BuildResult of the committed envelope family's FMU (flight condition as inputs)."""
    from eme_cosim.fmu.pythonfmu_build import build_flight_fmu
    return build_flight_fmu(REPO_ROOT / "models" / "envelope" / "ncl_nhc_an_family.json",
                            fmu_dir / "family.fmu")


def fmpy_compile_sources_only(fmu, stripped):
    """*fmu* without its binaries written to *stripped*, then ``fmpy compile --all-warnings
    --warning-as-error`` on it (asserting it succeeds); returns *stripped*."""
    import subprocess
    import sys
    import zipfile

    with zipfile.ZipFile(fmu) as src, zipfile.ZipFile(stripped, "w") as out:
        for info in src.infolist():
            if not info.filename.startswith("binaries/"):
                out.writestr(info, src.read(info))
    proc = subprocess.run([sys.executable, "-m", "fmpy.cli", "compile", "--all-warnings",
                           "--warning-as-error", str(stripped)], capture_output=True,
                          text=True, timeout=300)
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    return stripped
