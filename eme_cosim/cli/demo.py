"""CLI command ``eme-cosim demo``: the paper's whole study on our engine."""


def register(subparsers):
    """Add the ``demo`` subcommand."""
    p = subparsers.add_parser(
        "demo", help="run the paper's whole study on the built-in engine (make demo)",
        description="Generate the NCL data, identify both EME models, validate them (Table 3), "
        "linearize, export and co-simulate the FMUs, compare with the paper's presets, and "
        "write OUT/index.html and OUT/metrics.json. The run is built in a temporary folder "
        "beside OUT and renamed to OUT only when it succeeded; an existing OUT must be empty "
        "or written by a previous demo run (nothing else is ever deleted).")
    p.add_argument("--out", default="reports/demo", help="output folder: new, empty, or "
                   "written by a previous demo run (default reports/demo)")
    p.add_argument("--fast", action="store_true",
                   help="reduced run (coarser grid, fewer Jacobian points) for tests")
    p.add_argument("--quiet", action="store_true", help="no progress display")
    p.set_defaults(handler=run)


def run(args):
    """Run the demo and print where the report is."""
    from ..study.demo import run_demo

    run_demo(args.out, fast=args.fast, quiet=args.quiet)
    if not args.quiet:
        print(f"report: {args.out}/index.html")
