"""End-to-end side-by-side validation, checked against an independent computation."""

import base64
import csv
import json
import math
import zipfile
from xml.etree import ElementTree as ET

import numpy as np
import pytest

from drive import run_fmpy
from eme_cosim.cosim.report import write_report
from eme_cosim.cosim.sidebyside import communication_grid, run_side_by_side
from eme_cosim.data.paths import standard_path
from eme_cosim.data.table import Table
from eme_cosim.errors import InputDataError

DURATION_S = 15.0
STEP_S = 0.01
REL_TOL = 1e-12


def _short_table():
    table = standard_path("path12", STEP_S)
    keep = table["time"] <= DURATION_S + 1e-9
    return Table((k, np.asarray(v)[keep]) for k, v in table.items())


def _ranges_from_xml(fmu_path):
    """norm.X.low/high straight from the modelDescription (not through the harness code)."""
    with zipfile.ZipFile(fmu_path) as zf:
        root = ET.fromstring(zf.read("modelDescription.xml"))
    found = {}
    for sv in root.iter("ScalarVariable"):
        parts = sv.get("name").split(".")
        if parts[0] == "norm":
            found.setdefault(parts[1], {})[parts[2]] = float(sv.find("Real").get("start"))
    return {k: (v["low"], v["high"]) for k, v in found.items()}


def _read_csv(path):
    with open(path) as handle:
        rows = list(csv.reader(handle))
    return {name: np.array([float(r[j]) for r in rows[1:]]) for j, name in enumerate(rows[0])}


def _plateau_ends(time_s, wf, an):
    ends, start = [], 0
    for k in range(1, len(time_s) + 1):
        if k == len(time_s) or wf[k] != wf[start] or an[k] != an[start]:
            if time_s[k - 1] - time_s[start] >= 1.0:
                ends.append(k - 1)
            start = k
    return ends


def _independent_metrics(ref, cand, ends):
    err = cand - ref
    sse = float(np.sum(err ** 2))
    sst = float(np.sum((ref - ref.mean()) ** 2))
    return {"sse": sse, "rmse": math.sqrt(sse / len(ref)), "r2": 1 - sse / sst,
            "max_abs": float(np.max(np.abs(err))),
            "fit_percent": 100 * (1 - math.sqrt(sse) / math.sqrt(sst)),
            "plateau_errors": [float(err[i]) for i in ends]}


@pytest.fixture(scope="module")
def report(tmp_path_factory, ncl_fmu, preset_fmus, synthetic_fmu):
    out = tmp_path_factory.mktemp("report")
    candidates = [r.path for r in preset_fmus.values()] + [synthetic_fmu.path]
    result = run_side_by_side(ncl_fmu.path, candidates, _short_table(), STEP_S)
    metrics = write_report(result, out, title="test report")
    return out, metrics, result


@pytest.mark.slow
def test_report_files_exist(report):
    out, _, _ = report
    for name in ("timeseries.csv", "metrics.json", "metrics.csv", "index.html", "fmu_log.txt",
                 "inputs.png", "plot_n_HC.png", "plot_n_LC.png", "plot_EPR.png"):
        assert (out / name).is_file(), name
        assert name == "fmu_log.txt" or (out / name).stat().st_size > 0, name


@pytest.mark.slow
def test_metrics_match_an_independent_computation(report, ncl_fmu):
    out, _, _ = report
    metrics = json.loads((out / "metrics.json").read_text())
    series = _read_csv(out / "timeseries.csv")
    ranges = _ranges_from_xml(ncl_fmu.path)
    ref_name = ncl_fmu.path.stem
    ends = _plateau_ends(series["time"], series["W_f"], series["A_n"])
    assert len(ends) == 2  # 0-10 s and the 5 s from 10 s to the end
    assert set(metrics["candidates"]) == {"paper_nhc_an", "paper_wf_an", "synthetic"}
    for name, entry in metrics["candidates"].items():
        assert set(entry["outputs"]) == {"n_HC", "n_LC", "EPR"}
        for output, got in entry["outputs"].items():
            lo, hi = ranges[output]
            ref = (series[f"{ref_name}.{output}"] - lo) / (hi - lo)
            if f"{name}.{output}" in series:  # physical candidate: the reference's ranges
                cand = (series[f"{name}.{output}"] - lo) / (hi - lo)
            else:  # normalised-only candidate (paper preset)
                cand = series[f"{name}.{output}_norm"]
            expected = _independent_metrics(ref, cand, ends)
            for key in ("sse", "rmse", "r2", "max_abs", "fit_percent"):
                assert got[key] == pytest.approx(expected[key], rel=REL_TOL, abs=1e-14), \
                    (name, output, key)
            assert got["plateau_errors"] == pytest.approx(expected["plateau_errors"],
                                                          rel=REL_TOL, abs=1e-14)


@pytest.mark.slow
def test_timing_and_csv_agree_with_json(report):
    out, metrics, result = report
    duration = result.time_s[-1] - result.time_s[0]
    entries = [metrics["reference"], *metrics["candidates"].values()]
    for entry in entries:
        assert entry["wall_s"] > 0
        assert entry["realtime_factor"] == pytest.approx(duration / entry["wall_s"])
    rows = list(csv.DictReader(open(out / "metrics.csv")))
    assert rows[0]["role"] == "reference"
    cand_rows = [r for r in rows if r["role"] == "candidate"]
    assert len(cand_rows) == 9
    for row in cand_rows:
        m = metrics["candidates"][row["fmu"]]["outputs"][row["output"]]
        assert float(row["rmse"]) == m["rmse"] and float(row["sse"]) == m["sse"]
        assert [float(v) for v in row["plateau_errors"].split(";")] == m["plateau_errors"]


@pytest.mark.slow
def test_lockstep_outputs_equal_a_single_fmu_run(report, preset_fmus):
    out, _, _ = report
    series = _read_csv(out / "timeseries.csv")
    alone = run_fmpy(preset_fmus["paper_wf_an"].path,
                     {"W_f_norm": (series["W_f"] - 1.5906) / (2.4060 - 1.5906),
                      "A_n_norm": (series["A_n"] - 0.2577) / (0.3144 - 0.2577)},
                     ["n_HC_norm", "EPR_norm"], STEP_S)
    assert np.max(np.abs(alone[:, 0] - series["paper_wf_an.n_HC_norm"])) <= 1e-12
    assert np.max(np.abs(alone[:, 1] - series["paper_wf_an.EPR_norm"])) <= 1e-12


@pytest.mark.slow
def test_html_report_is_self_contained(report):
    out, metrics, _ = report
    text = (out / "index.html").read_text()
    images = text.count('src="data:image/png;base64,')
    assert images == 7  # inputs + three outputs + three bands
    assert "http://" not in text and "https://" not in text and "<script" not in text
    start = text.index('src="data:image/png;base64,') + len('src="data:image/png;base64,')
    data = base64.b64decode(text[start:text.index('"', start)])
    assert data[:8] == b"\x89PNG\r\n\x1a\n"
    rmse = metrics["candidates"]["paper_wf_an"]["outputs"]["n_HC"]["rmse"]
    assert f"{rmse:.4g}" in text


def test_communication_grid_holds_rows():
    table = Table(time=np.array([0.0, 1.0, 2.5]), W_f=np.array([1.6, 2.0, 2.2]),
                  A_n=np.array([0.26, 0.27, 0.28]))
    grid, inputs = communication_grid(table, 0.5)
    assert grid.tolist() == [0.0, 0.5, 1.0, 1.5, 2.0, 2.5]
    assert inputs["W_f"].tolist() == [1.6, 1.6, 2.0, 2.0, 2.0, 2.2]
    with pytest.raises(InputDataError, match="communication step"):
        communication_grid(table, 0.0)


def test_duplicate_candidate_names_are_refused(synthetic_fmu):
    with pytest.raises(InputDataError, match="repeat"):
        run_side_by_side(synthetic_fmu.path, [synthetic_fmu.path], _short_table(), STEP_S)


def test_a_refused_step_names_the_fmu_and_its_message(synthetic_fmu, preset_fmus):
    from eme_cosim.cosim.runner import StepRejected
    table = Table(time=np.array([0.0, 0.05, 0.1]), W_f=np.array([2.0, float("nan"), 2.0]),
                  A_n=np.array([0.28, 0.28, 0.28]))
    with pytest.raises(StepRejected) as info:
        run_side_by_side(synthetic_fmu.path, [preset_fmus["paper_wf_an"].path], table, 0.05)
    text = str(info.value)
    assert "synthetic.fmu" in text and "t=0.05" in text and "W_f = nan" in text


def test_normalised_inputs_need_ranges_from_an_fmu(preset_fmus):
    """Two presets: no FMU carries the input ranges, and the harness does not guess them."""
    table = Table(time=np.array([0.0, 1.0]), W_f=np.array([2.0, 2.0]),
                  A_n=np.array([0.28, 0.28]))
    with pytest.raises(InputDataError, match="no FMU carries the range of W_f"):
        run_side_by_side(preset_fmus["paper_nhc_an"].path, [preset_fmus["paper_wf_an"].path],
                         table, 0.5)


def test_normalised_outputs_prefer_the_reference_ranges():
    from eme_cosim.cosim.compare import compared_outputs
    from eme_cosim.cosim.sidebyside import FmuRun
    ref = FmuRun("ref", "ref.fmu", {"n_HC": np.array([10.0, 20.0]),
                                    "n_HC_norm": np.array([0.0, 1.0]),
                                    "alpha_n_HC_norm": np.array([0.0, 1.0])},
                 {}, {"n_HC": (10.0, 20.0)}, 1.0, 1.0, [])
    physical = FmuRun("c1", "c1.fmu", {"n_HC": np.array([15.0, 20.0]),
                                       "n_HC_norm": np.array([9.0, 9.0])},
                      {}, {"n_HC": (0.0, 100.0)}, 1.0, 1.0, [])
    normalised = FmuRun("c2", "c2.fmu", {"n_HC_norm": np.array([0.25, 0.75])}, {}, {}, 1.0,
                        1.0, [])
    [p] = compared_outputs(ref, physical)
    assert p.name == "n_HC" and p.candidate.tolist() == [0.5, 1.0]
    assert p.reference.tolist() == [0.0, 1.0]
    [p] = compared_outputs(ref, normalised)
    assert p.candidate.tolist() == [0.25, 0.75]
    assert [c.name for c in compared_outputs(ref, ref)] == ["n_HC"]


# --- report placement and standard JSON (issue 15), on a synthetic run (no FMU needed) -----
def _synthetic_result(constant=False):
    from eme_cosim.cosim.sidebyside import FmuRun, SideBySide

    t = np.arange(0.0, 3.0, 0.5)
    ref_y = np.full(t.size, 0.4) if constant else np.linspace(0.1, 0.9, t.size)
    ref = FmuRun("ref", "ref.fmu", {"n_HC_norm": ref_y}, {"n_HC_norm": "1"},
                 {"n_HC": (0.0, 2.0)}, 0.1, 30.0, [])
    cand = FmuRun("cand", "cand.fmu", {"n_HC": 2.0 * ref_y + 0.02}, {"n_HC": "rpm"}, {},
                  0.0, None, [(1, "a warning")])
    return SideBySide(t, {"W_f": np.full(t.size, 1.0), "A_n": np.full(t.size, 0.2)}, 0.5, ref,
                      [cand])


def test_a_report_folder_not_written_by_us_is_refused_untouched(tmp_path):
    from eme_cosim.data.atomic import OutputRefused

    out = tmp_path / "r"
    out.mkdir()
    (out / "notes.txt").write_text("mine")
    with pytest.raises(OutputRefused, match="not written by eme-cosim"):
        write_report(_synthetic_result(), out)
    assert [p.name for p in out.iterdir()] == ["notes.txt"]
    assert [p.name for p in tmp_path.iterdir()] == ["r"]


def test_a_previous_report_is_replaced_whole_never_mixed(tmp_path):
    from eme_cosim.data.atomic import OUTPUT_MARKER

    out = tmp_path / "r"
    write_report(_synthetic_result(), out)
    (out / "stale_from_an_older_run.png").write_bytes(b"x")
    write_report(_synthetic_result(), out)
    names = sorted(p.name for p in out.iterdir())
    assert "stale_from_an_older_run.png" not in names
    assert {OUTPUT_MARKER, "metrics.json", "metrics.csv", "index.html", "fmu_log.txt",
            "timeseries.csv"} <= set(names)
    assert [p.name for p in tmp_path.iterdir()] == ["r"]


def test_a_failing_report_leaves_the_previous_one(tmp_path, monkeypatch):
    import eme_cosim.report.plots as plots

    out = tmp_path / "r"
    write_report(_synthetic_result(), out)
    before = {p.name: p.read_bytes() for p in out.iterdir()}

    def fail(*args, **kwargs):
        raise RuntimeError("plotting failed")

    monkeypatch.setattr(plots, "plot_side_by_side", fail)
    with pytest.raises(RuntimeError, match="plotting failed"):
        write_report(_synthetic_result(), out)
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before
    assert [p.name for p in tmp_path.iterdir()] == ["r"]


def test_undefined_metrics_are_null_with_a_reason_in_every_file(tmp_path):
    from eme_cosim.eme.metrics import CONSTANT_REFERENCE

    out = tmp_path / "r"
    metrics = write_report(_synthetic_result(constant=True), out)

    def refuse(token):
        raise AssertionError(f"non-standard JSON token {token}")
    data = json.loads((out / "metrics.json").read_text(), parse_constant=refuse)
    entry = data["candidates"]["cand"]
    assert entry["outputs"]["n_HC"]["r2"] is None
    assert entry["outputs"]["n_HC"]["undefined"]["r2"] == CONSTANT_REFERENCE
    assert entry["realtime_factor"] is None           # no wall time measured
    assert data == json.loads(json.dumps(metrics))
    rows = list(csv.DictReader((out / "metrics.csv").open()))
    cand = [r for r in rows if r["role"] == "candidate"][0]
    assert cand["r2"] == "" and cand["fit_percent"] == "" and cand["realtime_factor"] == ""
    assert float(cand["max_abs"]) == pytest.approx(0.01, abs=1e-15)
    assert "undefined" in (out / "index.html").read_text()


def test_communication_points_are_bounded():
    from eme_cosim.cosim.sidebyside import MAX_COMMUNICATION_POINTS

    table = Table(time=np.array([0.0, 1e9]), W_f=np.array([1.0, 1.0]), A_n=np.array([0.2, 0.2]))
    # before issue 15: numpy tried to allocate 745 GiB
    with pytest.raises(InputDataError, match=f"at most {MAX_COMMUNICATION_POINTS}"):
        communication_grid(table, 0.01)


def test_a_file_that_is_not_an_fmu_is_a_data_error(tmp_path, toy_fmus):
    junk = tmp_path / "junk.fmu"
    junk.write_text("junk")
    table = Table(time=np.array([0.0, 1.0]), W_f=np.array([2.0, 2.0]), A_n=np.array([0.28, 0.28]))
    # before: zipfile.BadZipFile escaped (a traceback from eme-cosim validate)
    with pytest.raises(InputDataError, match="junk.fmu: not a valid FMI 2.0 FMU: File is not a"):
        run_side_by_side(junk, [toy_fmus["toy_a"]], table, 0.5)
    no_xml = tmp_path / "empty.fmu"
    import zipfile as _zip
    with _zip.ZipFile(no_xml, "w") as zf:
        zf.writestr("readme.txt", "no model description")
    with pytest.raises(InputDataError, match="empty.fmu: not a valid FMI 2.0 FMU"):
        run_side_by_side(no_xml, [toy_fmus["toy_a"]], table, 0.5)
