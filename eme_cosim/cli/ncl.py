"""CLI commands ``eme-cosim ncl steady|simulate|linearize``: the reference NCL turbofan."""

from .arguments import GRID_LEVELS, NCL_STEP_S, bounded, check_outputs
from .batch import add_scheduler_arguments

STEADY_COLUMNS = ("W_f", "A_n", "n_HC", "n_LC", "EPR", "PR_C", "T_t4", "F_n", "SM_fan", "SM_HPC")
SIM_COLUMNS = ("time",) + STEADY_COLUMNS


def register(subparsers):
    """Add ``ncl`` and its subcommands to *subparsers*."""
    p = subparsers.add_parser("ncl", help="reference nonlinear component-level turbofan",
                              description="Steady grid, transient simulation and linearisation "
                              "of the reference NCL turbofan (physical units in and out).")
    sub = p.add_subparsers(dest="ncl_command", metavar="SUBCOMMAND")
    sub.required = True

    s = sub.add_parser("steady", help="steady states over the paper's input grid (Figure 1)",
                       description="Steady states: at each W_f level, A_n stepped through its "
                       "levels over the paper's input rectangle; one CSV row per point.")
    s.add_argument("--out", required=True, help="output CSV file")
    bounded(s, "--wf-levels", int, *GRID_LEVELS, 10, "number of W_f levels (default 10)")
    bounded(s, "--an-levels", int, *GRID_LEVELS, 10, "number of A_n levels (default 10)")
    s.add_argument("--models-dir", default=None, help="models folder (default: built-in)")
    s.add_argument("--quiet", action="store_true", help="no progress bar")
    add_scheduler_arguments(s, default=None)   # issue 12: the grid on the batch machinery
    s.set_defaults(handler=run_steady)

    m = sub.add_parser("simulate", help="transient response to an input CSV (time, W_f, A_n)",
                       description="Transient response, one output row per input row (same "
                       "times), starting from the steady state of the first row.")
    m.add_argument("--input", required=True, help="input CSV with columns time, W_f, A_n")
    m.add_argument("--out", required=True, help="output CSV file")
    bounded(m, "--dt", float, *NCL_STEP_S, 0.01, "largest internal step [s] (0.01)", "s")
    m.add_argument("--interp", choices=("zoh", "linear"), default="zoh",
                   help="inputs held between rows (zoh, default) or interpolated (linear)")
    m.add_argument("--models-dir", default=None, help="models folder (default: built-in)")
    m.add_argument("--quiet", action="store_true", help="no progress bar")
    m.set_defaults(handler=run_simulate)

    li = sub.add_parser("linearize", help="finite-difference A, B, C, D at steady points",
                        description="Linear models (normalised units) at the steady points "
                        "given by the W_f, A_n columns of a CSV (e.g. `ncl steady` output).")
    li.add_argument("--at", required=True, help="CSV with columns W_f, A_n")
    li.add_argument("--out", required=True, help="output JSON file")
    li.add_argument("--models-dir", default=None, help="models folder (default: built-in)")
    li.add_argument("--quiet", action="store_true", help="no progress bar")
    li.set_defaults(handler=run_linearize)


def _engine(args):
    from ..engine import load_turbofan
    return load_turbofan(args.models_dir)


def run_steady(args):
    """Write the steady grid."""
    from ..data.table import write_table
    from ..engine.grid import steady_grid
    from ..progress import Progress

    check_outputs([("--out", args.out)])
    with Progress(args.wf_levels * args.an_levels, "steady", quiet=args.quiet) as bar:
        if args.scheduler is not None:
            from ..batch.steady import steady_grid_on
            table = steady_grid_on(args.scheduler, args.workers, args.wf_levels,
                                   args.an_levels, args.models_dir, progress=bar)
        else:
            table = steady_grid(_engine(args), args.wf_levels, args.an_levels, progress=bar)
    write_table(args.out, table, STEADY_COLUMNS)


def run_simulate(args):
    """Simulate an input file."""
    from ..data.paths import read_input_path
    from ..data.table import write_table
    from ..progress import Progress

    check_outputs([("--out", args.out)], [("--input", args.input)])
    table = read_input_path(args.input)
    engine = _engine(args)
    with Progress(table.n_rows, "simulate", quiet=args.quiet) as bar:
        result = engine.simulate(table["time"], table["W_f"], table["A_n"], dt_max_s=args.dt,
                                 interp=args.interp, progress=bar)
    write_table(args.out, result, SIM_COLUMNS)


def run_linearize(args):
    """Linearise at every row of the --at file."""
    from ..data.atomic import write_json
    from ..data.table import read_table
    from ..progress import Progress

    check_outputs([("--out", args.out)], [("--at", args.at)])
    table = read_table(args.at, required=["W_f", "A_n"], nonnegative=["W_f", "A_n"])
    engine = _engine(args)
    points = []
    lin = None
    with Progress(table.n_rows, "linearize", quiet=args.quiet) as bar:
        for w_f, a_n in zip(table["W_f"], table["A_n"]):
            lin = engine.linearize(float(w_f), float(a_n))
            points.append({
                "W_f": float(w_f), "A_n": float(a_n),
                "A": lin["A_norm"].tolist(), "B": lin["B_norm"].tolist(),
                "C": lin["C_norm"].tolist(), "D": lin["D_norm"].tolist(),
                "eigenvalues": [[float(e.real), float(e.imag)] for e in lin["eigenvalues"]],
            })
            bar.update(1)
    doc = {"states": list(lin["states"]), "inputs": list(lin["inputs"]),
           "outputs": list(lin["outputs"]), "units": "normalised",
           "scaling": engine.scaling.to_dict(), "points": points}
    write_json(args.out, doc)
