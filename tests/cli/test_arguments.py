"""Bounded numeric options, one-line usage errors and capped messages (issue 15).

Every argument line of the issue that gave a traceback, a hang or a silent no-op is a usage
error now: exit status 2, one line on stderr naming the option and its range, nothing
written, before any work starts.
"""

import pytest

from eme_cosim.cli import build_parser, main
from eme_cosim.cli import arguments


def _run(capsys, argv):
    status = main([str(a) for a in argv])
    captured = capsys.readouterr()
    return status, captured.out, captured.err


# (argv without --out, the option that must be named); the files need not exist: the
# arguments are refused before anything is read
BAD_LINES = [
    (["paths", "path12", "--dt", "inf"], "--dt"),
    (["paths", "path12", "--dt", "1e308"], "--dt"),
    (["paths", "path12", "--dt", "1e-300"], "--dt"),
    (["paths", "path12", "--dt", "1e-320"], "--dt"),
    (["paths", "path12", "--dt", "nan"], "--dt"),
    (["paths", "path12-noise", "--seed", "-1"], "--seed"),
    (["paths", "path12-noise", "--noise", "-0.1"], "--noise"),
    (["validate", "--reference", "r.fmu", "--candidate", "c.fmu", "--path", "path12",
      "--step", "1e-300"], "--step"),
    (["validate", "--reference", "r.fmu", "--candidate", "c.fmu", "--path", "path12",
      "--step", "inf"], "--step"),
    (["identify", "--steady", "s.csv", "--dynamic", "d.csv", "--alpha", "W_f,A_n",
      "--em-order", "-1"], "--em-order"),
    (["identify", "--steady", "s.csv", "--dynamic", "d.csv", "--alpha", "W_f,A_n",
      "--em-order", "100000"], "--em-order"),
    (["identify", "--steady", "s.csv", "--dynamic", "d.csv", "--alpha", "W_f,A_n",
      "--derivative-window", "0"], "--derivative-window"),
    (["identify", "--steady", "s.csv", "--dynamic", "d.csv", "--alpha", "W_f,A_n",
      "--derivative-degree", "0"], "--derivative-degree"),
    (["simulate", "--model", "m.json", "--input", "i.csv", "--dt-max", "1e-300"], "--dt-max"),
    (["simulate", "--model", "m.json", "--input", "i.csv", "--dt-max", "1e-7"], "--dt-max"),
    (["ncl", "simulate", "--input", "i.csv", "--dt", "1e-12"], "--dt"),
    (["ncl", "steady", "--wf-levels", "100000"], "--wf-levels"),
    (["ncl", "steady", "--an-levels", "1"], "--an-levels"),
    (["export", "--model", "m.json", "--dt", "1e-300"], "--dt"),
    (["export-ncl", "--dt", "0"], "--dt"),
]


@pytest.mark.parametrize("argv, option", BAD_LINES, ids=[" ".join(a[-2:]) for a, _ in BAD_LINES])
def test_absurd_values_are_one_line_usage_errors(tmp_path, capsys, argv, option):
    out = tmp_path / "out.x"
    status, text, err = _run(capsys, argv + ["--out", out])
    assert status == 2 and text == ""
    assert err.count("\n") == 1 and err.startswith("eme-cosim: error: ")
    assert f"argument {option}" in err and "expected" in err and "Traceback" not in err
    assert not out.exists()


def test_the_message_states_the_range_and_the_help_shows_it(capsys):
    status, _, err = _run(capsys, ["paths", "path12", "--dt", "1e-300", "--out", "x.csv"])
    lo, hi = arguments.PATH_DT_S
    assert status == 2 and f"expected {lo:g}..{hi:g} s" in err
    # every bounded option of every command states its range in --help
    parser = build_parser()
    seen = 0
    stack = [parser]
    while stack:
        p = stack.pop()
        for action in p._actions:
            if isinstance(action.type, arguments.Bounded):
                assert f"[range {action.type.range_text}]" in action.help
                seen += 1
            if getattr(action, "choices", None) and isinstance(action.choices, dict):
                stack.extend(action.choices.values())
    assert seen >= 15


def test_a_valid_bounded_value_is_parsed_to_its_type():
    checked = arguments.Bounded(int, 2, 100)
    assert checked("100") == 100 and isinstance(checked("7"), int)
    with pytest.raises(Exception, match="is not an integer"):
        checked("2.5")
    f = arguments.Bounded(float, 1e-3, 10.0, "s")
    assert f("1e-3") == 1e-3 and f.range_text == "0.001..10 s"


def test_argparse_errors_are_one_line(capsys):
    status, _, err = _run(capsys, ["simulate", "--model", "m.json"])
    assert status == 2 and err.count("\n") == 1
    assert "the following arguments are required: --input, --out" in err
    status, _, err = _run(capsys, ["no-such-command"])
    assert status == 2 and err.count("\n") == 1 and "invalid choice" in err


def test_help_still_exits_0(capsys):
    assert main(["paths", "--help"]) == 0
    assert "[range 0.001..10 s]" in capsys.readouterr().out


def test_hostile_values_are_shown_short(capsys):
    status, _, err = _run(capsys, ["paths", "path12", "--dt", "9" * 100000, "--out", "x.csv"])
    assert status == 2 and len(err) < 400


def test_error_messages_are_capped_and_free_of_numpy_reprs():
    text = arguments.one_line("value np.float64(100.0) at np.int64(3)\nrow" + "x" * 10 ** 7)
    assert text.startswith("value 100.0 at 3 row")
    assert len(text) < arguments.MAX_MESSAGE + 100 and text.endswith("characters cut)")


# (argv with a file that does not exist, the option whose file it is)
MISSING_FILES = [
    (["envelope", "--out", "{tmp}/rep", "--corrected", "{tmp}/none.json"], "--corrected"),
    (["envelope", "--out", "{tmp}/rep", "--family", "{tmp}/none.json"], "--family"),
    (["simulate", "--model", "{tmp}/none.json", "--input", "{tmp}/none.csv", "--out",
      "{tmp}/r.csv"], "--model"),
    (["show", "{tmp}/none.json"], "MODEL"),
    (["ncl", "simulate", "--input", "{tmp}/none.csv", "--out", "{tmp}/r.csv"], "--input"),
    (["identify", "--steady", "{tmp}/none.csv", "--dynamic", "{tmp}/d.csv", "--alpha",
      "W_f,A_n", "--out", "{tmp}/m.json"], "--steady"),
]


@pytest.mark.parametrize("argv,option", MISSING_FILES, ids=[" ".join(a[:2]) + " " + o
                                                             for a, o in MISSING_FILES])
def test_a_missing_file_names_its_option(capsys, tmp_path, argv, option):
    """A file that cannot be opened is one line naming the option it was given to, the path
    and what the system said (before, only the path and the system's words)."""
    status, out, err = _run(capsys, [a.format(tmp=tmp_path) for a in argv])
    missing = next(a.format(tmp=tmp_path) for a in argv if "none." in a)
    assert status == 2 and out == ""
    assert err.startswith(f"eme-cosim: error: {option}: ") and missing in err, err
    assert err.count("\n") == 1
