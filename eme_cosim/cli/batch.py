"""CLI command ``eme-cosim batch``: a study of many co-simulation cases on Dask."""

from .arguments import EXIT_INTERRUPTED, bounded

#: Worker processes or threads of ``batch --workers`` and ``ncl steady --workers``.
WORKERS = (1, 1024)
SCHEDULER_HELP = ("where the cases run: local (default: a Dask LocalCluster of --workers "
                  "single-threaded processes), processes (dask's multiprocessing scheduler), "
                  "threads (dask's threaded scheduler, one FMU instance per thread), serial "
                  "(no Dask, in this process), or the address of a running Dask scheduler "
                  "(tcp://host:8786; the FMUs are shipped to its workers)")


def add_scheduler_arguments(parser, default="local"):
    """``--scheduler`` and ``--workers`` (shared with ``ncl steady``).

    Parameters
    ----------
    parser : argparse.ArgumentParser
        Where to add them.
    default : str or None
        Default scheduler.
    """
    parser.add_argument("--scheduler", default=default, metavar="SCHEDULER",
                        type=_scheduler, help=SCHEDULER_HELP)
    bounded(parser, "--workers", int, *WORKERS, 2, "worker processes or threads (default 2)")


def _scheduler(text):
    import argparse

    from ..batch.runner import LOCAL_SCHEDULERS
    from ..data.names import shown

    if text in LOCAL_SCHEDULERS or (text.startswith(("tcp://", "tls://", "ws://", "wss://",
                                                     "inproc://", "ucx://"))
                                    and len(text.split("://", 1)[1]) > 0):
        return text
    raise argparse.ArgumentTypeError(f"{shown(text)} is not a scheduler; expected "
                                     f"{', '.join(LOCAL_SCHEDULERS)} or an address "
                                     f"tcp://host:port")


def register(subparsers):
    """Add the ``batch`` subcommand."""
    p = subparsers.add_parser(
        "batch", help="run a study of many co-simulation cases (Dask)",
        description="Run every case of a study file (FMUs, scenarios, parameter axes, "
        "metrics; docs/batch.md) on Dask and write DIR/cases.parquet (one row per "
        "case: case, axis values, status, wall_s, metrics), the kept time series "
        "(DIR/series/) and DIR/index.html. Finished cases are written as they come; Ctrl-C "
        "stops cleanly keeping them and --resume completes the study.")
    p.add_argument("study", nargs="?", metavar="STUDY", help="study file (TOML)")
    p.add_argument("--out", metavar="DIR", help="output folder (new or empty; with --resume "
                   "a folder of a previous run of the same study)")
    add_scheduler_arguments(p)
    p.add_argument("--resume", action="store_true",
                   help="skip the cases already in --out (finished or failed)")
    p.add_argument("--retry-failed", action="store_true",
                   help="with --resume: run the failed cases again (their rows are "
                   "replaced); without it a failed case counts as done")
    p.add_argument("--quiet", action="store_true", help="no progress bar, no summary line")
    p.add_argument("--example", metavar="FILE",
                   help="write a documented example study (24 cases) to FILE and exit")
    p.set_defaults(handler=run)


def run(args):
    """Write the example, or load, validate and run the study."""
    import pathlib

    from ..errors import InputDataError

    if args.example:
        if args.study or args.out:
            raise InputDataError("--example FILE writes the example study only; expected no "
                                 "STUDY and no --out with it")
        from ..batch.example import example_text
        from .arguments import check_outputs
        from ..data.atomic import write_text

        check_outputs([("--example", args.example)])
        write_text(args.example, example_text(pathlib.Path(args.example).name))
        print(f"wrote {args.example}: run it with eme-cosim batch {args.example} --out DIR")
        return 0
    if not args.study or not args.out:
        raise InputDataError("batch needs STUDY and --out DIR (or --example FILE)")
    if args.retry_failed and not args.resume:
        raise InputDataError("--retry-failed applies to --resume (a new run runs every "
                             "case); expected --resume --retry-failed")
    from ..batch.runner import Interrupted, run_study
    from ..batch.study import load_study
    from ..data.atomic import check_distinct

    study = load_study(args.study)
    check_distinct([("--out", args.out)], [("STUDY", args.study)])
    out = pathlib.Path(args.out).resolve()
    if out in pathlib.Path(args.study).resolve().parents:
        raise InputDataError(f"the study file {args.study!r} is inside --out {args.out!r}; "
                             f"expected it outside the output folder")
    try:
        result = run_study(study, args.out, scheduler=args.scheduler, workers=args.workers,
                           resume=args.resume, quiet=args.quiet,
                           retry_failed=args.retry_failed)
    except Interrupted as exc:
        import sys
        print(f"eme-cosim: {exc}", file=sys.stderr)
        return EXIT_INTERRUPTED
    except KeyboardInterrupt:   # while the FMUs were built: the folder was not created yet
        import sys
        print("eme-cosim: interrupted before the first case; nothing written", file=sys.stderr)
        return EXIT_INTERRUPTED
    if not args.quiet:
        print(f"{result.total} cases: {result.skipped} already done, {result.ran} run "
              f"({result.failed} failed) in {result.wall_s:.1f} s; results: "
              f"{pathlib.Path(args.out) / 'cases.parquet'}, summary: "
              f"{pathlib.Path(args.out) / 'index.html'}")
        if result.failed:
            print(f"{result.failed} case(s) failed (their status is the message); "
                  f"--resume --retry-failed runs them again")
    return 0
