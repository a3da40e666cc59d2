"""Standard input paths: lengths, ranges, plateaus, determinism."""

import numpy as np
import pytest

from eme_cosim.data.paths import (PATH_NAMES, halton, normalised_path,
                                  plateau_end_indices, standard_path)
from eme_cosim.data.scaling import PAPER_INPUT_RANGES
from eme_cosim.errors import InputDataError


@pytest.mark.parametrize("name,duration", [("path1", 90), ("path2", 90), ("path12", 180),
                                           ("pathnew", 180), ("pathnew2", 180), ("path3", 100),
                                           ("path12-noise", 180)])
def test_duration_and_sampling(name, duration):
    t, wf, an = normalised_path(name)
    assert t[0] == 0.0
    assert t[-1] == pytest.approx(duration, abs=1e-9)
    assert np.allclose(np.diff(t), 0.01)
    assert wf.shape == an.shape == t.shape


def test_path1_is_the_diagonal_staircase():
    t, wf, an = normalised_path("path1")
    assert np.array_equal(wf, an)
    assert set(np.round(wf, 12)) == {k / 8 for k in range(9)}
    ends = plateau_end_indices(t, wf, an)
    assert len(ends) == 9
    assert t[ends[0]] == pytest.approx(9.99)


def test_path12_is_path1_then_path2():
    _, wf1, an1 = normalised_path("path1")
    _, wf2, an2 = normalised_path("path2")
    _, wf, an = normalised_path("path12")
    assert np.array_equal(wf[:9000], wf1[:9000])
    assert np.array_equal(an[9000:], an2)
    assert np.allclose(wf2 + an2, 1.0)


def test_physical_ranges_are_the_papers():
    table = standard_path("path12")
    assert table["W_f"].min() == pytest.approx(PAPER_INPUT_RANGES["W_f"][0])
    assert table["W_f"].max() == pytest.approx(PAPER_INPUT_RANGES["W_f"][1])
    assert table["A_n"].min() == pytest.approx(PAPER_INPUT_RANGES["A_n"][0])
    assert table["A_n"].max() == pytest.approx(PAPER_INPUT_RANGES["A_n"][1])


def test_noise_is_seeded_and_sized():
    _, wf_a, _ = normalised_path("path12-noise", seed=3, noise=0.02)
    _, wf_b, _ = normalised_path("path12-noise", seed=3, noise=0.02)
    _, wf_c, _ = normalised_path("path12-noise", seed=4, noise=0.02)
    _, wf_clean, _ = normalised_path("path12")
    assert np.array_equal(wf_a, wf_b)
    assert not np.array_equal(wf_a, wf_c)
    assert np.std(wf_a - wf_clean) == pytest.approx(0.02, rel=0.03)


def test_halton_first_terms():
    assert [halton(i, 2) for i in range(1, 5)] == [0.5, 0.25, 0.75, 0.125]
    assert halton(1, 3) == pytest.approx(1 / 3)
    assert halton(2, 3) == pytest.approx(2 / 3)


def test_pathnew_and_path3_stay_in_the_rectangle_and_differ_from_diagonals():
    for name in ("pathnew", "pathnew2", "path3"):
        _, wf, an = normalised_path(name)
        assert wf.min() >= 0 and wf.max() <= 1 and an.min() >= 0 and an.max() <= 1
        off_diag = np.minimum(np.abs(wf - an), np.abs(wf + an - 1))
        assert off_diag.max() > 0.2


def test_pathnew2_continues_pathnew_and_shares_no_point_with_path3():
    t, wf, an = normalised_path("pathnew2")
    ends = plateau_end_indices(t, wf, an)
    points = {(round(float(wf[k]), 12), round(float(an[k]), 12)) for k in ends}
    assert len(ends) == 18 and (0.0, 0.0) in points
    assert (round(halton(18, 2), 12), round(halton(18, 3), 12)) in points
    _, wf1, an1 = normalised_path("pathnew")
    first = set(zip(np.round(wf1, 12), np.round(an1, 12)))
    assert points & first == {(0.0, 0.0)}       # new plateaus, the start corner only shared
    _, wf3, an3 = normalised_path("path3")      # path3 stays a validation path
    assert not points & set(zip(np.round(wf3, 12), np.round(an3, 12)))


@pytest.mark.parametrize("kwargs", [dict(name="nope"), dict(name="path1", dt_s=0.03),
                                    dict(name="path12-noise", noise=-1.0)])
def test_bad_arguments_raise(kwargs):
    with pytest.raises(InputDataError):
        normalised_path(**kwargs)


def test_all_names_listed():
    assert set(PATH_NAMES) == {"path1", "path2", "path12", "pathnew", "pathnew2", "path3",
                               "path12-noise"}


def test_read_input_path_reads_what_paths_writes_and_refuses_other_encodings(tmp_path):
    from eme_cosim.data.paths import read_input_path, standard_path
    from eme_cosim.data.table import write_table
    from eme_cosim.errors import InputDataError
    path = tmp_path / "p.csv"
    write_table(path, standard_path("path3", dt_s=0.5))
    table = read_input_path(path)
    assert list(table) == ["time", "W_f", "A_n"] and table.n_rows == 201
    path.write_bytes(path.read_text().encode("utf-16"))
    with pytest.raises(InputDataError, match="not UTF-8 text"):
        read_input_path(path)
    path.write_text("time,W_f,A_n,W_f\n0,2,0.3,2\n")
    with pytest.raises(InputDataError, match="W_f repeated"):
        read_input_path(path)


def _groups(table):
    """The local fit's grouping of a local-steps record (normalised, unit spans)."""
    from eme_cosim.eme.local_fit import local_groups
    inputs = np.column_stack([(table[n] - PAPER_INPUT_RANGES[n][0])
                              / (PAPER_INPUT_RANGES[n][1] - PAPER_INPUT_RANGES[n][0])
                              for n in ("W_f", "A_n")])
    return local_groups(table["time"], inputs, np.ones(2), "test")


def test_a_segment_too_short_for_base_moves_is_refused_up_front():
    """Base points are visited 5 spacings apart on 11 points: a segment 0.21 long moves by
    0.105 (above the local fit's smallest base move, 0.1) and is grouped into its 11 base
    points; one 0.2 long (a move of 0.1 less round-off, which the fit refuses as neither local
    nor a base move) or shorter is refused here."""
    from eme_cosim.data.paths import local_steps_path
    from eme_cosim.eme.local_fit import BASE_MOVE_MIN
    table = local_steps_path(segment=[0.1, 0.5, 0.31, 0.5], hold_s=0.5)
    assert _groups(table).max() + 1 == 11
    for short in ([0.1, 0.5, 0.3, 0.5], [0.1, 0.5, 0.29, 0.5], [0.4, 0.4, 0.4, 0.4],
                  [0.5, 0.1, 0.5, 0.2]):
        with pytest.raises(InputDataError, match=rf"segment is .*; expected base moves of at "
                                                 rf"least {BASE_MOVE_MIN}.*at least 0.2 long"):
            local_steps_path(segment=short, hold_s=0.5)
    with pytest.raises(InputDataError, match="at least 0.1 long"):   # 2 points: 1 spacing
        local_steps_path(segment=[0.1, 0.5, 0.19, 0.5], segment_points=2, hold_s=0.5)
    table = local_steps_path(segment=[0.1, 0.5, 0.1, 0.61], segment_points=2, hold_s=0.5)
    assert _groups(table).max() + 1 == 2


def test_segment_points_without_segment_is_refused(tmp_path, capsys):
    from eme_cosim.cli import main
    out = tmp_path / "x.csv"
    assert main(["paths", "local-steps", "--out", str(out), "--segment-points", "5"]) == 2
    err = capsys.readouterr().err.strip()
    assert "--segment-points" in err and "--segment" in err and len(err.splitlines()) == 1
    assert not out.exists()
