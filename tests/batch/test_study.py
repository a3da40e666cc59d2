"""The study file: validation listing every problem, axes, case expansion."""

import pytest

from eme_cosim.batch.study import load_study
from eme_cosim.cli import main
from eme_cosim.errors import ValidationError

BAD = """
[study]
name = "bad"
reference = "nope"
colour = "blue"

[fmus.ref]
fmu = "missing.fmu"

[fmus.other]
model = "missing.json"
native = "yes"

[scenarios.p3]
kind = "path"
path = "path99"

[scenarios.user]
kind = "csv"
file = "absent.csv"

[axes.empty]
target = "input.noise"
values = []

[axes.backwards]
target = "ref.dt_max"
range = {start = 0.02, stop = 0.01, num = 3}

[axes.nostep]
target = "input.scale.W_f"
range = {start = 0.9, stop = 1.1, step = 0}

[axes.where]
target = "input.speed"
values = [1.0]

[axes.draws]
target = "ref.dt_max"
random = {distribution = "uniform", low = 0.01, high = 0.001, draws = 0}

[metrics]
compare = ["rmse", "wobble"]

[extras]
x = 1
"""

EXPECTED = ["unknown key 'colour'", "unknown key 'extras'", "[study].reference is 'nope'",
            "missing.fmu' does not exist", "missing.json' does not exist",
            "[fmus.other].native is 'yes'", "[scenarios.p3].path is 'path99'",
            "absent.csv' does not exist", "[axes.empty].values is []",
            "[axes.backwards].range start 0.02 and stop 0.01",
            "[axes.nostep].range.step is 0", "[axes.where].target is 'input.speed'",
            "[axes.draws].random.draws is 0", "[axes.draws].random.seed is None",
            "[axes.draws].random low 0.01 and high 0.001",
            "[metrics].compare is"]


def test_every_problem_is_listed_at_once(tmp_path):
    path = tmp_path / "bad.toml"
    path.write_text(BAD)
    with pytest.raises(ValidationError) as info:
        load_study(path)
    text = str(info.value)
    for expected in EXPECTED:
        assert expected in text, expected
    assert len(info.value.problems) == len(EXPECTED)
    assert text.startswith(f"study file {str(path)!r}: {len(EXPECTED)} problem(s): ")


#: The problems the issue names: unknown keys, missing FMUs, empty axes, bad ranges.
BAD_CLI = """
[study]
colour = "blue"
[fmus.ref]
fmu = "missing.fmu"
[scenarios.p3]
kind = "path"
path = "path3"
[axes.empty]
target = "input.noise"
values = []
[axes.backwards]
target = "ref.dt_max"
range = {start = 0.02, stop = 0.01, num = 3}
"""
EXPECTED_CLI = ["5 problem(s)", "[study]: unknown key 'colour'", "[fmus.ref].fmu: 'missing.fmu' "
                "does not exist", "[axes.empty].values is []", "[axes.backwards].range start "
                "0.02 and stop 0.01", "[axes.backwards].range: expected exactly one of num"]


def test_cli_refuses_a_bad_study_with_one_line_and_writes_nothing(tmp_path, capsys):
    path = tmp_path / "bad.toml"
    path.write_text(BAD_CLI.replace("num = 3", "num = 3, step = 1"))
    out = tmp_path / "out"
    assert main(["batch", str(path), "--out", str(out), "--scheduler", "serial"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("eme-cosim: error: ")
    for expected in EXPECTED_CLI:
        assert expected in err, expected
    assert not out.exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bad.toml"]


def test_invalid_toml_and_missing_sections(tmp_path):
    path = tmp_path / "s.toml"
    path.write_text("[study\n")
    with pytest.raises(ValidationError, match="is not valid TOML"):
        load_study(path)
    path.write_text("[study]\nname = 'x'\n")
    with pytest.raises(ValidationError) as info:
        load_study(path)
    assert "[fmus] is missing or empty" in str(info.value)
    assert "[scenarios] is missing or empty" in str(info.value)


def test_unknown_parameter_and_output_are_refused_against_the_fmus(write_study, tmp_path):
    from eme_cosim.batch.runner import build_fmus, make_job

    text = write_study().read_text()
    text = text.replace('target = "cand.dt_max"', 'target = "cand.k_zz99"')
    text = text.replace('final = ["n_HC"]', 'final = ["n_HCX"]')
    path = tmp_path / "params.toml"
    path.write_text(text)
    study = load_study(path)
    with pytest.raises(ValidationError) as info:
        make_job(study, build_fmus(study, tmp_path / "built"))
    assert "cand has no Real parameter 'k_zz99'" in str(info.value)
    assert "[metrics].final: no FMU has the output 'n_HCX'" in str(info.value)
    assert main(["batch", str(path), "--out", str(tmp_path / "o"), "--scheduler",
                 "serial"]) == 2
    assert not (tmp_path / "o").exists()


def test_axes_ranges_draws_and_case_order(write_study, tmp_path):
    text = write_study().read_text() + """
[axes.grid]
target = "input.seed"
range = {start = 3, stop = 7, step = 2}

[axes.lin]
target = "ref.dt_max"
range = {start = 0.005, stop = 0.01, num = 3}

[axes.mc]
target = "input.scale.A_n"
random = {distribution = "normal", mean = 1.0, std = 0.01, draws = 4, seed = 7}
"""
    path = tmp_path / "axes.toml"
    path.write_text(text)
    study = load_study(path)
    axes = {a.name: a.values for a in study.axes}
    assert axes["grid"] == (3, 5, 7)
    assert axes["lin"] == (0.005, 0.0075, 0.01)
    import numpy as np
    assert axes["mc"] == tuple(np.random.default_rng(7).normal(1.0, 0.01, 4))
    assert study.n_cases == 2 * 2 * 2 * 2 * 3 * 3 * 4
    cases = list(study.cases())
    assert len(cases) == study.n_cases == len({c for c, _ in cases})
    first, second = cases[0][1], cases[1][1]
    # the last axis varies fastest; the scenario (first axis) slowest
    assert first["scenario"] == "p3" and first["mc"] == axes["mc"][0]
    assert second["mc"] == axes["mc"][1] and second["lin"] == first["lin"]
    assert cases[-1][1]["scenario"] == "p12"
    assert load_study(path).digest == study.digest
