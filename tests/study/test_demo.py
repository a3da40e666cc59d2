"""End to end: ``eme-cosim demo --fast`` produces every artefact, its report agrees with its
metrics.json, and the report renders in a real headless browser."""

import html.parser
import json
import shutil
import subprocess
import sys

import pytest

from eme_cosim.report.html import number, r2_number
from eme_cosim.study.context import NCL_PATHS, TABLE3_CASES
from eme_cosim.study.identification import case_label

from . import chromium_check

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def demo_dir(tmp_path_factory):
    out = tmp_path_factory.mktemp("demo")
    proc = subprocess.run([sys.executable, "-m", "eme_cosim", "demo", "--fast", "--quiet",
                           "--out", str(out)], capture_output=True, text=True, timeout=900)
    assert proc.returncode == 0, proc.stderr[-3000:]
    return out


class _Tables(html.parser.HTMLParser):
    """Every table row of a page as a list of cell texts."""

    def __init__(self):
        super().__init__()
        self.rows, self._row, self._cell = [], None, None

    def handle_starttag(self, tag, attrs):
        if tag == "tr":
            self._row = []
        elif tag in ("td", "th") and self._row is not None:
            self._cell = ""

    def handle_endtag(self, tag):
        if tag in ("td", "th") and self._cell is not None:
            self._row.append(self._cell.strip())
            self._cell = None
        elif tag == "tr" and self._row is not None:
            self.rows.append(self._row)
            self._row = None

    def handle_data(self, data):
        if self._cell is not None:
            self._cell += data


def _report_rows(demo_dir):
    parser = _Tables()
    parser.feed((demo_dir / "index.html").read_text())
    return parser.rows


def test_every_artefact_exists(demo_dir):
    expected = ["index.html", "metrics.json", "data/steady.csv"]
    expected += [f"data/{p}_ncl.csv" for p in NCL_PATHS]
    expected += [f"models/{case_label(*c)}.json" for c in TABLE3_CASES]
    expected += ["fmus/NCL.fmu", "fmus/EME_path12_nHC-An.fmu", "fmus/EME_path12_Wf-An.fmu"]
    if shutil.which("cc") or shutil.which("gcc"):
        expected += ["fmus/EME_path12_nHC-An_native.fmu", "fmus/EME_path12_Wf-An_native.fmu"]
    for path in ("path12", "path3"):
        expected += [f"cosim/{path}/{f}" for f in ("timeseries.csv", "metrics.json",
                                                   "metrics.csv", "index.html")]
    expected += [f"figures/steady_{o}.png" for o in ("n_HC", "n_LC", "EPR")]
    expected += [f"figures/eig_{a}.png" for a in ("n_HC_A_n", "W_f_A_n")]
    expected += ["figures/methods_eig_error.png"]
    expected += [f"figures/fig{k}_{p}_{o}.png" for k, p in (("9", "path12"), ("13", "path12"),
                                                             ("16", "path3"))
                 for o in ("n_HC", "n_LC", "EPR")]
    expected += [".eme-cosim-output"]       # the marker that lets a later run replace it
    missing = [name for name in expected if not (demo_dir / name).is_file()]
    assert not missing
    # built in a temporary sibling and renamed: nothing of it is left beside the report
    assert not [p for p in demo_dir.parent.iterdir() if p.name.startswith(f".{demo_dir.name}.")]


def test_metrics_json_is_standard_json(demo_dir):
    def refuse(token):
        raise AssertionError(f"non-standard JSON token {token}")
    for path in [demo_dir / "metrics.json", *demo_dir.glob("cosim/*/metrics.json")]:
        json.loads(path.read_text(), parse_constant=refuse)
        assert ".part" not in path.read_text()      # no path into the temporary run folder


def test_report_table3_agrees_with_metrics_json(demo_dir):
    metrics = json.loads((demo_dir / "metrics.json").read_text())
    rows = _report_rows(demo_dir)
    table3 = metrics["validation"]["table3"]
    assert len(table3) == 12  # 4 cases x 3 outputs, every row of the paper's Table 3
    for entry in table3:
        matches = [r for r in rows if r[:3] == [entry["path"], entry["alpha"], entry["output"]]
                   and len(r) == 11]
        assert len(matches) == 1, entry
        row = matches[0]
        ours, paper = entry["ours"], entry["paper"]
        assert row[3] == number(ours["sse"]) and row[5] == number(ours["rmse"])
        assert row[7] == r2_number(ours["r2"]) and row[9] == number(ours["max_abs"])
        assert row[4] == number(paper["sse"]) and row[8] == number(paper["r2"])


def test_report_fmu_and_timing_numbers_agree(demo_dir):
    metrics = json.loads((demo_dir / "metrics.json").read_text())
    rows = _report_rows(demo_dir)
    for name, fmu in metrics["fmus"]["fmus"].items():
        row = next(r for r in rows if r and r[0] == name)
        assert row[2] == "none", f"{name}: validator problems {row[2]}"
        assert fmu["validator_problems"] == []
    for key, value in metrics["timing"].items():
        assert [key, number(value)] in rows
    lin = metrics["linearization"]
    for alpha, entry in lin.items():
        row = next(r for r in rows if r and r[0] == alpha and len(r) == 6)
        assert row[3] == number(entry["dense_worst_real"])


def test_report_method_comparison_agrees_with_metrics_json(demo_dir):
    """Section 3b (issue 9): both methods' eigenvalue figures as in metrics.json, and the
    local method's worst eigenvalue error below the paper method's for both alphas."""
    comp = json.loads((demo_dir / "metrics.json").read_text())["method_comparison"]
    rows = _report_rows(demo_dir)
    assert comp["points"] == 6 * 6 + 5 * 5             # the fast run's grid and midpoints
    for alpha, methods in comp["methods"].items():
        assert set(methods) == {"paper", "local"}
        for method, s in methods.items():
            row = next(r for r in rows if r[:2] == [alpha, method] and len(r) == 9)
            assert row[3] == number(100 * s["eigenvalues"][0]["max"])
            assert row[6] == number(100 * s["all_eigenvalues_within_5pct"])
            assert len(s["errors"]) == comp["points"]
        worst = {m: max(e["max"] for e in s["eigenvalues"]) for m, s in methods.items()}
        assert worst["local"] < worst["paper"], (alpha, worst)


def test_report_renders_in_headless_chromium(demo_dir, tmp_path):
    if chromium_check.find_chromium() is None:
        pytest.skip("chromium is not installed (make test installs Debian's chromium where "
                    "apt-get is usable); the browser rendering check did not run")
    result = chromium_check.render(demo_dir / "index.html", tmp_path / "report.png")
    assert result["images"] >= 20
    assert result["broken_images"] == []
    assert result["console_errors"] == []
    assert (tmp_path / "report.png").stat().st_size > 10_000


def test_report_closed_loop_agrees_with_metrics_json(demo_dir):
    """Section 5b: burst and epr-step on the NCL with the eme, fixed and oracle schedules."""
    pytest.importorskip("control")
    metrics = json.loads((demo_dir / "metrics.json").read_text())["closed_loop"]
    assert set(metrics["scenarios"]) == {"burst", "epr-step"}
    assert (demo_dir / "cosim" / "closed_loop_burst.png").is_file()
    rows = _report_rows(demo_dir)
    for name, per in metrics["scenarios"].items():
        assert set(per) == {"eme", "fixed", "oracle"}
        for sched, m in per.items():
            row = next(r for r in rows if r[:2] == [name, sched] and len(r) == 10)
            n_lc = m["outputs"]["n_LC"]
            assert row[2] == number(n_lc["t95_s"]) and row[4] == number(n_lc["settling_time_s"])
            assert m["limits"]["T_t4"]["seconds_over"] == 0.0
    burst = metrics["scenarios"]["burst"]["eme"]["outputs"]["n_LC"]
    assert burst["t95_s"] <= 2.0 and burst["overshoot_percent"] <= 2.0
    # where the schedule is visibly better than fixed gains: the open-nozzle line
    wide = metrics["open_nozzle"]
    assert (wide["line"], wide["scenario"]) == ("open-nozzle", "step-low")
    assert set(wide["metrics"]) == {"eme", "fixed", "oracle"}
    over = {s: m["outputs"]["EPR"]["overshoot_percent"] for s, m in wide["metrics"].items()}
    assert over["fixed"] > 2.0 * over["eme"] and over["eme"] < 1.5 * over["oracle"]
    row = next(r for r in rows if len(r) == 5 and r[0] == "fixed")
    assert row[1] == number(over["fixed"])
    assert (demo_dir / wide["figure"]).is_file()
