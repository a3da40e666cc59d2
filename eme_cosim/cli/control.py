"""CLI commands of closed-loop control: ``control design|scenarios`` and ``closed-loop``."""

from .arguments import COMMUNICATION_STEP_S, bounded, check_outputs


def register(subparsers):
    """Add the ``control`` command family and ``closed-loop``."""
    p = subparsers.add_parser(
        "control", help="design a gain-scheduled controller on an EME; list the scenarios",
        description="Closed-loop control designed on the EME (issue 10): see docs/control.md.")
    sub = p.add_subparsers(dest="control_command", metavar="SUBCOMMAND")
    sub.required = True
    d = sub.add_parser(
        "design", help="gain schedule, set-point schedule and limits from an EME model",
        description="Design at every point of an alpha grid along the operating line from "
        "the completed EME linear model (python-control), write the controller file and "
        "report the local closed-loop poles and margins. --schedule fixed: the mid-point "
        "gains everywhere; oracle: the same design on the NCL's finite-difference linear "
        "models (baselines).")
    d.add_argument("--model", required=True, help="EME model file with the outputs EPR and "
                   "T_t4 (models/control/ncl_wf_an_t4.json)")
    d.add_argument("--out", required=True, help="controller file to write (JSON)")
    d.add_argument("--method", choices=("lqi", "pi"), default="lqi",
                   help="LQI with integral action (default) or decoupled 2x2 PI")
    d.add_argument("--schedule", choices=("eme", "fixed", "oracle"), default="eme",
                   help="gains from the EME at every point (default), fixed mid-point gains, "
                   "or designed on the NCL's linear models")
    d.add_argument("--line", choices=("default", "open-nozzle"), default="default",
                   help="operating line through the input rectangle: default (W_f 0.1 -> 0.9, "
                   "A_n 0.6 -> 0.4 normalised) or open-nozzle (W_f 0.1 -> 0.75, A_n 0.1 -> "
                   "0.9, where the engine's linear models change most)")
    d.add_argument("--sensor-tau", default=None, metavar="NAME=S,...",
                   help="first-order sensor lags [s], e.g. n_HC=0.02,n_LC=0.02,EPR=0.02,"
                   "T_t4=0.2 (default: none)")
    d.set_defaults(handler=run_design)
    e = sub.add_parser(
        "export", help="export a controller file as a native C FMI 2.0 Co-Simulation FMU",
        description="Generate and compile the control law in C (no Python at run time; the "
        "FMI layer of the native EME FMU; sources/ for fmpy compile; state get/set), inputs "
        "PLA, EPR_offset and the measurements, outputs the actuator positions W_f, A_n; "
        "gains, schedules and limits as parameters. Validated with fmpy before it is written.")
    e.add_argument("--controller", required=True, help="controller file (JSON)")
    e.add_argument("--out", required=True, help="FMU file to write")
    e.set_defaults(handler=run_export)
    s = sub.add_parser("scenarios", help="list the closed-loop scenarios",
                       description="The named scenarios of closed-loop.")
    s.set_defaults(handler=run_scenarios)

    c = subparsers.add_parser(
        "closed-loop", help="run a plant FMU and a controller in closed loop (fmpy)",
        description="Fixed-step master, controller first: the controller's actuator positions "
        "are set as the plant's inputs, the plant's outputs are read after its inputs are set, "
        "then both step (one step of delay from a measurement to the actuators). Starts in "
        "equilibrium at the scenario's first PLA. Writes timeseries.csv, metrics.json, plots "
        "and index.html into --out (built in a temporary folder, renamed when complete).")
    c.add_argument("--ssp", default=None, help="SSP archive of eme-cosim ssp (instead of "
                   "--plant and --controller)")
    c.add_argument("--plant", default=None, help="plant FMU (the NCL FMU or an EME FMU with "
                   "T_t4)")
    c.add_argument("--controller", default=None, help="controller file (JSON) or controller "
                   "FMU (control export)")
    c.add_argument("--scenario", required=True, help="scenario name (control scenarios)")
    c.add_argument("--out", required=True, help="report folder")
    bounded(c, "--step", float, *COMMUNICATION_STEP_S, 0.01,
            "communication step [s] (default 0.01)", "s")
    c.add_argument("--quiet", action="store_true", help="no progress bar")
    c.set_defaults(handler=run_closed_loop)

    s = subparsers.add_parser(
        "ssp", help="write the SSP 1.0 archive of a plant FMU and a controller FMU",
        description="SystemStructure.ssd (SSP 1.0, validated against the XSDs fmpy ships) "
        "wiring the controller's W_f, A_n to the plant and the plant's n_HC, n_LC, EPR, T_t4 "
        "to the controller, with units and the communication step; the FMUs under "
        "resources/. PLA and EPR_offset stay unconnected controller inputs (the scenario).")
    s.add_argument("--plant", required=True, help="plant FMU")
    s.add_argument("--controller", required=True, help="controller FMU (control export)")
    s.add_argument("--out", required=True, help="SSP archive to write (.ssp)")
    bounded(s, "--step", float, *COMMUNICATION_STEP_S, 0.01,
            "communication step [s] (default 0.01)", "s")
    s.set_defaults(handler=run_ssp)


def run_ssp(args):
    """Write the SSP archive."""
    from ..fmu.ssp import write_ssp

    check_outputs([("--out", args.out)], [("--plant", args.plant),
                                          ("--controller", args.controller)])
    path = write_ssp(args.plant, args.controller, args.out, step_s=args.step)
    print(f"wrote {path}: SystemStructure.ssd (SSP 1.0, schema-valid), plant and controller")


def run_design(args):
    """Design and write the controller file; print the local closed-loop summary."""
    from ..control.design import design
    from ..eme.model import EMEModel

    check_outputs([("--out", args.out)], [("--model", args.model)])
    model = EMEModel.load(args.model)
    model.check_usable(context=f"--model {args.model}")
    controller = design(model, method=args.method, schedule=args.schedule,
                        model_path=args.model, line=args.line,
                        sensor_tau_s=parse_sensor_tau(args.sensor_tau))
    controller.save(args.out)
    rep = controller.report
    print(f"designed {controller.name}: {len(rep['points'])} points, all stable on the EME: "
          f"{rep['all_stable_on_eme']}, minimum damping {rep['min_damping']:.3f}, minimum "
          f"phase margin " + ("undefined" if rep["min_phase_margin_deg"] is None
                              else f"{rep['min_phase_margin_deg']:.1f} deg") + f" -> {args.out}")
    for point in rep["points"]:
        r = point["on_eme"]
        print(f"  PLA {point['PLA']:.2f} (n_LC {point['n_LC']:.3f}): slowest pole "
              f"{r['max_real']:.3f} 1/s, damping {r['min_damping']:.3f}")


def parse_sensor_tau(text):
    """``NAME=S,...`` of ``--sensor-tau`` as ``{name: seconds}`` (None: no lags).

    Parameters
    ----------
    text : str or None
    """
    import math

    from ..control.law import MEASURED
    from ..errors import InputDataError

    if text is None:
        return None
    out, problems = {}, []
    for item in text.split(","):
        name, _, value = item.partition("=")
        name = name.strip()
        try:
            seconds = float(value)
        except ValueError:
            seconds = math.nan
        if name not in MEASURED:
            problems.append(f"{name!r} is not a measurement (expected {', '.join(MEASURED)})")
        elif not (math.isfinite(seconds) and 0.0 <= seconds <= 10.0):
            problems.append(f"{name}={value.strip()!r} (expected seconds in 0..10)")
        elif name in out:
            problems.append(f"{name} given twice")
        else:
            out[name] = seconds
    if problems:
        raise InputDataError(f"--sensor-tau {text!r}: " + "; ".join(problems))
    return out


def run_export(args):
    """Build the controller FMU."""
    from ..fmu.controller_build import build_controller_fmu

    check_outputs([("--out", args.out)], [("--controller", args.controller)])
    path, interface, guid = build_controller_fmu(args.controller, args.out)
    print(f"wrote {path}: {interface.model_identifier}, GUID {guid}, "
          f"{len(interface.variables)} variables; fmpy validate: no problems")


def run_scenarios(args):
    """Print the scenarios."""
    from ..control.scenarios import SCENARIOS, Scenario

    for name in SCENARIOS:
        s = Scenario(name)
        print(f"{name:9s} {s.duration_s:5.1f} s  {s.description}")


def run_closed_loop(args):
    """Run the closed loop and write the report."""
    import pathlib

    from ..control.controller_file import Controller
    from ..control.scenarios import Scenario
    from ..cosim.closed_loop import (FmuPlant, LawController, run_closed_loop,
                                     scenario_metrics, write_closed_loop_report)
    from ..data.atomic import check_output_dir
    from ..progress import Progress
    from .validate import _check_not_inside

    import tempfile

    from ..errors import InputDataError

    if (args.ssp is None) == (args.plant is None or args.controller is None) \
            or (args.ssp is not None and (args.plant or args.controller)):
        raise InputDataError("closed-loop: give either --ssp or both --plant and "
                             "--controller")
    check_output_dir(args.out, "--out")
    _check_not_inside(args.out, [args.plant, args.controller, args.ssp])
    scenario = Scenario(args.scenario)
    unpacked = None
    if args.ssp is not None:
        from ..fmu.ssp import read_ssp
        unpacked = tempfile.TemporaryDirectory(prefix="emecosim_ssp_")
        parts = read_ssp(args.ssp, unpacked.name)
        args.plant, args.controller = str(parts["plant"]), str(parts["controller"])
    if str(args.controller).lower().endswith(".fmu"):
        from ..cosim.closed_loop import FmuController
        driver = FmuController(args.controller)
        controller = driver.controller
    else:
        controller = Controller.load(args.controller)
        driver = LawController(controller, args.step)
    try:
        plant = FmuPlant(args.plant)
    except BaseException:
        driver.close()
        raise
    try:
        n_calls = int(round(scenario.duration_s / args.step)) // 100 + 1
        with Progress(n_calls, label="closed-loop", quiet=args.quiet) as progress:
            result = run_closed_loop(plant, driver, scenario, step_s=args.step,
                                     progress=lambda _f: progress.update())
        outputs = list(plant.outputs)
    finally:
        plant.close()
        driver.close()
        if unpacked is not None:
            unpacked.cleanup()
    metrics = scenario_metrics(result, scenario, controller)
    metrics["plant"] = pathlib.Path(args.plant).name
    if args.ssp is not None:
        metrics["ssp"] = pathlib.Path(args.ssp).name
    metrics["controller"] = controller.name
    write_closed_loop_report(result, metrics, controller, args.out,
                             f"Closed loop: {scenario.name}", outputs)
    for name, m in metrics["outputs"].items():
        parts = [f"{k} " + ("undefined" if v is None else f"{v:.4g}") for k, v in m.items()]
        print(f"{name}: " + ", ".join(parts))
    for name, m in metrics["limits"].items():
        print(f"{name}: {m['seconds_over']:.3g} s over {m['limit']:.6g}")
    print(f"report: {pathlib.Path(args.out) / 'index.html'}")
