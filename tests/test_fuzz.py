"""Property-based fuzzing (Hypothesis) of everything that reads untrusted input (issue 15).

Targets: the CSV reader (``data.table.read_table``), the model-file loader
(``EMEModel.load``), the engine-data loaders (``load_turbofan``: engine definition,
normalisation, component maps) and the command line (``eme_cosim.cli.main`` in-process, a few
cases in a subprocess). Every case must end in one of two ways:

- success, and then every output file holds only finite numbers;
- a deliberate eme-cosim error: exit status 2 with ONE line on stderr, no traceback, and the
  output file untouched (a file that existed before keeps its content; none is left behind).

By default each property runs a bounded, derandomized set of examples (the same every run, so
CI cannot flake; the module takes well under a minute on two cores). For a longer, randomised
hunt set ``EME_COSIM_FUZZ_EXAMPLES=N`` (examples per property)::

    EME_COSIM_FUZZ_EXAMPLES=2000 .venv/bin/python -m pytest tests/test_fuzz.py -n 2
"""

import contextlib
import copy
import io
import json
import math
import os
import pathlib
import shutil
import subprocess
import sys
import tempfile

import pytest

hypothesis = pytest.importorskip("hypothesis")
from hypothesis import HealthCheck, given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

from eme_cosim.cli import main  # noqa: E402
from eme_cosim.data.table import read_table  # noqa: E402
from eme_cosim.eme.model import EMEModel  # noqa: E402
from eme_cosim.engine import load_turbofan  # noqa: E402
from eme_cosim.errors import EmeCosimError, InputDataError, ModelFileError  # noqa: E402

REPO = pathlib.Path(__file__).resolve().parents[1]
MODELS = REPO / "models"
PRESET = MODELS / "presets" / "paper_wf_an.json"

_LONG = os.environ.get("EME_COSIM_FUZZ_EXAMPLES")


def fuzz_settings(default_examples):
    """Hypothesis settings: *default_examples*, derandomized, unless the environment asks
    for ``EME_COSIM_FUZZ_EXAMPLES`` randomised examples."""
    return settings(max_examples=int(_LONG) if _LONG else default_examples,
                    derandomize=not _LONG, deadline=None, database=None,
                    suppress_health_check=list(HealthCheck), print_blob=True)


def _one_line_error(message):
    assert message and "\n" not in message.strip(), message
    assert "Traceback" not in message, message
    assert len(message) < 4000, message[:200]


# ------------------------------------------------------------------------- strategies
NAMES = ["time", "W_f", "A_n", "n_HC", "n_LC", "EPR", "x", "ncl.n_HC", "", " W_f", "W f",
         "a*/b", "\ufefftime", "t\u00efme", "t\x00", "\u202eW_f", "*/", "x" * 70, "1x"]
CELLS = ["0", "1", "-1", "1.5", "1e300", "-1e300", "1e400", "nan", "inf", "-inf", "1_000",
         "\u0661", "\uff11", "0x10", "", " ", "1 2", '"1,2"', '"', '""', "1e", ".", "+.5e-3",
         "1" * 200]
JSON_SCALARS = st.one_of(st.none(), st.booleans(), st.integers(-10 ** 20, 10 ** 20),
                         st.floats(allow_nan=True, allow_infinity=True),
                         st.sampled_from([0, -1, 1e308, -1e308, 1e-320, 10 ** 6, 2 ** 63]),
                         st.text(max_size=12))
JSON_VALUES = st.recursive(JSON_SCALARS, lambda inner: st.one_of(
    st.lists(inner, max_size=4), st.dictionaries(st.text(max_size=6), inner, max_size=4)),
    max_leaves=8)


@st.composite
def csv_bytes(draw):
    """A CSV file: mostly plausible (a header of known names, numeric-ish cells), sometimes
    hostile names, ragged rows, odd line ends and encodings, or raw bytes."""
    if draw(st.integers(0, 9)) == 0:
        return draw(st.binary(max_size=300))
    header = draw(st.lists(st.one_of(st.sampled_from(NAMES), st.text(max_size=6)),
                           min_size=1, max_size=6))
    if draw(st.booleans()):
        header = ["time", "W_f", "A_n"] + header[:2]
    n_rows = draw(st.integers(0, 8))
    cell = st.one_of(st.sampled_from(CELLS), st.floats().map(repr),
                     st.integers(-5, 5).map(str), st.text(max_size=4))
    rows = []
    time = 0.0
    for _ in range(n_rows):
        width = len(header) if draw(st.integers(0, 5)) else draw(st.integers(0, 7))
        row = [draw(cell) for _ in range(width)]
        if row and draw(st.booleans()) and header[0] == "time":
            time += draw(st.sampled_from([0.01, 1.0, 0.0, -1.0, 1e9]))
            row[0] = repr(time)
        rows.append(",".join(row))
    end = draw(st.sampled_from(["\n", "\r\n", "\r"]))
    text = end.join([",".join(header)] + rows) + (end if draw(st.booleans()) else "")
    encoding = draw(st.sampled_from(["utf-8", "utf-8", "utf-8", "utf-8-sig", "utf-16",
                                     "latin-1"]))
    return text.encode(encoding, errors="replace")


def _paths(value, prefix=()):
    """Every key path into a JSON value (containers and leaves)."""
    yield prefix
    if isinstance(value, dict):
        for key, item in value.items():
            yield from _paths(item, prefix + (key,))
    elif isinstance(value, list):
        for index, item in enumerate(value[:6]):
            yield from _paths(item, prefix + (index,))


@st.composite
def mutated_json(draw, original):
    """*original* with 1-3 random edits (replace a value at a random path, or delete it)."""
    data = copy.deepcopy(original)
    for _ in range(draw(st.integers(1, 3))):
        paths = [p for p in _paths(data) if p]
        if not paths:
            break
        path = draw(st.sampled_from(paths))
        parent = data
        for key in path[:-1]:
            parent = parent[key]
        if draw(st.integers(0, 4)) == 0:
            del parent[path[-1]]
        else:
            parent[path[-1]] = draw(JSON_VALUES)
    return data


# ------------------------------------------------------------------------- CSV reader
@fuzz_settings(300)
@given(data=csv_bytes())
def test_csv_reader_returns_valid_tables_or_one_line_errors(data):
    with tempfile.TemporaryDirectory() as folder:
        path = pathlib.Path(folder) / "f.csv"
        path.write_bytes(data)
        try:
            table = read_table(path, required=["W_f", "A_n"], nonnegative=["W_f", "A_n"],
                               time_column="time")
        except InputDataError as exc:
            _one_line_error(str(exc))
            return
    lengths = {len(v) for v in table.values()}
    assert len(lengths) == 1 and lengths.pop() >= 1
    for name in ("time", "W_f", "A_n"):
        assert all(math.isfinite(v) for v in table[name]), name
    assert all(v >= 0 for v in table["W_f"]) and all(v >= 0 for v in table["A_n"])
    assert all(b > a for a, b in zip(table["time"], table["time"][1:]))
    assert all(name.replace(".", "_").isidentifier() and name.isascii() for name in table)


# ------------------------------------------------------------------------- model files
_GOOD_MODEL = json.loads(PRESET.read_text())


@fuzz_settings(150)
@given(data=mutated_json(_GOOD_MODEL), nan_tokens=st.booleans())
def test_model_loader_gives_a_valid_model_or_one_line_error(data, nan_tokens):
    with tempfile.TemporaryDirectory() as folder:
        path = pathlib.Path(folder) / "m.json"
        path.write_text(json.dumps(data, allow_nan=nan_tokens) if nan_tokens or _finite(data)
                        else json.dumps(_GOOD_MODEL))
        try:
            model = EMEModel.load(path)
        except ModelFileError as exc:
            _one_line_error(str(exc))
            return
    for coefs in model.em_coefficients.values():
        assert all(math.isfinite(v) for v in coefs.values())
    assert all(math.isfinite(v) for v in model.dynamic_coefficients.values())
    assert model.em_order <= 10


def _finite(value):
    try:
        json.dumps(value, allow_nan=False)
    except ValueError:
        return False
    return True


@fuzz_settings(60)
@given(data=st.binary(max_size=400))
def test_model_loader_on_raw_bytes(data):
    with tempfile.TemporaryDirectory() as folder:
        path = pathlib.Path(folder) / "m.json"
        path.write_bytes(data)
        with pytest.raises(ModelFileError) as info:
            EMEModel.load(path)
        _one_line_error(str(info.value))


# ------------------------------------------------------------------------- engine data
ENGINE_FILES = ["engine/turbofan.json", "engine/turbofan_scaling.json", "maps/FanMap.json",
                "maps/HPCMap.json", "maps/HPTMap.json", "maps/LPTMap.json"]
_ENGINE_DATA = {name: json.loads((MODELS / name).read_text()) for name in ENGINE_FILES}


@st.composite
def engine_edit(draw):
    name = draw(st.sampled_from(ENGINE_FILES))
    return name, draw(mutated_json(_ENGINE_DATA[name]))


@fuzz_settings(120)
@given(edit=engine_edit())
def test_engine_loaders_give_an_engine_or_one_line_error(edit):
    name, data = edit
    with tempfile.TemporaryDirectory() as folder:
        root = pathlib.Path(folder)
        shutil.copytree(MODELS / "engine", root / "engine")
        shutil.copytree(MODELS / "maps", root / "maps")
        (root / name).write_text(json.dumps(data))
        try:
            engine = load_turbofan(root)
        except ModelFileError as exc:
            _one_line_error(str(exc))
            return
    assert all(math.isfinite(v) for v in engine.design_point.values()
               if isinstance(v, float))


# ------------------------------------------------------------------------- CLI
SENTINEL = "previous content\n"


@pytest.fixture(scope="module")
def cli_files(tmp_path_factory):
    """A short input path, a response of the preset model and a points file."""
    folder = tmp_path_factory.mktemp("fuzz_cli")
    assert main(["paths", "path1", "--dt", "1", "--out", str(folder / "path.csv")]) == 0
    text = (folder / "path.csv").read_text().splitlines()
    # the preset works in normalised units: rescale the path to 0..1
    rows = [text[0]] + [",".join([r.split(",")[0], f"{0.1 * (k % 9):.2f}",
                                  f"{0.1 * (k % 7):.2f}"]) for k, r in enumerate(text[1:])]
    (folder / "norm.csv").write_text("\n".join(rows) + "\n")
    assert main(["simulate", "--model", str(PRESET), "--input", str(folder / "norm.csv"),
                 "--backend", "python", "--out", str(folder / "resp.csv")]) == 0
    (folder / "points.csv").write_text("W_f,A_n\n0.2,0.3\n0.5,0.5\n")
    (folder / "const.csv").write_text("time,W_f,A_n,EPR\n0,0.5,0.5,1\n1,0.5,0.5,1\n")
    (folder / "const2.csv").write_text("time,W_f,A_n,EPR\n0,0.5,0.5,1\n1,0.5,0.5,2\n")
    (folder / "short.csv").write_text("time,W_f,A_n,EPR\n0,0.5,0.5,1\n")
    (folder / "fmu.fmu").write_bytes(b"PK\x03\x04" + bytes(range(256)))
    return folder


NUMBERS = st.one_of(st.sampled_from(["0", "-1", "1", "0.5", "10", "inf", "-inf", "nan", "1e308",
                                     "1e-300", "1e-320", "1e9", "x", "", "0x10", "1_0", "--"]),
                    st.floats(allow_nan=True, allow_infinity=True).map(repr),
                    st.integers(-10 ** 6, 10 ** 6).map(str))


@st.composite
def cli_argv(draw, files):
    """A command line of the fast commands, with hostile option values."""
    def f(name):
        return str(files / name)
    files_any = st.sampled_from([f("norm.csv"), f("resp.csv"), f("points.csv"), f("fmu.fmu"),
                                 f("const.csv"), f("const2.csv"), f("short.csv"), str(PRESET),
                                 f("missing.csv"), str(files)])
    command = draw(st.sampled_from(["paths", "simulate", "linearize", "metrics", "show"]))
    if command == "paths":
        argv = ["paths", draw(st.sampled_from(["path1", "path3", "path12-noise", "nope"]))]
        for option in ("--dt", "--seed", "--noise"):
            if draw(st.booleans()):
                argv += [option, draw(NUMBERS)]
    elif command == "simulate":
        argv = ["simulate", "--model", draw(st.sampled_from([str(PRESET), f("fmu.fmu"),
                                                             f("norm.csv")])),
                "--input", draw(files_any), "--backend", "python"]
        if draw(st.booleans()):
            argv += ["--dt-max", draw(NUMBERS)]
    elif command == "linearize":
        argv = ["linearize", "--model", draw(st.sampled_from([str(PRESET), f("fmu.fmu")]))]
        if draw(st.booleans()):
            argv += ["--at", draw(files_any)]
    elif command == "metrics":
        argv = ["metrics", "--reference", draw(files_any), "--candidate", draw(files_any)]
        if draw(st.booleans()):
            argv += ["--model", draw(st.sampled_from([str(PRESET), f("fmu.fmu")]))]
    else:
        return ["show", draw(st.sampled_from([str(PRESET), f("fmu.fmu"), f("norm.csv")]))], None
    suffix = ".json" if command in ("linearize", "metrics") else ".csv"
    return argv, suffix


def _number(text):
    try:
        return float(text)
    except ValueError:
        return None                        # argparse refuses it: a usage error, exit 2


def _run_in_process(argv):
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            status = main(argv)
        except SystemExit as exc:             # argparse usage errors
            status = exc.code
    return status, err.getvalue()


def _check_output(path, status, err):
    """Success: only finite numbers in the output; failure: the old content untouched."""
    if status == 0:
        text = path.read_text()
        if path.suffix == ".json":
            json.loads(text, parse_constant=lambda token: pytest.fail(f"{token} in {path}"))
        else:
            table = read_table(path)
            for name, values in table.items():
                assert all(math.isfinite(v) for v in values), name
    else:
        assert path.read_text() == SENTINEL, f"output replaced on failure: {err!r}"


@fuzz_settings(80)
@given(data=st.data())
def test_cli_succeeds_or_fails_with_one_line(cli_files, data):
    argv, suffix = data.draw(cli_argv(cli_files))
    with tempfile.TemporaryDirectory() as folder:
        out = pathlib.Path(folder) / f"out{suffix or '.txt'}"
        if suffix:
            out.write_text(SENTINEL)
            argv = argv + ["--out", str(out)]
        status, err = _run_in_process(argv)
        assert status in (0, 2), (argv, status, err)
        if status == 2:
            lines = [line for line in err.splitlines() if line.strip()]
            assert lines and "Traceback" not in err, (argv, err)
            # argparse prints its usage line before the error line
            error_lines = [line for line in lines if not line.startswith(("usage:", " "))]
            assert len(error_lines) == 1, (argv, err)
        if suffix:
            _check_output(out, status, err)


@pytest.fixture(scope="module")
def identify_files(tmp_path_factory):
    """Steady and dynamic CSVs of the alpha = W_f, A_n preset, and broken variants."""
    import numpy as np

    from eme_cosim.data.paths import normalised_path
    from eme_cosim.data.table import Table, write_table
    folder = tmp_path_factory.mktemp("fuzz_identify")
    plant = EMEModel.load(PRESET)
    alphas = [[i / 7, j / 7] for i in range(8) for j in range(8)]
    steady = Table((v, np.array([plant.equilibrium(a)[v] for a in alphas]))
                   for v in plant.variables)
    write_table(folder / "steady.csv", steady)
    t, wf, an = normalised_path("pathnew", dt_s=0.05)
    dyn = plant.simulate(Table(time=t, W_f=wf, A_n=an), dt_max_s=0.01)
    write_table(folder / "dyn.csv", dyn)
    write_table(folder / "dyn_short.csv", Table((k, v[:2]) for k, v in dyn.items()))
    write_table(folder / "dyn_const.csv", Table((k, v if k != "n_LC" else v * 0 + 0.5)
                                                for k, v in dyn.items()))
    write_table(folder / "steady_copy.csv", Table((k, v if k != "n_LC" else steady["n_HC"])
                                                  for k, v in steady.items()))
    text = (folder / "steady.csv").read_text()
    (folder / "steady_dup.csv").write_text(text.replace("EPR", "n_LC", 1))
    (folder / "steady_u16.csv").write_bytes(text.encode("utf-16"))
    return folder


NAME_LISTS = st.sampled_from(["W_f,A_n", "n_HC,A_n", "n_LC,A_n", "W_f", "EPR,A_n", "W_f,W_f",
                              "n_HC,n_LC", "", "a*/b,A_n", "W_f,A_n,n_HC", "x\x00,A_n"])


@fuzz_settings(25)
@given(data=st.data())
def test_cli_identify_succeeds_or_fails_with_one_line(identify_files, data):
    def f(name):
        return str(identify_files / name)
    steady = data.draw(st.sampled_from(["steady.csv", "steady.csv", "steady_copy.csv",
                                        "steady_dup.csv", "steady_u16.csv", "dyn.csv"]))
    dynamic = data.draw(st.lists(st.sampled_from(["dyn.csv", "dyn.csv", "dyn_short.csv",
                                                  "dyn_const.csv", "steady.csv"]),
                                 min_size=1, max_size=2))
    argv = ["identify", "--steady", f(steady), "--alpha", data.draw(NAME_LISTS),
            "--scaling", data.draw(st.sampled_from(["none", "minmax"]))]
    for d in dynamic:
        argv += ["--dynamic", f(d)]
    if data.draw(st.booleans()):
        argv += ["--em-order", data.draw(st.sampled_from(["0", "1", "2", "4", "10", "11", "-1",
                                                          "100000", "1e3", "x"]))]
    for option in ("--states", "--inputs", "--outputs"):
        if data.draw(st.integers(0, 3)) == 0:
            argv += [option, data.draw(NAME_LISTS)]
    with tempfile.TemporaryDirectory() as folder:
        out = pathlib.Path(folder) / "m.json"
        out.write_text(SENTINEL)
        status, err = _run_in_process(argv + ["--out", str(out)])
        assert status in (0, 2), (argv, status, err)
        if status == 2:
            error_lines = [line for line in err.splitlines()
                           if line.strip() and not line.startswith(("usage:", " "))]
            assert len(error_lines) == 1 and "Traceback" not in err, (argv, err)
            assert out.read_text() == SENTINEL, f"output replaced on failure: {err!r}"
        else:
            json.loads(out.read_text(), parse_constant=lambda token: pytest.fail(token))
            EMEModel.load(out)


# a few end-to-end cases in a real process: the exit status and stderr as a user sees them
SUBPROCESS_CASES = [
    ["simulate", "--model", "{fmu}", "--input", "{norm}", "--out", "{out}.csv"],
    ["simulate", "--model", str(PRESET), "--input", "{fmu}", "--out", "{out}.csv"],
    ["linearize", "--model", "{norm}", "--out", "{out}.json"],
    ["paths", "path1", "--dt", "0.3", "--out", "{out}.csv"],
]


@pytest.mark.parametrize("argv", SUBPROCESS_CASES, ids=lambda a: " ".join(a[:2]))
def test_cli_subprocess_errors_are_one_line(cli_files, tmp_path, argv):
    names = {"fmu": cli_files / "fmu.fmu", "norm": cli_files / "norm.csv",
             "out": tmp_path / "out"}
    argv = [a.format(**names) for a in argv]
    out = pathlib.Path(argv[-1])
    out.write_text(SENTINEL)
    proc = subprocess.run([sys.executable, "-m", "eme_cosim", *argv], capture_output=True,
                          text=True, timeout=120)
    assert proc.returncode == 2, proc.stderr
    assert proc.stderr.count("\n") == 1 and proc.stderr.startswith("eme-cosim: error: ")
    assert out.read_text() == SENTINEL


def test_errors_are_eme_cosim_errors():
    """The loaders' errors are EmeCosimErrors, which the CLI turns into one line."""
    assert issubclass(InputDataError, EmeCosimError) and issubclass(ModelFileError, EmeCosimError)


# the command lines of issue 15 that crashed, hung or were silently ignored: now refused by
# the bounded arguments (cli/arguments.py) with one line, exit 2, the output left as it was
REFUSED_CLI_LINES = [
    ["paths", "path1", "--dt", "inf"],
    ["paths", "path1", "--dt", "1e308"],
    ["paths", "path12-noise", "--seed", "-1"],
    ["paths", "path1", "--dt", "1e-300"],
    ["simulate", "--model", str(PRESET), "--input", "{norm}", "--backend", "python",
     "--dt-max", "1e-300"],
]


@pytest.mark.parametrize("argv", REFUSED_CLI_LINES, ids=" ".join)
def test_formerly_crashing_cli_lines_are_refused(cli_files, tmp_path, argv):
    argv = [a.format(norm=cli_files / "norm.csv") for a in argv]
    out = tmp_path / "out.csv"
    out.write_text(SENTINEL)
    status, err = _run_in_process(argv + ["--out", str(out)])
    assert status == 2 and err.count("\n") == 1 and "Traceback" not in err
    assert out.read_text() == SENTINEL


def test_metrics_of_a_constant_reference_is_null_with_a_reason(cli_files, tmp_path):
    """R² of a constant reference is undefined: standard JSON with null and the reason."""
    out = tmp_path / "out.json"
    status, err = _run_in_process(["metrics", "--reference", str(cli_files / "const.csv"),
                                   "--candidate", str(cli_files / "const2.csv"),
                                   "--out", str(out)])
    assert status == 0, err
    text = out.read_text()
    assert "Infinity" not in text and "NaN" not in text and "null" in text
    json.loads(text)
