"""CLI command ``eme-cosim validate``: reference and candidate FMUs side by side (fmpy)."""

from ..data.paths import PATH_NAMES
from .arguments import COMMUNICATION_STEP_S, bounded
from .paths import add_noise_arguments


def register(subparsers):
    """Add the ``validate`` subcommand."""
    p = subparsers.add_parser(
        "validate", help="run FMUs side by side with fmpy and write an error report",
        description="Drive a reference FMU and candidate FMUs in lockstep with the same inputs "
        "and communication step, and write timeseries.csv, metrics.json, metrics.csv, PNG "
        "plots and a self-contained index.html into --out. Metrics are in normalised units "
        "(ranges carried by the FMUs). The report is built in a temporary folder beside --out "
        "and renamed to it when complete; an existing --out must be empty or a report of a "
        "previous run.")
    p.add_argument("--reference", required=True, help="reference FMU (e.g. the NCL FMU)")
    p.add_argument("--candidate", required=True, action="append",
                   help="candidate FMU (repeat for several)")
    src = p.add_mutually_exclusive_group(required=True)
    src.add_argument("--input", help="input CSV with columns time [s], W_f [kg/s], A_n [m^2]")
    src.add_argument("--path", choices=PATH_NAMES, help="standard input path")
    p.add_argument("--out", required=True, help="report folder (new, empty, or written by "
                   "a previous run)")
    bounded(p, "--step", float, *COMMUNICATION_STEP_S, 0.01,
            "communication step [s] (default 0.01)", "s")
    add_noise_arguments(p)
    p.add_argument("--skip-linear", action="store_true",
                   help="do not record the EME FMUs' local linear model outputs (A_i_j ...): "
                   "faster, and the timing then excludes their linearization")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(handler=run)


def run(args):
    """Run the side-by-side validation and write the report."""
    import pathlib

    from ..cosim.harness import communication_grid, run_side_by_side, write_report
    from ..data.atomic import check_output_dir
    from ..data.paths import read_input_path, standard_path
    from ..progress import Progress

    # refused before the run, not after minutes of co-simulation
    check_output_dir(args.out, "--out")
    fmus = [("--reference", args.reference)] + [("--candidate", c) for c in args.candidate]
    _check_not_inside(args.out, [p for _, p in fmus] + [args.input])
    if args.input:
        table = read_input_path(args.input)
        source = pathlib.Path(args.input).name
    else:
        table = standard_path(args.path, dt_s=args.step, seed=args.seed, noise=args.noise)
        source = args.path
    n_points = len(communication_grid(table, args.step)[0])
    with Progress(n_points, label="validate", quiet=args.quiet) as progress:
        result = run_side_by_side(args.reference, args.candidate, table, step_s=args.step,
                                  progress=progress, record_linear=not args.skip_linear)
    metrics = write_report(result, args.out, title=f"FMU side-by-side validation: {source}")
    for name, entry in metrics["candidates"].items():
        errors = [m["max_abs"] for m in entry["outputs"].values() if m["max_abs"] is not None]
        worst = f"{max(errors):.4g}" if errors else "undefined"
        rtf = entry["realtime_factor"]
        print(f"{name}: max |error| {worst} (normalised), real-time factor "
              + ("undefined" if rtf is None else f"{rtf:.3g}"))
    print(f"report: {pathlib.Path(args.out) / 'index.html'}")


def _check_not_inside(out_dir, inputs):
    """Refuse an input file inside the report folder (replacing the folder would delete it)."""
    import pathlib

    from ..errors import InputDataError

    out = pathlib.Path(out_dir).resolve()
    for path in inputs:
        if path is not None and out in pathlib.Path(path).resolve().parents:
            raise InputDataError(f"input {path!r} is inside the report folder --out "
                                 f"{str(out_dir)!r}, which a new report replaces; expected "
                                 f"inputs outside it")
