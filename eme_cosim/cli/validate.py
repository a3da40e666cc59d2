"""CLI command ``eme-cosim validate``: reference and candidate FMUs side by side (fmpy)."""

import argparse

from ..data.paths import PATH_NAMES
from .arguments import COMMUNICATION_STEP_S, bounded
from .paths import add_noise_arguments

#: Exit status when a ``--fail-on`` limit is exceeded (2 stays for usage and data errors).
EXIT_LIMITS = 1


def _argument_type(parse):
    """An argparse type calling *parse*; its InputDataError becomes a one-line usage error."""
    from ..errors import InputDataError

    def convert(text):
        try:
            return parse(text)
        except InputDataError as exc:
            raise argparse.ArgumentTypeError(str(exc)) from None
    convert.__name__ = parse.__name__
    return convert


def parse_map(text):
    """``FMU.fmu:Wf=W_f,A8=A_n`` -> ``("FMU.fmu", {"Wf": "W_f", "A8": "A_n"})``.

    Parameters
    ----------
    text : str
        The ``--map`` value.

    Returns
    -------
    tuple
    """
    from ..data.names import shown
    from ..errors import InputDataError

    fmu, sep, pairs = str(text).rpartition(":")
    syntax = "expected FMU.fmu:FMU_NAME=COMMON_NAME[,...]"
    if not sep or not fmu:
        raise InputDataError(f"--map {shown(text)}: no 'FMU:' before the pairs; {syntax}")
    mapping, problems = {}, []
    for item in pairs.split(","):
        var, eq, common = (part.strip() for part in item.partition("="))
        if not eq or not var or not common:
            problems.append(f"{shown(item)} is not FMU_NAME=COMMON_NAME")
        elif var in mapping:
            problems.append(f"{shown(var)} mapped twice")
        else:
            mapping[var] = common
    if problems:
        raise InputDataError(f"--map {shown(text)}: {'; '.join(problems)}; {syntax}")
    return fmu, mapping


def _parse_outputs(text):
    from ..data.names import check_name
    from ..errors import InputDataError

    names = [n.strip() for n in str(text).split(",")]
    return [check_name(n, "--outputs name", InputDataError) for n in names]


def register(subparsers):
    """Add the ``validate`` subcommand.

    Parameters
    ----------
    subparsers : argparse._SubParsersAction
        The top-level parser's subcommands.
    """
    from ..cosim.compare import BAND_BOUNDS, Band, parse_band
    from ..cosim.limits import LIMITS, parse_limits

    p = subparsers.add_parser(
        "validate", help="run FMUs side by side with fmpy and write an error report",
        description="Drive a reference FMU and candidate FMUs in lockstep with the same inputs "
        "and communication step, and write timeseries.csv, metrics.json, metrics.csv, PNG "
        "plots and a self-contained index.html into --out. The inputs are the input CSV's "
        "columns besides time (in the reference's units; every FMU must have them, directly "
        "or through --map); the compared outputs are those the reference and a candidate "
        "share (or --outputs), candidate values converted to the reference's units. Metrics "
        "are in normalised units (ranges from --ranges, else carried by the reference FMU, "
        "else the reference run's min..max), with a tolerance band beside them. Exit status: "
        "0, 1 when a --fail-on limit is exceeded, 2 on a usage or data error. The report is "
        "built in a temporary folder beside --out and renamed to it when complete; an "
        "existing --out must be empty or a report of a previous run.")
    p.add_argument("--reference", required=True, help="reference FMU (e.g. the NCL FMU)")
    p.add_argument("--candidate", required=True, action="append",
                   help="candidate FMU (repeat for several)")
    src = p.add_mutually_exclusive_group(required=True)
    src.add_argument("--input", help="input CSV: time [s] and one column per FMU input, "
                     "e.g. W_f [kg/s], A_n [m^2]")
    src.add_argument("--path", choices=PATH_NAMES, help="standard input path")
    p.add_argument("--out", required=True, help="report folder (new, empty, or written by "
                   "a previous run)")
    bounded(p, "--step", float, *COMMUNICATION_STEP_S, 0.01,
            "communication step [s] (default 0.01)", "s")
    add_noise_arguments(p)
    p.add_argument("--map", action="append", default=[], type=_argument_type(parse_map),
                   metavar="FMU:NAME=COMMON,...",
                   help="name map of one FMU (its file name or path): its variable NAME is "
                   "the input column or output COMMON (repeat per FMU), e.g. "
                   "--map CAND.fmu:Wf=W_f,A8=A_n,N2=n_HC")
    p.add_argument("--outputs", type=_argument_type(_parse_outputs), metavar="NAME,...",
                   help="compare only these outputs (default: every shared output)")
    p.add_argument("--ranges", metavar="FILE", help='normalisation ranges, JSON {"OUTPUT": '
                   "[low, high], ...} in the reference's units")
    default = Band()
    bounds = ", ".join(f"{k} {lo:g}..{hi:g}" for k, (lo, hi) in BAND_BOUNDS.items())
    p.add_argument("--band", type=_argument_type(parse_band), default=default,
                   metavar="abs=A,rel=R,shift=S",
                   help=f"tolerance band: half-width A (normalised) + R x |reference|, time "
                   f"shift S [s] (default abs={default.abs:g},rel={default.rel:g},"
                   f"shift={default.shift_s:g}) [range {bounds}]")
    limits = ", ".join(f"{k} {lo:g}..{hi:g}" for k, (_, lo, hi) in LIMITS.items())
    p.add_argument("--fail-on", type=_argument_type(parse_limits), metavar="LIMITS",
                   help="exit 1 with a table when a limit is exceeded, e.g. "
                   "rmse=0.01,max_abs=0.05,band (band: no sample outside the band; r2 and "
                   f"fit_percent are lower limits) [range {limits}]")
    p.add_argument("--skip-linear", action="store_true",
                   help="do not record the EME FMUs' local linear model outputs (A_i_j ...): "
                   "faster, and the timing then excludes their linearization")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(handler=run)


def run(args):
    """Run the side-by-side validation and write the report.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed ``validate`` arguments.

    Returns
    -------
    int
        0, or :data:`EXIT_LIMITS` when a ``--fail-on`` limit is exceeded.
    """
    import pathlib

    from ..cosim.compare import check_comparable, compare, read_ranges
    from ..cosim.limits import failure_table, failures
    from ..cosim.report import write_report
    from ..cosim.sidebyside import check_maps, communication_grid, read_inputs, \
        run_side_by_side
    from ..data.atomic import check_output_dir
    from ..data.paths import standard_path
    from ..errors import InputDataError
    from ..progress import Progress

    # refused before the run, not after minutes of co-simulation
    check_output_dir(args.out, "--out")
    fmus = [args.reference] + list(args.candidate)
    _check_not_inside(args.out, fmus + [args.input, args.ranges])
    maps = {}
    for fmu, mapping in args.map:
        if fmu in maps:
            raise InputDataError(f"--map for {fmu} given twice; expected one --map per FMU")
        maps[fmu] = mapping
    check_maps(maps, fmus)
    ranges = read_ranges(args.ranges) if args.ranges else None
    if args.input:
        table = read_inputs(args.input)
        source = pathlib.Path(args.input).name
    else:
        table = standard_path(args.path, dt_s=args.step, seed=args.seed, noise=args.noise)
        source = args.path
    n_points = len(communication_grid(table, args.step)[0])
    with Progress(n_points, label="validate", quiet=args.quiet) as progress:
        result = run_side_by_side(args.reference, args.candidate, table, step_s=args.step,
                                  progress=progress, record_linear=not args.skip_linear,
                                  maps=maps, before_run=check_comparable(args.outputs, ranges))
    metrics = compare(result, args.outputs, ranges, args.band)
    write_report(result, args.out, title=f"FMU side-by-side validation: {source}",
                 metrics=metrics, outputs=args.outputs, ranges=ranges, band=args.band,
                 limits=args.fail_on)
    for name, entry in metrics["candidates"].items():
        errors = [m["max_abs"] for m in entry["outputs"].values() if m["max_abs"] is not None]
        worst = f"{max(errors):.4g}" if errors else "undefined"
        outside = sum(m["band"]["samples_outside"] for m in entry["outputs"].values())
        rtf = entry["realtime_factor"]
        print(f"{name}: max |error| {worst} (normalised), {outside} samples outside the band, "
              f"real-time factor " + ("undefined" if rtf is None else f"{rtf:.3g}"))
    print(f"report: {pathlib.Path(args.out) / 'index.html'}")
    if args.fail_on:
        failed = failures(metrics, args.fail_on)
        if failed:
            print(f"validate: {len(failed)} limit(s) exceeded (--fail-on):")
            print(failure_table(failed))
            return EXIT_LIMITS
        print("validate: every --fail-on limit met")
    return 0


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
