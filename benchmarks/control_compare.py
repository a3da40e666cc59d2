"""Closed-loop control benchmark (issue 10): the targets, measured (not in timed tests).

``python benchmarks/control_compare.py [--out results.json]`` from the repository root:

1. designs three controllers on ``models/control/ncl_wf_an_t4.json`` (the paper-method EME
   with T_t4): the EME schedule, fixed mid-point gains and the NCL "oracle" schedule;
2. builds the NCL FMU, the native EME FMU (plant) and the controller FMUs;
3. runs every scenario on the NCL plant with each controller (the reference law) and the
   EME-designed controller on the EME plant, and prints the metrics and the targets;
4. the limit scenario once more with the limit regulators disabled (what they prevent);
5. the normalised RMSE between the EME-plant and the NCL-plant closed-loop responses;
6. the controller FMU in the C driver of tests/fmu/c_driver (ns per step) and the time split
   of a closed-loop NCL run (plant / controller / master).
"""

import argparse
import pathlib
import subprocess
import sys
import tempfile
import zipfile

import numpy as np

ROOT = pathlib.Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "benchmarks"))

MODEL = ROOT / "models" / "control" / "ncl_wf_an_t4.json"
SCENARIOS = ("burst", "chop", "steps", "epr-step", "limit")


def run(plant_path, controller, scenario, fmu=None, disable_limits=False):
    from eme_cosim.cosim.closed_loop import (FmuController, FmuPlant, LawController,
                                             run_closed_loop, scenario_metrics)
    plant = FmuPlant(plant_path)
    if fmu is not None:
        driver = FmuController(fmu)
    else:
        driver = LawController(controller, 0.01)
        if disable_limits:
            driver.law.t4_max = driver.law.nhc_max = 1e6
    try:
        res = run_closed_loop(plant, driver, scenario)
    finally:
        plant.close()
        driver.close()
    return res, scenario_metrics(res, scenario, controller)


def c_driver_ns(folder, ctrl_fmu, result):
    """ns per step of the controller FMU in the C driver, replaying a closed-loop run."""
    from native_speed import build_driver
    from fmpy import read_model_description

    driver = build_driver(folder)
    if driver is None:
        return None
    md = read_model_description(str(ctrl_fmu))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    tab = result["table"]
    names = ["PLA", "EPR_offset", "n_HC", "n_LC", "EPR", "T_t4"]
    cols = [tab["time"]] + [tab[n] for n in names]
    n = len(tab["time"])
    cols += [np.full(n, tab["W_f"][0]), np.full(n, tab["A_n"][0])]
    np.savetxt(folder / "in.csv", np.column_stack(cols), delimiter=",", comments="",
               header="time," + ",".join(names + ["W_f_start", "A_n_start"]), fmt="%.17g")
    np.savetxt(folder / "ref.csv", np.column_stack([tab["time"], tab["W_f"], tab["A_n"]]),
               delimiter=",", header="time,W_f,A_n", comments="", fmt="%.17g")
    with zipfile.ZipFile(ctrl_fmu) as zf:
        zf.extractall(folder / "ctrl")
    lib = next((folder / "ctrl" / "binaries" / "linux64").glob("*.so"))
    proc = subprocess.run([str(driver), str(lib), md.guid, str(folder / "in.csv"),
                           str(folder / "ref.csv"),
                           ",".join(str(vr[n]) for n in names + ["W_f_start", "A_n_start"]),
                           f"{vr['W_f']},{vr['A_n']}", "1e-12", "50"],
                          capture_output=True, text=True)
    out = {"stdout": proc.stdout.strip(), "returncode": proc.returncode}
    for line in proc.stdout.splitlines():
        if line.startswith("ns_per_step"):
            out["ns_per_step"] = float(line.split()[1])
        if line.startswith("max_abs_diff"):
            out["max_abs_diff"] = float(line.split()[1])
    return out


def _overlay(path, curves, ylabel):
    from eme_cosim.report.plots import pyplot, save_time_plot

    plt = pyplot()
    fig, ax = plt.subplots(figsize=(7.0, 3.4))
    for label, (t, y, style) in curves.items():
        ax.plot(t, y, style, linewidth=1.2, label=label)
    return save_time_plot(plt, fig, ax, ylabel, path)


def write_report(folder, results, runs, eme_runs):
    """index.html comparing the schedules on the NCL and the EME plant with the NCL plant."""
    from eme_cosim.data.atomic import atomic_dir, write_json, write_text
    from eme_cosim.report import html

    with atomic_dir(folder, "control-benchmark") as tmp:
        write_json(tmp / "results.json", results)
        rows = []
        for name in SCENARIOS:
            for sched in ("eme", "fixed", "oracle"):
                m = results["ncl"][name][sched]
                o = m["outputs"]
                rows.append([name, sched, o["n_LC"]["t95_s"], o["n_LC"]["overshoot_percent"],
                             o["n_LC"]["settling_time_s"], o["EPR"]["t95_s"],
                             o["EPR"]["overshoot_percent"], o["n_LC"]["coupling_percent"],
                             m["limits"]["T_t4"]["seconds_over"],
                             m["limits"]["n_HC"]["seconds_over"]])
        rmse = [[n] + [r[o] for o in ("n_HC", "n_LC", "EPR", "T_t4")]
                for n, r in results["rmse_eme_vs_ncl"].items()]
        images = []
        for name, output, label in (("burst", "n_LC", "n_LC [rpm]"),
                                    ("burst", "T_t4", "T_t4 [K]"),
                                    ("epr-step", "EPR", "EPR"), ("epr-step", "n_LC", "n_LC [rpm]")):
            curves = {f"NCL, {s} schedule": (runs[(name, s)]["table"]["time"],
                                             runs[(name, s)]["table"][output], st)
                      for s, st in (("eme", "b-"), ("fixed", "g--"), ("oracle", "r:"))}
            curves["EME plant, eme schedule"] = (eme_runs[name]["table"]["time"],
                                                 eme_runs[name]["table"][output], "k-.")
            png = _overlay(tmp / f"{name}_{output}.png", curves, label)
            images.append((f"{name}: {output}", png))
        sections = [
            ("", "<p>Controllers designed on models/control/ncl_wf_an_t4.json (paper-method "
                 "EME with T_t4): the EME gain schedule, fixed mid-point gains, and the NCL "
                 "oracle schedule, each on the NCL FMU; the EME schedule also on the EME FMU. "
                 "Percentages of the commanded change (coupling: of the range).</p>"),
            ("NCL plant", html.table(["scenario", "schedule", "n_LC t95 [s]", "n_LC overshoot %",
                                      "n_LC settling [s]", "EPR t95 [s]", "EPR overshoot %",
                                      "n_LC coupling %", "T_t4 over [s]", "n_HC over [s]"],
                                     rows, name_columns=2)),
            ("EME plant vs NCL plant (RMSE, normalised)",
             html.table(["scenario", "n_HC", "n_LC", "EPR", "T_t4"], rmse)),
            ("Figures", "".join(html.image(p, c) for c, p in images)),
        ]
        write_text(tmp / "index.html", html.page("Closed-loop control: EME-designed vs "
                                                 "baselines", sections))


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default=None, help="write the results as JSON")
    parser.add_argument("--report", default=None, help="write a self-contained HTML "
                        "comparison report into this folder")
    args = parser.parse_args()
    from eme_cosim.control.design import design
    from eme_cosim.control.scenarios import Scenario
    from eme_cosim.eme.model import EMEModel
    from eme_cosim.fmu.controller_build import build_controller_fmu
    from eme_cosim.fmu.native_build import build_native_fmu
    from eme_cosim.fmu.pythonfmu_build import build_ncl_fmu

    model = EMEModel.load(MODEL)
    results = {"design": {}, "ncl": {}, "eme_plant": {}, "rmse_eme_vs_ncl": {}}
    with tempfile.TemporaryDirectory() as tmp:
        tmp = pathlib.Path(tmp)
        ncl = build_ncl_fmu(tmp / "NCL.fmu").path
        eme = build_native_fmu(MODEL, tmp / "EME.fmu", linear_outputs=False).path
        ctrls = {}
        for sched in ("eme", "fixed", "oracle"):
            ctrls[sched] = design(model, schedule=sched, model_path=MODEL)
            rep = ctrls[sched].report
            results["design"][sched] = {"min_damping": rep["min_damping"],
                                        "min_phase_margin_deg": rep["min_phase_margin_deg"],
                                        "all_stable_on_eme": rep["all_stable_on_eme"]}
            print(f"design {sched}: min damping {rep['min_damping']:.3f}, min phase margin "
                  f"{rep['min_phase_margin_deg']:.1f} deg, all stable {rep['all_stable_on_eme']}")
        runs = {}
        for name in SCENARIOS:
            sc = Scenario(name)
            for sched, c in ctrls.items():
                res, met = run(ncl, c, sc)
                results["ncl"].setdefault(name, {})[sched] = met
                runs[(name, sched)] = res
            res, met = run(eme, ctrls["eme"], sc)
            results["eme_plant"][name] = met
            ref = runs[(name, "eme")]["table"]
            results["rmse_eme_vs_ncl"][name] = {
                o: float(np.sqrt(np.mean(((res["table"][o] - ref[o])
                                          / np.ptp(ctrls["eme"].scaling[o])) ** 2)))
                for o in ("n_HC", "n_LC", "EPR", "T_t4")}
        res, met = run(ncl, ctrls["eme"], Scenario("limit"), disable_limits=True)
        results["limit_without_limit_loops"] = met["limits"]
        ctrls["eme"].save(tmp / "C.json")
        build_controller_fmu(tmp / "C.json", tmp / "CTRL.fmu")
        fmu_res, fmu_met = run(ncl, ctrls["eme"], Scenario("burst"), fmu=tmp / "CTRL.fmu")
        results["ncl_with_controller_fmu_timing_s"] = fmu_met["timing_s"]
        results["c_driver"] = c_driver_ns(tmp, tmp / "CTRL.fmu", fmu_res)
        if args.report:
            eme_runs = {name: run(eme, ctrls["eme"], Scenario(name))[0]
                        for name in ("burst", "epr-step")}
            write_report(args.report, results, runs, eme_runs)
    f = lambda v: "undef" if v is None else f"{v:.3f}"  # noqa: E731
    print("\nNCL plant (per scenario, per schedule): n_LC t95/overshoot/settling/steady, "
          "EPR t95/overshoot, coupling, T_t4 & n_HC seconds over")
    for name in SCENARIOS:
        for sched in ("eme", "fixed", "oracle"):
            m = results["ncl"][name][sched]
            o = m["outputs"]
            print(f"  {name:8s} {sched:6s} n_LC t95 {f(o['n_LC']['t95_s'])} os "
                  f"{f(o['n_LC']['overshoot_percent'])} ts {f(o['n_LC']['settling_time_s'])} "
                  f"ss {f(o['n_LC']['steady_error_percent'])} | EPR t95 "
                  f"{f(o['EPR']['t95_s'])} os {f(o['EPR']['overshoot_percent'])} ts "
                  f"{f(o['EPR']['settling_time_s'])} ss {f(o['EPR']['steady_error_percent'])}"
                  f" | coupling n_LC {f(o['n_LC']['coupling_percent'])} EPR "
                  f"{f(o['EPR']['coupling_percent'])} | over T_t4 "
                  f"{m['limits']['T_t4']['seconds_over']:.2f} s n_HC "
                  f"{m['limits']['n_HC']['seconds_over']:.2f} s")
    print("\nEME plant, EME schedule:")
    for name in SCENARIOS:
        o = results["eme_plant"][name]["outputs"]
        print(f"  {name:8s} n_LC t95 {f(o['n_LC']['t95_s'])} os "
              f"{f(o['n_LC']['overshoot_percent'])} ts {f(o['n_LC']['settling_time_s'])} | "
              f"EPR t95 {f(o['EPR']['t95_s'])} os {f(o['EPR']['overshoot_percent'])}")
    print("\nRMSE EME plant vs NCL plant (normalised):")
    for name, r in results["rmse_eme_vs_ncl"].items():
        print(f"  {name:8s} " + ", ".join(f"{k} {v:.4f}" for k, v in r.items()))
    print(f"\nlimit scenario without the limit regulators: {results['limit_without_limit_loops']}")
    print(f"limit scenario with them: {results['ncl']['limit']['eme']['limits']}")
    print(f"controller FMU in the C driver: {results['c_driver']}")
    print(f"time split of a burst on the NCL with the controller FMU: "
          f"{results['ncl_with_controller_fmu_timing_s']}")
    if args.out:
        from eme_cosim.data.atomic import write_json
        write_json(args.out, results)


if __name__ == "__main__":
    main()
