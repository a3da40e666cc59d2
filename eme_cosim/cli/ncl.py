"""CLI commands ``eme-cosim ncl steady|simulate|linearize|envelope``: the reference NCL turbofan.

Every command takes the flight condition (``--altitude`` [m], ``--mach``, ``--dt-isa`` [K];
default sea-level static, standard day) and records it in its output: CSV files carry the
columns ``H``, ``Ma``, ``dT_ISA`` (constant within a file; per-row columns let a later
corrected identification or a climb profile read them), JSON files a ``flight_condition``
field.
"""

from ..data.variables import ENGINE_INPUTS, FLIGHT_COLUMNS, VARIABLES
from .arguments import (ALTITUDE_M, DT_ISA_K, ENVELOPE_LEVELS, GRID_LEVELS, MACH, NCL_STEP_S,
                        bounded, check_outputs)
from .batch import add_scheduler_arguments

STEADY_COLUMNS = ("W_f", "A_n", "n_HC", "n_LC", "EPR", "PR_C", "T_t4", "F_n", "SM_fan", "SM_HPC")
SIM_COLUMNS = ("time",) + STEADY_COLUMNS


def envelope_grid_options(parser):
    """``--out`` (a report folder) and the envelope grid ``--h-levels``, ``--ma-levels`` of
    ``ncl envelope`` and ``eme-cosim envelope``."""
    parser.add_argument("--out", required=True, help="output folder (replaced if this command "
                        "wrote it)")
    bounded(parser, "--h-levels", int, *ENVELOPE_LEVELS, 5, "number of altitudes (default 5)")
    bounded(parser, "--ma-levels", int, *ENVELOPE_LEVELS, 5,
            "number of Mach numbers per altitude (default 5)")


def flight_options(parser):
    """Add ``--altitude``, ``--mach`` and ``--dt-isa`` (the envelope box's bounds) to *parser*
    (every ``ncl`` command, and ``linearize`` of corrected models and families)."""
    for option, name, bounds in (("--altitude", "H", ALTITUDE_M), ("--mach", "Ma", MACH),
                                 ("--dt-isa", "dT_ISA", DT_ISA_K)):
        var = VARIABLES[name]    # the registry's unit and description
        unit = "" if var.unit == "1" else var.unit
        shown_unit = f" [{unit}]" if unit else ""
        bounded(parser, option, float, *bounds, 0.0,
                f"{var.description}, {name}{shown_unit} (default 0)", unit)


def register(subparsers):
    """Add ``ncl`` and its subcommands to *subparsers*."""
    p = subparsers.add_parser("ncl", help="reference nonlinear component-level turbofan",
                              description="Steady grid, transient simulation, linearisation "
                              "and flight-envelope map of the reference NCL turbofan "
                              "(physical units in and out).")
    sub = p.add_subparsers(dest="ncl_command", metavar="SUBCOMMAND")
    sub.required = True

    s = sub.add_parser("steady", help="steady states over the paper's input grid (Figure 1)",
                       description="Steady states: at each W_f level, A_n stepped through its "
                       "levels over the paper's input rectangle (W_f scaled to the flight "
                       "condition as corrected fuel flow); one CSV row per point.")
    s.add_argument("--out", required=True, help="output CSV file")
    bounded(s, "--wf-levels", int, *GRID_LEVELS, 10, "number of W_f levels (default 10)")
    bounded(s, "--an-levels", int, *GRID_LEVELS, 10, "number of A_n levels (default 10)")
    flight_options(s)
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
    flight_options(m)
    m.add_argument("--models-dir", default=None, help="models folder (default: built-in)")
    m.add_argument("--quiet", action="store_true", help="no progress bar")
    m.set_defaults(handler=run_simulate)

    li = sub.add_parser("linearize", help="finite-difference A, B, C, D at steady points",
                        description="Linear models (normalised units) at the steady points "
                        "given by the W_f, A_n columns of a CSV (e.g. `ncl steady` output; "
                        "its H, Ma, dT_ISA columns, if any, must match the flight options).")
    li.add_argument("--at", required=True, help="CSV with columns W_f, A_n")
    li.add_argument("--out", required=True, help="output JSON file")
    flight_options(li)
    li.add_argument("--models-dir", default=None, help="models folder (default: built-in)")
    li.add_argument("--quiet", action="store_true", help="no progress bar")
    li.set_defaults(handler=run_linearize)

    e = sub.add_parser("envelope", help="steady map over the flight envelope (folder + plot)",
                       description="Steady states at a grid of flight conditions over the "
                       "envelope (altitudes, and Mach numbers between the ceiling and floor "
                       "lines), each over the paper's input rectangle scaled to the condition; "
                       "writes envelope.csv, envelope.json and envelope.png into --out.")
    envelope_grid_options(e)
    bounded(e, "--wf-levels", int, *GRID_LEVELS, 10, "number of W_f levels (default 10)")
    bounded(e, "--an-levels", int, *GRID_LEVELS, 10, "number of A_n levels (default 10)")
    bounded(e, "--dt-isa", float, *DT_ISA_K, 0.0,
            "ambient temperature offset from ISA dT_ISA [K] (default 0)", "K")
    e.add_argument("--models-dir", default=None, help="models folder (default: built-in)")
    add_scheduler_arguments(e, default=None)
    e.add_argument("--quiet", action="store_true", help="no progress bar")
    e.set_defaults(handler=run_envelope)


def _engine(args):
    """The engine, at the flight condition of the options (checked against the envelope)."""
    from ..engine import load_turbofan
    from ..engine.ambient import FlightCondition
    flight = FlightCondition(args.altitude, args.mach, args.dt_isa)   # before the engine loads
    engine = load_turbofan(args.models_dir)
    engine.set_flight_condition(flight)
    return engine


def _with_flight(table, engine):
    """*table* with the constant columns H, Ma, dT_ISA of the engine's flight condition."""
    import numpy as np

    from ..data.table import Table
    n = table.n_rows
    fc = engine.flight.as_dict()
    return Table([(c, table[c]) for c in table] + [(c, np.full(n, fc[c])) for c in FLIGHT_COLUMNS])


def run_steady(args):
    """Write the steady grid."""
    from ..data.table import write_table
    from ..engine.grid import steady_grid
    from ..progress import Progress

    check_outputs([("--out", args.out)])
    engine = _engine(args)
    with Progress(args.wf_levels * args.an_levels, "steady", quiet=args.quiet) as bar:
        if args.scheduler is not None:
            from ..batch.steady import steady_grid_on
            table = steady_grid_on(args.scheduler, args.workers, args.wf_levels,
                                   args.an_levels, args.models_dir, progress=bar,
                                   flight=engine.flight.as_dict())
        else:
            table = steady_grid(engine, args.wf_levels, args.an_levels, progress=bar)
    write_table(args.out, _with_flight(table, engine), STEADY_COLUMNS + FLIGHT_COLUMNS)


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
    write_table(args.out, _with_flight(result, engine), SIM_COLUMNS + FLIGHT_COLUMNS)


def run_linearize(args):
    """Linearise at every row of the --at file."""
    from ..data.atomic import write_json
    from ..data.table import read_table
    from ..errors import InputDataError
    from ..progress import Progress

    check_outputs([("--out", args.out)], [("--at", args.at)])
    table = read_table(args.at, required=ENGINE_INPUTS, nonnegative=ENGINE_INPUTS)
    engine = _engine(args)
    fc = engine.flight.as_dict()
    for col in FLIGHT_COLUMNS:
        if col in table:
            bad = [float(v) for v in table[col] if float(v) != fc[col]]
            if bad:
                raise InputDataError(f"{args.at}: column {col} holds {bad[0]!r}, but the flight "
                                     f"condition is {col} = {fc[col]!r}; expected the options "
                                     f"--altitude/--mach/--dt-isa to match the file")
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
           "flight_condition": fc, "scaling": engine.scaling.to_dict(), "points": points}
    write_json(args.out, doc)


def run_envelope(args):
    """Write the envelope map folder."""
    from ..data.atomic import check_output_dir
    from ..engine import load_turbofan
    from ..progress import Progress
    from ..study.envelope import write_envelope_report

    check_output_dir(args.out)
    engine = load_turbofan(args.models_dir)
    with Progress(args.h_levels * args.ma_levels, "envelope", quiet=args.quiet) as bar:
        mapper = None
        if args.scheduler is not None:     # one task per flight condition (batch machinery)
            from ..batch.steady import envelope_map_on

            def mapper(_engine, conditions, wf_levels, an_levels, progress):
                return envelope_map_on(args.scheduler, args.workers, conditions, wf_levels,
                                       an_levels, args.models_dir, progress)
        doc = write_envelope_report(engine, args.out, args.h_levels, args.ma_levels,
                                    args.wf_levels, args.an_levels, args.dt_isa, progress=bar,
                                    mapper=mapper)
    if not args.quiet:
        print(f"{doc['converged']} of {doc['points']} steady points converged over "
              f"{len(doc['conditions'])} flight conditions in {doc['seconds']:.1f} s; "
              f"wrote {args.out}")
