"""A wheel is a working tool: built offline from a copy of the repository (sdist, then the wheel
from that sdist), installed into a fresh virtual environment outside the repository and run
from an unrelated folder through the paper's whole workflow.

The fresh environment gets the wheel only (``--no-deps``, no index); its dependencies come
from this test environment's site-packages through a ``.pth`` line, which Python adds to
``sys.path`` without running that folder's own ``.pth`` files, so the editable install of
this checkout is not seen there (checked: ``eme_cosim`` must import from the fresh venv).
"""

import os
import pathlib
import shutil
import subprocess
import sys
import sysconfig
import tarfile
import zipfile

import pytest

import eme_cosim

pytestmark = pytest.mark.slow

REPO = pathlib.Path(__file__).resolve().parents[1]
VERSION = eme_cosim.__version__
DIST_INFO = f"eme_cosim-{VERSION}.dist-info"
BUNDLED = "eme_cosim/_bundled"
#: Never part of a source copy handed to the build (caches, environments, earlier builds).
IGNORED = shutil.ignore_patterns(".git", ".venv", "venv", "__pycache__", "*.py[cod]",
                                 "*.egg-info", "build", "dist", "reports", ".pytest_cache",
                                 "*.fmu", "*.so")
#: Build artefacts, caches and test files that must not reach the wheel.
FORBIDDEN_PARTS = ("__pycache__", "tests", "build", ".pytest_cache", "conftest.py")
FORBIDDEN_SUFFIXES = (".pyc", ".pyo", ".so", ".o", ".fmu", ".egg-info")


def _run(argv, cwd, env=None, timeout=600):
    proc = subprocess.run([str(a) for a in argv], cwd=cwd, env=env, capture_output=True,
                          text=True, timeout=timeout)
    assert proc.returncode == 0, (f"{' '.join(map(str, argv))} exited {proc.returncode}\n"
                                  f"stdout:\n{proc.stdout[-3000:]}\nstderr:\n{proc.stderr[-3000:]}")
    return proc


@pytest.fixture(scope="module")
def dists(tmp_path_factory):
    """``(wheel, sdist, source copy)`` built offline with this environment's setuptools."""
    tmp = tmp_path_factory.mktemp("packaging")
    source = tmp / "source"
    shutil.copytree(REPO, source, ignore=IGNORED)
    out = tmp / "dist"
    # sdist first, then the wheel from the unpacked sdist: a file missing from the sdist
    # breaks the wheel build or the installed tool below.
    _run([sys.executable, "-m", "build", "--no-isolation", "--outdir", out, source], cwd=tmp)
    wheels, sdists = sorted(out.glob("*.whl")), sorted(out.glob("*.tar.gz"))
    assert [w.name for w in wheels] == [f"eme_cosim-{VERSION}-py3-none-any.whl"]
    assert [s.name for s in sdists] == [f"eme_cosim-{VERSION}.tar.gz"]
    return wheels[0], sdists[0], source


#: Files inside the package that are not Python modules (pyproject package-data).
PACKAGE_DATA = ("eme_cosim/engine/cycle.c.in",)


def _shipped_data(source):
    """Paths inside the wheel of every run-time file of models/ and fmu_src/ in *source*: all
    files but the generator scripts of models/ (which need the repository)."""
    expected = set()
    for folder in ("models", "fmu_src"):
        for p in (source / folder).rglob("*"):
            if p.is_file() and not (folder == "models" and p.suffix == ".py"):
                expected.add(f"{BUNDLED}/{folder}/{p.relative_to(source / folder).as_posix()}")
    return expected


def test_wheel_contents_and_metadata(dists):
    wheel, sdist, source = dists
    with zipfile.ZipFile(wheel) as zf:
        names = set(zf.namelist())
        metadata = zf.read(f"{DIST_INFO}/METADATA").decode()
        entry_points = zf.read(f"{DIST_INFO}/entry_points.txt").decode()
        wheel_license = zf.read(f"{DIST_INFO}/licenses/LICENSE")
    assert {n.split("/")[0] for n in names} == {"eme_cosim", DIST_INFO}
    for name in names:
        parts = name.split("/")
        assert not set(parts) & set(FORBIDDEN_PARTS), name
        assert not name.endswith(FORBIDDEN_SUFFIXES), name
        assert not parts[-1].startswith("test_"), name
    package = {f"eme_cosim/{p.relative_to(source / 'eme_cosim').as_posix()}"
               for p in (source / "eme_cosim").rglob("*.py")}
    package |= set(PACKAGE_DATA)          # the package's non-Python files
    assert package <= names
    for must in ("models/engine/turbofan.json", "models/maps/FanMap.json",
                 "models/maps/PROVENANCE.md", "models/presets/paper_wf_an.json",
                 "models/identified/ncl_nhc_an.json", "fmu_src/eme_slave.py",
                 "fmu_src/ncl_slave.py", "fmu_src/flight_slave.py", "fmu_src/fmu_runtime.py",
                 "fmu_src/native/eme_model.c.in", "fmu_src/native/fmi2_cosim.c"):
        assert f"{BUNDLED}/{must}" in names
    data = {n for n in names if n.startswith(BUNDLED + "/")}
    assert data == _shipped_data(source)          # run-time data only: no generator scripts
    # nothing besides the package modules and the bundled data
    assert names - package - data == {f"{DIST_INFO}/{n}" for n in (
        "METADATA", "WHEEL", "entry_points.txt", "top_level.txt", "RECORD", "licenses/LICENSE")}
    assert wheel_license == (REPO / "LICENSE").read_bytes()
    assert b"Apache License" in wheel_license and b"Version 2.0, January 2004" in wheel_license

    fields = [line.split(": ", 1) for line in metadata.split("\n\n")[0].splitlines()
              if ": " in line]
    assert ["Version", VERSION] in fields
    assert ["License-Expression", "Apache-2.0"] in fields
    assert ["Requires-Python", ">=3.10"] in fields
    assert ["Description-Content-Type", "text/markdown"] in fields
    extras = {v for k, v in fields if k == "Provides-Extra"}
    assert {"cosim", "control", "batch", "envelope", "dev", "all", "test"} <= extras
    requires = {v for k, v in fields if k == "Requires-Dist"}
    base = {r for r in requires if "extra ==" not in r}
    # the base install runs the whole workflow (other dependencies may join these)
    assert {r.split(">")[0] for r in base} >= {"numpy", "scipy", "matplotlib", "fmpy",
                                                "pythonfmu"}
    assert "eme-cosim = eme_cosim.cli:console_main" in entry_points
    description = metadata.split("\n\n", 1)[1]
    assert description.strip().startswith("# eme-cosim")   # the README
    # ... with no relative link, which would lead nowhere on an index page (tests/test_readme)
    assert "](docs/" not in description and "`docs/cli.md`" in description

    with tarfile.open(sdist) as tf:
        members = {m.split("/", 1)[1] for m in tf.getnames() if "/" in m}
    for must in ("LICENSE", "README.md", "setup.py", "pyproject.toml", "MANIFEST.in",
                 "models/maps/PROVENANCE.md", "models/maps/extract_pycycle_maps.py",
                 "fmu_src/native/eme_model.c.in", "tests/test_packaging.py", *PACKAGE_DATA,
                 "eme_cosim/cli/__init__.py"):
        assert must in members, must
    assert not [m for m in members if "__pycache__" in m or m.endswith(".pyc")]


@pytest.fixture(scope="module")
def fresh_venv(dists, tmp_path_factory):
    """A new virtual environment holding only the wheel, plus this environment's packages."""
    wheel = dists[0]
    venv = tmp_path_factory.mktemp("fresh") / "venv"
    _run([sys.executable, "-m", "venv", "--without-pip", venv], cwd=venv.parent)
    python = venv / "bin" / "python"
    _run([sys.executable, "-m", "pip", "--python", python, "install", "--quiet", "--no-deps",
          "--no-index", "--disable-pip-version-check", wheel], cwd=venv.parent)
    site = pathlib.Path(_run([python, "-c", "import sysconfig; print(sysconfig.get_paths()"
                              "['purelib'])"], cwd=venv.parent).stdout.strip())
    ours = {sysconfig.get_paths()["purelib"], sysconfig.get_paths()["platlib"]}
    (site / "zz_test_env_dependencies.pth").write_text("\n".join(sorted(ours)) + "\n")
    return venv, site


def _clean_env():
    env = {k: v for k, v in os.environ.items()
           if k not in ("PYTHONPATH", "PYTHONHOME", "PYTHONSTARTUP", "EME_COSIM_MODELS")}
    env.pop("VIRTUAL_ENV", None)
    return env


def test_installed_wheel_runs_the_workflow(fresh_venv, tmp_path):
    venv, site = fresh_venv
    python, tool = venv / "bin" / "python", venv / "bin" / "eme-cosim"
    env = _clean_env()
    work = tmp_path / "elsewhere"
    work.mkdir()

    def run(*argv):
        return _run([tool, *argv], cwd=work, env=env)

    # The package, its data and its FMU sources come from the fresh venv, not the checkout.
    probe = _run([python, "-c", (
        "import sys, pathlib, eme_cosim\n"
        "from eme_cosim.data.locations import models_dir, resource_dir\n"
        "from eme_cosim.fmu import native_codegen\n"
        "print(eme_cosim.__file__); print(models_dir()); print(resource_dir('fmu_src'))\n"
        "print(native_codegen.NATIVE_SOURCE_DIR)\n"
        "print([p for p in sys.path if (pathlib.Path(p or '.') / 'eme_cosim').exists()])\n")],
        cwd=work, env=env).stdout.splitlines()
    assert probe[0] == str(site / "eme_cosim" / "__init__.py")
    assert probe[1:4] == [str(site / BUNDLED / "models"), str(site / BUNDLED / "fmu_src"),
                          str(site / BUNDLED / "fmu_src" / "native")]
    assert probe[4] == str([str(site)])

    version = run("--version").stdout
    assert VERSION in version
    assert _run([python, "-m", "eme_cosim", "--version"], cwd=work, env=env).stdout == version

    run("paths", "path12", "--dt", "0.05", "--out", "p12.csv")
    run("ncl", "steady", "--wf-levels", "5", "--an-levels", "5", "--out", "steady.csv",
        "--quiet")
    run("ncl", "simulate", "--input", "p12.csv", "--out", "dyn.csv", "--quiet")
    run("identify", "--steady", "steady.csv", "--dynamic", "dyn.csv", "--alpha", "W_f,A_n",
        "--out", "m.json")
    run("export", "--model", "m.json", "--out", "m.fmu")
    run("export", "--model", "m.json", "--native", "--out", "m_native.fmu")
    run("export-ncl", "--out", "ncl.fmu")
    run("validate", "--reference", "ncl.fmu", "--candidate", "m.fmu", "--candidate",
        "m_native.fmu", "--path", "path3", "--out", "validation", "--quiet")
    _run([python, "-m", "eme_cosim", "demo", "--fast", "--out", "demo", "--quiet"], cwd=work,
         env=env, timeout=900)

    from eme_cosim.data.table import read_table
    assert read_table(work / "steady.csv").n_rows == 25
    for report in (work / "validation", work / "demo"):
        assert (report / "metrics.json").is_file() and (report / "index.html").is_file()

    from fmpy.validation import validate_fmu
    fmus = [work / "m.fmu", work / "m_native.fmu", work / "ncl.fmu",
            *sorted((work / "demo").rglob("*.fmu"))]
    assert len(fmus) > 3
    for fmu in fmus:
        assert validate_fmu(str(fmu)) == [], fmu
    # the installed package stays as installed: runs write into the working folder only
    written = [p for p in (site / "eme_cosim").rglob("*")
               if p.is_file() and "__pycache__" not in p.parts
               and p.relative_to(site).as_posix() not in _installed_files(site)]
    assert written == []


def _installed_files(site):
    record = (site / DIST_INFO / "RECORD").read_text().splitlines()
    return {line.split(",")[0] for line in record}
