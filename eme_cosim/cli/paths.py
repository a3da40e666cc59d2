"""CLI command ``eme-cosim paths NAME --out F.csv``: the standard input paths."""

from ..data.paths import (LOCAL_AMPLITUDE, LOCAL_BASE, LOCAL_HOLD_S, LOCAL_SEGMENT_POINTS,
                          PATH_NAMES)
from .arguments import NOISE, PATH_DT_S, SEED, bounded, check_outputs


def register(subparsers):
    """Add the ``paths`` subcommand."""
    p = subparsers.add_parser(
        "paths", help="write a standard input path (time, W_f, A_n) to CSV",
        description="Write a standard input path as CSV with columns time [s], W_f [kg/s], "
        "A_n [m^2]. docs/cli.md (\"Standard input paths\") defines each path.")
    p.add_argument("name", choices=PATH_NAMES + ("local-steps",), help="path name")
    p.add_argument("--out", required=True, help="output CSV file")
    bounded(p, "--dt", float, *PATH_DT_S, 0.01, "sample interval [s] (default 0.01)", "s")
    add_noise_arguments(p)
    bounded(p, "--base", int, *LOCAL_BASE, 6,
            "local-steps: base points per input (default 6: 36 base equilibria)")
    bounded(p, "--amplitude", float, *LOCAL_AMPLITUDE, 0.02,
            "local-steps: step size, fraction of each input's range (default 0.02)")
    bounded(p, "--hold", float, *LOCAL_HOLD_S, 1.5,
            "local-steps: hold of every step [s] (default 1.5; 2x at each base point)", "s")
    p.add_argument("--segment", type=_segment, default=None,
                   help="local-steps: base points on the segment W_f0,A_n0,W_f1,A_n1 "
                   "(normalised inputs, e.g. 0.1,0.6,0.9,0.4: the controller's default "
                   "operating line) instead of the --base x --base rectangle")
    bounded(p, "--segment-points", int, *LOCAL_SEGMENT_POINTS, None,
            "local-steps --segment: base points on the segment, ends included (default 11)")
    p.set_defaults(handler=run)


def _segment(text):
    """``--segment``: four comma-separated numbers."""
    import argparse

    try:
        values = [float(v) for v in text.split(",")]
    except ValueError:
        values = []
    if len(values) != 4:
        raise argparse.ArgumentTypeError(f"{text!r}; expected four numbers W_f0,A_n0,W_f1,A_n1")
    return values


def add_noise_arguments(parser):
    """``--seed`` and ``--noise`` of the ``path12-noise`` path (shared by ``validate``)."""
    bounded(parser, "--seed", int, *SEED, 0, "noise seed (path12-noise)")
    bounded(parser, "--noise", float, *NOISE, 0.01,
            "noise standard deviation, normalised units (path12-noise; default 0.01)")


def run(args):
    """Write the requested path."""
    from ..data.paths import standard_path
    from ..data.table import write_table

    from ..errors import InputDataError

    if args.segment_points is not None and (args.segment is None or args.name != "local-steps"):
        # it would be ignored: say so rather than write a record the user did not ask for
        raise InputDataError(f"--segment-points is {args.segment_points}; expected only with "
                             f"local-steps --segment")
    check_outputs([("--out", args.out)])
    if args.name == "local-steps":
        from ..data.paths import local_steps_path
        points = {} if args.segment_points is None else {"segment_points": args.segment_points}
        table = local_steps_path(base=args.base, amplitude=args.amplitude, hold_s=args.hold,
                                 dt_s=args.dt, segment=args.segment, **points)
    else:
        table = standard_path(args.name, dt_s=args.dt, seed=args.seed, noise=args.noise)
    write_table(args.out, table)
