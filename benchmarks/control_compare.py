"""Closed-loop control benchmark (issue 10): the targets, measured (not in timed tests).

``python benchmarks/control_compare.py [--out results.json] [--report DIR]`` from the root:

1. designs on ``models/control/ncl_local_wf_an_t4.json`` (the local-method EME with T_t4,
   Jacobians within ~1-2 % of the engine's) the EME schedule, fixed mid-point gains and the
   decoupled PI; on ``models/control/ncl_wf_an_t4.json`` (the paper's method) the EME
   schedule and fixed gains; and the NCL "oracle" schedule (same operating line);
2. builds the NCL FMU, the native EME FMU (plant, the local model) and the controller FMU;
3. runs every scenario on the NCL plant with each controller (the reference law), and the
   local EME-designed controller on the EME plant, and prints the metrics and the targets,
   with the ratio of each metric to the oracle's;
4. the limit scenario once more with the limit regulators disabled (what they prevent);
5. the normalised RMSE between the EME-plant and the NCL-plant closed-loop responses;
6. how much the NCL's local linear models change along the operating line (why the schedule
   gains little over fixed gains there), and the three schedules on the ``open-nozzle`` line
   (design.LINES), where they change most: where the EME schedule is better than fixed
   gains (:func:`better_than_fixed`, printed and in the report);
7. which error of the EME's local models makes its ``epr-step`` coupling differ from the
   oracle's (:func:`coupling_attribution`: oracle designs with single EME entries swapped in);
8. the controller FMU in the C driver of tests/fmu/c_driver (ns per step) and the time split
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
LOCAL_MODEL = ROOT / "models" / "control" / "ncl_local_wf_an_t4.json"
SCENARIOS = ("burst", "chop", "steps", "epr-step", "step-low", "step-high", "limit")
#: The designs compared: label -> (model, method, schedule).
DESIGNS = {"local-eme": (LOCAL_MODEL, "lqi", "eme"), "local-fixed": (LOCAL_MODEL, "lqi", "fixed"),
           "paper-eme": (MODEL, "lqi", "eme"), "paper-fixed": (MODEL, "lqi", "fixed"),
           "oracle": (LOCAL_MODEL, "lqi", "oracle"), "local-pi": (LOCAL_MODEL, "pi", "eme")}
#: The open-nozzle operating line (design.LINES): where the plant's local models change most.
OPEN_NOZZLE_SCENARIOS = ("burst", "chop", "steps", "step-low")
#: Metrics of the open-nozzle comparison of the EME schedule with fixed gains (output, key).
OPEN_NOZZLE_METRICS = (("EPR", "overshoot_percent"), ("EPR", "t95_s"), ("EPR", "settling_time_s"),
                       ("n_LC", "overshoot_percent"), ("n_LC", "settling_time_s"))
#: The metrics of the "within 10 % of the oracle" target.
TARGET_METRICS = (("n_LC", "t95_s"), ("n_LC", "overshoot_percent"),
                  ("n_LC", "settling_time_s"), ("n_LC", "steady_error_percent"),
                  ("n_LC", "coupling_percent"), ("EPR", "t95_s"),
                  ("EPR", "settling_time_s"), ("EPR", "steady_error_percent"))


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


def ratios(metrics, oracle, floor=0.05):
    """Ratio of each target metric to the oracle's (None when both are below *floor*).

    Parameters
    ----------
    metrics, oracle : dict
        ``metrics.json`` contents of the same scenario.
    floor : float
        Below this on both sides (s or %) a metric counts as equal (ratio 1): a ratio of two
        numbers near zero (overshoot 0.006 vs 0.005 %) says nothing.
    """
    out = {}
    for output, key in TARGET_METRICS:
        a, b = metrics["outputs"][output][key], oracle["outputs"][output][key]
        if a is None or b is None:
            continue
        out[f"{output}.{key}"] = 1.0 if max(abs(a), abs(b)) < floor else abs(a) / max(abs(b),
                                                                                   floor)
    return out


def better_than_fixed(open_nozzle, margin=0.2, floor=0.05):
    """Where the EME schedule beats fixed gains on the open-nozzle line.

    Parameters
    ----------
    open_nozzle : dict
        ``{scenario: {"eme"|"fixed"|"oracle": metrics}}``.
    margin : float
        The fixed-gain metric must exceed the EME schedule's by more than this fraction.
    floor : float
        Both at or below this (s or %) count as equal.

    Returns
    -------
    list of dict
        ``scenario, metric, eme, fixed, oracle`` for every metric of
        :data:`OPEN_NOZZLE_METRICS` where fixed gains are worse by more than *margin*.
    """
    rows = []
    for name, per in open_nozzle.items():
        for output, key in OPEN_NOZZLE_METRICS:
            v = {s: per[s]["outputs"][output][key] for s in ("eme", "fixed", "oracle")}
            if None in v.values() or max(v["eme"], v["fixed"]) <= floor:
                continue
            if v["fixed"] > (1.0 + margin) * max(v["eme"], floor):
                rows.append({"scenario": name, "metric": f"{output}.{key}", **v})
    return rows


def coupling_attribution(ncl, model, engine):
    """n_LC coupling of ``epr-step`` on the NCL for designs on hybrid local models.

    Each case designs the oracle schedule (the NCL's finite-difference models ``n``) with one
    part taken from the EME's models ``e`` (or the other way round), so the difference to the
    oracle's coupling is what that part's error costs. ``x_e'`` is the equilibrium's gradient
    ``-A^-1 B`` (the EME's comes from its manifold polynomial: ``B = -A x_e'``).

    Parameters
    ----------
    ncl : path-like
        The NCL FMU.
    model : EMEModel
        The control-design EME.
    engine : Turbofan

    Returns
    -------
    dict
        ``{"coupling_percent": {case: value}, "at_PLA_0.5": entries of both models}``.
    """
    from eme_cosim.control.design import design, eme_linear, line_inputs, ncl_linear
    from eme_cosim.control.scenarios import Scenario

    cache = {}

    def pair(u):
        key = tuple(float(x) for x in u)
        if key not in cache:
            cache[key] = (eme_linear(model, u), ncl_linear(engine, model, u))
        return cache[key]

    def xe(lin):
        return np.linalg.solve(-lin["A"], lin["B"])

    def hybrid(base, **parts):
        out = dict(base)
        out.update(parts)
        return out

    def b_entry(e, n):
        b = n["B"].copy()
        b[1, 1] = e["B"][1, 1]
        return hybrid(n, B=b)

    def eme_with_ncl_dc(e, n):
        x = xe(e)
        x[1, 1] = xe(n)[1, 1]
        return hybrid(e, B=-e["A"] @ x)

    cases = {
        "oracle (NCL A, B, C, D)": lambda e, n: n,
        "EME (local-eme)": lambda e, n: e,
        "NCL, EME's A": lambda e, n: hybrid(n, A=e["A"]),
        "NCL, EME's B": lambda e, n: hybrid(n, B=e["B"]),
        "NCL, EME's C, D": lambda e, n: hybrid(n, C=e["C"], D=e["D"]),
        "NCL, EME's b_nLC,A_n": b_entry,
        "NCL A, EME's x_e' (B = -A x_e')": lambda e, n: hybrid(n, B=-n["A"] @ xe(e)),
        "EME, NCL's dn_LC/dA_n in x_e'": eme_with_ncl_dc,
    }
    out = {}
    for label, fn in cases.items():
        c = design(model, schedule="oracle", linear_models=lambda u, fn=fn: fn(*pair(u)))
        out[label] = run(ncl, c, Scenario("epr-step"))[1]["outputs"]["n_LC"]["coupling_percent"]
    e, n = pair(line_inputs(0.5))
    entries = {"b_nLC_An": [float(e["B"][1, 1]), float(n["B"][1, 1])],
               "dnLC_dAn": [float(xe(e)[1, 1]), float(xe(n)[1, 1])],
               "dnHC_dAn": [float(xe(e)[0, 1]), float(xe(n)[0, 1])],
               "order": "EME, NCL (normalised)"}
    return {"coupling_percent": out, "at_PLA_0.5": entries}


def plant_variation(oracle):
    """Eigenvalues and DC gains of the NCL's linear models at the oracle's design points.

    Parameters
    ----------
    oracle : Controller
        Its ``design_models`` are the NCL's finite-difference models (n_LC, EPR rows).
    """
    rows = []
    for point, lin in zip(oracle.report["points"], oracle.design_models):
        A, B, C, D = (np.asarray(lin[k]) for k in "ABCD")
        eig = np.sort(np.linalg.eigvals(A).real)
        g0 = C @ np.linalg.solve(-A, B) + D
        rows.append({"PLA": point["PLA"], "eig": eig.tolist(), "dc_gain": g0.tolist()})
    fast = [r["eig"][0] for r in rows]
    slow = [r["eig"][1] for r in rows]
    g11 = [r["dc_gain"][0][0] for r in rows]
    return {"fast_eig_range": [min(fast), max(fast)], "slow_eig_range": [min(slow), max(slow)],
            "dc_n_LC_per_W_f_range": [min(g11), max(g11)], "points": rows}


def write_report(folder, results, runs, eme_runs, wide_runs):
    """index.html comparing the schedules on the NCL and the EME plant with the NCL plant,
    the three schedules on the open-nozzle line (where the EME schedule beats fixed gains)
    and the coupling attribution."""
    from eme_cosim.data.atomic import atomic_dir, write_json, write_text
    from eme_cosim.report import html

    with atomic_dir(folder, "control-benchmark") as tmp:
        write_json(tmp / "results.json", results)
        rows = []
        for name in SCENARIOS:
            for sched in DESIGNS:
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
            curves = {f"NCL, {s}": (runs[(name, s)]["table"]["time"],
                                    runs[(name, s)]["table"][output], st)
                      for s, st in (("local-eme", "b-"), ("paper-eme", "m-"),
                                    ("local-fixed", "g--"), ("oracle", "r:"))}
            curves["EME plant, local-eme"] = (eme_runs[name]["table"]["time"],
                                                 eme_runs[name]["table"][output], "k-.")
            png = _overlay(tmp / f"{name}_{output}.png", curves, label)
            images.append((f"{name}: {output}", png))
        wide_rows = []
        for name in OPEN_NOZZLE_SCENARIOS:
            for sched in ("eme", "fixed", "oracle"):
                o = results["open_nozzle"][name][sched]["outputs"]
                wide_rows.append([name, sched] + [o[out][key] for out, key in OPEN_NOZZLE_METRICS])
        better = [[r["scenario"], r["metric"], r["eme"], r["fixed"], r["oracle"]]
                  for r in results["open_nozzle_better_than_fixed"]]
        for name, output in (("step-low", "EPR"), ("chop", "EPR")):
            curves = {f"open-nozzle, {s}": (wide_runs[(name, s)]["table"]["time"],
                                            wide_runs[(name, s)]["table"][output], st)
                      for s, st in (("eme", "b-"), ("fixed", "g--"), ("oracle", "r:"))}
            png = _overlay(tmp / f"open_nozzle_{name}_{output}.png", curves, output)
            images.append((f"open-nozzle line, {name}: {output}", png))
        att = results["coupling_attribution"]
        att_rows = [[label, v] for label, v in att["coupling_percent"].items()]
        sections = [
            ("", "<p>Controllers designed on models/control/ncl_local_wf_an_t4.json (local "
                 "method, local-*) and ncl_wf_an_t4.json (paper method, paper-*): the EME gain "
                 "schedule, fixed mid-point gains, the decoupled PI, and the NCL oracle "
                 "schedule, each on the NCL FMU; local-eme also on the EME FMU. Percentages "
                 "of the commanded change (coupling: of the range).</p>"),
            ("NCL plant", html.table(["scenario", "schedule", "n_LC t95 [s]", "n_LC overshoot %",
                                      "n_LC settling [s]", "EPR t95 [s]", "EPR overshoot %",
                                      "n_LC coupling %", "T_t4 over [s]", "n_HC over [s]"],
                                     rows, name_columns=2)),
            ("Open-nozzle line: EME schedule vs fixed gains",
             "<p>The three schedules of the local model on the open-nozzle line (the nozzle "
             "opens with power), where the NCL's local models change most; percentages of the "
             "commanded change.</p>"
             + html.table(["scenario", "schedule"] + [f"{o} {k}" for o, k in OPEN_NOZZLE_METRICS],
                          wide_rows, name_columns=2)
             + "<p>Where fixed gains are worse than the EME schedule by more than 20 %:</p>"
             + html.table(["scenario", "metric", "eme", "fixed", "oracle"], better,
                          name_columns=2)),
            ("epr-step coupling: which model error",
             "<p>n_LC coupling (% of its range) of oracle designs with parts of the EME's "
             "local models swapped in (x_e' = -A^-1 B, the equilibrium's gradient; the EME's is "
             "its manifold polynomial's).</p>"
             + html.table(["design models", "n_LC coupling %"], att_rows)),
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

    results = {"design": {}, "ncl": {}, "eme_plant": {}, "rmse_eme_vs_ncl": {},
               "ratio_to_oracle": {}}
    models = {path: EMEModel.load(path) for path in (MODEL, LOCAL_MODEL)}
    with tempfile.TemporaryDirectory() as tmp:
        tmp = pathlib.Path(tmp)
        ncl = build_ncl_fmu(tmp / "NCL.fmu").path
        eme = build_native_fmu(LOCAL_MODEL, tmp / "EME.fmu", linear_outputs=False).path
        ctrls = {}
        for label, (path, method, sched) in DESIGNS.items():
            ctrls[label] = design(models[path], method=method, schedule=sched,
                                  model_path=path)
            rep = ctrls[label].report
            results["design"][label] = {"min_damping": rep["min_damping"],
                                        "min_phase_margin_deg": rep["min_phase_margin_deg"],
                                        "all_stable_on_eme": rep["all_stable_on_eme"]}
            print(f"design {label}: min damping {rep['min_damping']:.3f}, min phase margin "
                  f"{rep['min_phase_margin_deg']:.1f} deg, all stable {rep['all_stable_on_eme']}")
        results["plant_variation"] = plant_variation(ctrls["oracle"])
        runs = {}
        for name in SCENARIOS:
            sc = Scenario(name)
            for label, c in ctrls.items():
                res, met = run(ncl, c, sc)
                met["limit_loop_s"] = float(np.sum(np.diff(res["table"]["time"])
                                                   [res["table"]["W_f_loop"][:-1] > 0]))
                results["ncl"].setdefault(name, {})[label] = met
                runs[(name, label)] = res
            res, met = run(eme, ctrls["local-eme"], sc)
            results["eme_plant"][name] = met
            ref = runs[(name, "local-eme")]["table"]
            results["rmse_eme_vs_ncl"][name] = {
                o: float(np.sqrt(np.mean(((res["table"][o] - ref[o])
                                          / np.ptp(ctrls["local-eme"].scaling[o])) ** 2)))
                for o in ("n_HC", "n_LC", "EPR", "T_t4")}
            results["ratio_to_oracle"][name] = {
                label: ratios(results["ncl"][name][label], results["ncl"][name]["oracle"])
                for label in DESIGNS if label != "oracle"}
        results["open_nozzle"] = {}
        wide = {s: design(models[LOCAL_MODEL], schedule=s, model_path=LOCAL_MODEL,
                          line="open-nozzle") for s in ("eme", "fixed", "oracle")}
        results["open_nozzle_variation"] = plant_variation(wide["oracle"])
        wide_runs = {}
        for name in OPEN_NOZZLE_SCENARIOS:
            for sched, c in wide.items():
                res, met = run(ncl, c, Scenario(name))
                results["open_nozzle"].setdefault(name, {})[sched] = met
                wide_runs[(name, sched)] = res
        results["open_nozzle_better_than_fixed"] = better_than_fixed(results["open_nozzle"])
        from eme_cosim.engine import load_turbofan
        results["coupling_attribution"] = coupling_attribution(ncl, models[LOCAL_MODEL],
                                                               load_turbofan())
        res, met = run(ncl, ctrls["local-eme"], Scenario("limit"), disable_limits=True)
        results["limit_without_limit_loops"] = met["limits"]
        ctrls["local-eme"].save(tmp / "C.json")
        build_controller_fmu(tmp / "C.json", tmp / "CTRL.fmu")
        fmu_res, fmu_met = run(ncl, ctrls["local-eme"], Scenario("burst"), fmu=tmp / "CTRL.fmu")
        results["ncl_with_controller_fmu_timing_s"] = fmu_met["timing_s"]
        results["c_driver"] = c_driver_ns(tmp, tmp / "CTRL.fmu", fmu_res)
        if args.report:
            eme_runs = {name: run(eme, ctrls["local-eme"], Scenario(name))[0]
                        for name in ("burst", "epr-step")}
            write_report(args.report, results, runs, eme_runs, wide_runs)
    f = lambda v: "undef" if v is None else f"{v:.3f}"  # noqa: E731
    print("\nNCL plant (per scenario, per schedule): n_LC t95/overshoot/settling/steady, "
          "EPR t95/overshoot, coupling, T_t4 & n_HC seconds over")
    for name in SCENARIOS:
        for sched in DESIGNS:
            m = results["ncl"][name][sched]
            o = m["outputs"]
            print(f"  {name:9s} {sched:11s} n_LC t95 {f(o['n_LC']['t95_s'])} os "
                  f"{f(o['n_LC']['overshoot_percent'])} ts {f(o['n_LC']['settling_time_s'])} "
                  f"ss {f(o['n_LC']['steady_error_percent'])} | EPR t95 "
                  f"{f(o['EPR']['t95_s'])} os {f(o['EPR']['overshoot_percent'])} ts "
                  f"{f(o['EPR']['settling_time_s'])} ss {f(o['EPR']['steady_error_percent'])}"
                  f" | coupling n_LC {f(o['n_LC']['coupling_percent'])} EPR "
                  f"{f(o['EPR']['coupling_percent'])} | over T_t4 "
                  f"{m['limits']['T_t4']['seconds_over']:.2f} s n_HC "
                  f"{m['limits']['n_HC']['seconds_over']:.2f} s | limit loop "
                  f"{m['limit_loop_s']:.2f} s")
    print("\nWorst ratio to the oracle over the target metrics (1.10 = 10 % worse; metrics "
          "below 0.05 s / 0.05 % on both sides count as equal):")
    for label in DESIGNS:
        if label == "oracle":
            continue
        worst = max(((r, name, key) for name in SCENARIOS
                     for key, r in results["ratio_to_oracle"][name][label].items()
                     if r is not None), default=None)
        print(f"  {label:11s} worst {worst[0]:.3f} ({worst[1]}, {worst[2]})" if worst else
              f"  {label:11s} none")
    print(f"\nNCL linear models along the default line: "
          f"{ {k: v for k, v in results['plant_variation'].items() if k != 'points'} }")
    print(f"\nopen-nozzle line, NCL linear models: "
          f"{ {k: v for k, v in results['open_nozzle_variation'].items() if k != 'points'} }")
    for name in OPEN_NOZZLE_SCENARIOS:
        for sched in ("eme", "fixed", "oracle"):
            o = results["open_nozzle"][name][sched]["outputs"]
            print(f"  open-nozzle {name:8s} {sched:6s} n_LC t95 {f(o['n_LC']['t95_s'])} os "
                  f"{f(o['n_LC']['overshoot_percent'])} ts {f(o['n_LC']['settling_time_s'])} "
                  f"| EPR t95 {f(o['EPR']['t95_s'])} os {f(o['EPR']['overshoot_percent'])} ts "
                  f"{f(o['EPR']['settling_time_s'])}")
    print("\nopen-nozzle line, where the EME schedule beats fixed gains by more than 20 % "
          "(eme / fixed / oracle):")
    for r in results["open_nozzle_better_than_fixed"]:
        print(f"  {r['scenario']:8s} {r['metric']:22s} {r['eme']:.3f} / {r['fixed']:.3f} / "
              f"{r['oracle']:.3f}")
    att = results["coupling_attribution"]
    print("\nepr-step n_LC coupling [% of range] of oracle designs with EME parts swapped in:")
    for label, v in att["coupling_percent"].items():
        print(f"  {label:34s} {v:.4f}")
    print(f"  entries at PLA 0.5 ({att['at_PLA_0.5']['order']}): "
          + ", ".join(f"{k} {v[0]:.4f} / {v[1]:.4f}" for k, v in att["at_PLA_0.5"].items()
                      if k != "order"))
    print("\nEME plant, local-eme:")
    for name in SCENARIOS:
        o = results["eme_plant"][name]["outputs"]
        print(f"  {name:8s} n_LC t95 {f(o['n_LC']['t95_s'])} os "
              f"{f(o['n_LC']['overshoot_percent'])} ts {f(o['n_LC']['settling_time_s'])} | "
              f"EPR t95 {f(o['EPR']['t95_s'])} os {f(o['EPR']['overshoot_percent'])}")
    print("\nRMSE EME plant vs NCL plant (normalised):")
    for name, r in results["rmse_eme_vs_ncl"].items():
        print(f"  {name:8s} " + ", ".join(f"{k} {v:.4f}" for k, v in r.items()))
    print(f"\nlimit scenario without the limit regulators: {results['limit_without_limit_loops']}")
    print(f"limit scenario with them: {results['ncl']['limit']['local-eme']['limits']}")
    print(f"controller FMU in the C driver: {results['c_driver']}")
    print(f"time split of a burst on the NCL with the controller FMU: "
          f"{results['ncl_with_controller_fmu_timing_s']}")
    if args.out:
        from eme_cosim.data.atomic import write_json
        write_json(args.out, results)


if __name__ == "__main__":
    main()
