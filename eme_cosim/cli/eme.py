"""CLI commands of the EME models: identify, simulate, linearize, metrics, show."""

from ..data.variables import ENGINE_INPUTS, ENGINE_UNITS
from ..eme.derivatives import DEFAULT_DEGREE, DEFAULT_WINDOW
from ..fmu.backends import BACKENDS
from .arguments import (DERIVATIVE_DEGREE, DERIVATIVE_WINDOW, DYNAMIC_DEGREE, EM_ORDER,
                        EME_STEP_S, bounded, check_outputs)
from .ncl import flight_options


def _names(text):
    return [n.strip() for n in text.split(",") if n.strip()]


def _gradient_weight(text):
    """``--gradient-weight``: ``auto`` or a number, checked by identify's rule
    (:func:`eme_cosim.eme.manifold_fit.checked_gradient_weight`)."""
    import argparse

    from ..eme.manifold_fit import checked_gradient_weight
    from ..errors import IdentificationError

    if text == "auto":
        return text
    try:
        value = float(text)
    except ValueError:
        value = text        # not a number: the rule names it as given
    try:
        return checked_gradient_weight(value)
    except IdentificationError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def add_allow_unstable(parser):
    """The ``--allow-unstable`` option of the commands that use a model (EMEModel.check_usable)."""
    parser.add_argument("--allow-unstable", action="store_true",
                        help="use a model that is unstable on its domain (or whose manifold is "
                        "far outside its data's range) with a loud warning instead of refusing "
                        "it; a model that overflows is refused regardless")


def register(subparsers):
    """Add the ``identify``, ``simulate``, ``linearize``, ``jacobian-check``, ``metrics`` and
    ``show`` commands."""
    p = subparsers.add_parser(
        "identify", help="identify an EME model from steady and dynamic CSV data",
        description="Two-step identification (paper Section 3): manifold polynomials from the "
        "steady points, affine dynamics from the dynamic records. Steady CSV: a column per "
        "variable (no time); dynamic CSV: time [s] and every variable, inputs held between "
        "rows. Extra columns are ignored.")
    p.add_argument("--steady", required=True, help="steady-state CSV")
    p.add_argument("--dynamic", required=True, action="append",
                   help="dynamic CSV (repeat for several records)")
    p.add_argument("--alpha", required=True, type=_names,
                   help="scheduling variables, comma separated (e.g. n_HC,A_n)")
    p.add_argument("--out", required=True, help="model file to write (JSON)")
    p.add_argument("--states", type=_names, default=["n_HC", "n_LC"],
                   help="state names (default n_HC,n_LC)")
    p.add_argument("--inputs", type=_names, default=list(ENGINE_INPUTS),
                   help="input names (default W_f,A_n)")
    p.add_argument("--outputs", type=_names, default=["EPR"],
                   help="outputs besides the states (default EPR)")
    bounded(p, "--em-order", int, *EM_ORDER, 4, "manifold polynomial order (4)")
    p.add_argument("--scaling", choices=("minmax", "none"), default="minmax",
                   help="normalise by the steady data's ranges (default) or use data as given")
    p.add_argument("--enforce-stability", action="store_true",
                   help="constrain A(alpha) to be Hurwitz on a dense grid of the domain")
    p.add_argument("--cv-order", action="store_true",
                   help="choose the manifold order by leave-one-out cross-validation")
    bounded(p, "--derivative-window", int, *DERIVATIVE_WINDOW, DEFAULT_WINDOW,
            f"Savitzky-Golay window in samples (default {DEFAULT_WINDOW})")
    bounded(p, "--derivative-degree", int, *DERIVATIVE_DEGREE, DEFAULT_DEGREE,
            f"Savitzky-Golay polynomial degree, at most the window - 2 (default "
            f"{DEFAULT_DEGREE})")
    p.add_argument("--method", choices=("paper", "local"), default="paper",
                   help="paper: the two-step method on staircase records (default); local: "
                   "records of small steps around base equilibria (e.g. `eme-cosim paths "
                   "local-steps`), one intercept per base point, G(alpha), H(alpha) fitted "
                   "jointly")
    p.add_argument("--gradient-steps", action="append", default=[],
                   help="CSV of small steps around base equilibria (e.g. `eme-cosim paths "
                   "local-steps --segment ...` simulated) whose local DC gains the manifold "
                   "fits as gradients beside the steady values (a Hermite fit; repeat for "
                   "several records; not used for the dynamics)")
    p.add_argument("--gradient-weight", type=_gradient_weight, default="auto",
                   help="with --gradient-steps: 'auto' (default) chooses the manifold order "
                   "4..8 (instead of --em-order) and the weight by held-out value and "
                   "gradient errors; a number >= 0 is the weight (a length in normalised "
                   "alpha: a slope error e costs as much as a value error W e) at --em-order")
    bounded(p, "--dynamic-degree", int, *DYNAMIC_DEGREE, 1,
            "total degree in alpha of every G and H entry (default 1, the paper's affine "
            "Eq. 13/16); higher-degree terms are named k_<entry>_x<exponents>")
    p.add_argument("--no-settle-correction", action="store_true",
                   help="do not subtract, on each settled plateau, the manifold polynomial's "
                   "error at the plateau's end from the deviations of its rows (the correction "
                   "is on by default: it removes the bias toward zero dynamics that the "
                   "manifold error gives settled rows)")
    p.add_argument("--corrected", action="store_true",
                   help="identify in corrected variables (theta = Tt2/288.15 K, delta = "
                   "Pt2/101325 Pa of each row's flight condition: n/sqrt(theta), "
                   "W_f/(delta sqrt(theta)), EPR as is, corrected time t delta/sqrt(theta)); "
                   "needs the H, Ma, dT_ISA columns the ncl commands write; the model file "
                   "records it (format 3) and simulating it needs the flight columns")
    p.add_argument("--name", default=None, help="model name (default: the output file stem)")
    p.set_defaults(handler=run_identify)

    p = subparsers.add_parser(
        "simulate", help="simulate an EME model on an input path",
        description="RK4 simulation from the steady state of the first input row; inputs held "
        "between rows. Writes time, inputs and outputs in the data's units.")
    p.add_argument("--model", required=True,
                   help="model file (JSON), or an envelope family file (models/envelope/)")
    p.add_argument("--input", required=True,
                   help="input CSV: time, W_f, A_n (and H, Ma, dT_ISA for a corrected model "
                   "or a family: the flight condition of each row, held to the next)")
    p.add_argument("--out", required=True, help="result CSV")
    bounded(p, "--dt-max", float, *EME_STEP_S, None,
            "largest RK4 step [s] (default 0.01 s as the FMUs, less for a model with "
            "eigenvalues faster than 100 1/s)", "s")
    p.add_argument("--backend", choices=BACKENDS, default="auto",
                   help="integration loop: compiled C when a C compiler is available, else "
                   "Python (auto, default); python; native (an error without a compiler)")
    add_allow_unstable(p)
    p.set_defaults(handler=run_simulate)

    p = subparsers.add_parser(
        "linearize", help="completed linear models A, B, C, D of an EME model",
        description="Linearization completed by Property 2 (Eq. 6) at the model's steady "
        "points, or at each row of --at (alpha columns, or inputs whose equilibrium is "
        "found). Matrices in normalised units. A corrected model (identify --corrected) or an "
        "envelope family is linearized at the flight condition of --altitude/--mach/--dt-isa: "
        "its variables stay corrected and normalised, A and B are per physical second there "
        "(the corrected-time rates times delta/sqrt(theta)).")
    p.add_argument("--model", required=True, help="model file (JSON)")
    p.add_argument("--at", default=None, help="steady-format CSV of points (default: the "
                   "model's steady grid)")
    p.add_argument("--out", required=True, help="result JSON")
    add_allow_unstable(p)
    flight_options(p)
    p.set_defaults(handler=run_linearize)

    p = subparsers.add_parser(
        "jacobian-check", help="compare a model's completed linear models with the NCL's",
        description="Ground truth for Property 1: at each steady point (default: the 10 x 10 "
        "steady grid plus its 9 x 9 midpoints) the engine's finite-difference linear model and "
        "the model's completed one at the engine's equilibrium alpha; eigenvalues of both "
        "(paired), relative errors of each eigenvalue and of the A, B, C, D entries (entries "
        "below 10 %% of their matrix's largest excluded, C/D rows of the outputs that are not "
        "states), max/median summaries. Engine-normalised units.")
    p.add_argument("--model", required=True, help="model file (JSON)")
    p.add_argument("--at", default=None, help="CSV with columns W_f, A_n (default: grid and "
                   "midpoints)")
    p.add_argument("--out", required=True, help="result JSON")
    p.add_argument("--models-dir", default=None, help="engine models folder (default: built-in)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    add_allow_unstable(p)
    p.set_defaults(handler=run_jacobian_check)

    p = subparsers.add_parser(
        "metrics", help="accuracy metrics of a response against a reference",
        description="SSE, RMSE, R^2, max abs error, fit % and plateau end errors per output, "
        "on the rows whose times both files share; normalised by the model's scaling when "
        "--model is given.")
    p.add_argument("--reference", required=True, help="reference response CSV")
    p.add_argument("--candidate", required=True, help="candidate response CSV")
    p.add_argument("--model", default=None, help="model file giving outputs and scaling")
    p.add_argument("--out", required=True, help="result JSON")
    p.set_defaults(handler=run_metrics)

    p = subparsers.add_parser(
        "show", help="print a model's coefficient tables (paper Tables 2, 4, 5, 6)",
        description="Print the manifold and dynamic coefficients laid out like the paper.")
    p.add_argument("model", help="model file (JSON)")
    p.set_defaults(handler=run_show)


# --------------------------------------------------------------------------- identify
def run_identify(args):
    """Identify and write the model file; print a short fit summary."""
    import pathlib
    import time

    from .. import __version__
    from ..data.provenance import identification_provenance
    from ..data.table import read_table
    from ..eme.identify import identify
    from ..errors import InputDataError

    window, degree = args.derivative_window, args.derivative_degree
    if degree > window - 2:
        # refused rather than reduced: the provenance then records the degree actually used
        raise InputDataError(f"--derivative-degree is {degree}; expected at most "
                             f"--derivative-window - 2 = {window - 2}")
    check_outputs([("--out", args.out)], [("--steady", args.steady)]
                  + [("--dynamic", d) for d in args.dynamic]
                  + [("--gradient-steps", d) for d in args.gradient_steps])
    names = list(dict.fromkeys(args.states + args.inputs + args.outputs))
    steady = read_table(args.steady, required=names)
    dynamic = [read_table(d, required=["time"] + names, time_column="time")
               for d in args.dynamic]
    units = {n: ENGINE_UNITS.get(n, "1") for n in names}
    if args.scaling == "none":
        units = {n: "1" for n in names}
    provenance = identification_provenance(
        f"eme-cosim {__version__}", args.steady, args.dynamic,
        settings={"alpha": args.alpha, "em_order": args.em_order, "scaling": args.scaling,
                  "enforce_stability": args.enforce_stability, "cv_order": args.cv_order,
                  "settle_correction": not args.no_settle_correction,
                  "dynamic_degree": args.dynamic_degree, "method": args.method})
    provenance["settings"]["derivatives"] = {"method": "Savitzky-Golay within plateaus",
                                             "window": window, "degree": degree}
    gradient_steps = [read_table(d, required=["time"] + names, time_column="time")
                      for d in args.gradient_steps]
    if gradient_steps:
        from ..data.provenance import file_record
        provenance["gradient_steps"] = [file_record(d, str(d)) for d in args.gradient_steps]
        provenance["settings"]["gradient_weight"] = args.gradient_weight
    correction = None
    if args.corrected:
        from ..eme.corrected import correct_records

        correction, steady, dynamic = correct_records(steady, dynamic, names, units)
        provenance["settings"]["corrected"] = correction.to_dict()
    start = time.perf_counter()
    model = identify(steady, dynamic, alpha=args.alpha, states=args.states, inputs=args.inputs,
                     outputs=args.outputs, em_order=args.em_order, scaling=args.scaling,
                     enforce_stability=args.enforce_stability, cv_order=args.cv_order,
                     units=units, provenance=provenance,
                     name=args.name or pathlib.Path(args.out).stem,
                     derivative_window=window, derivative_degree=degree,
                     settle_correction=not args.no_settle_correction,
                     dynamic_degree=args.dynamic_degree, method=args.method,
                     gradient_steps=gradient_steps, gradient_weight=args.gradient_weight)
    elapsed = time.perf_counter() - start
    model.correction = correction
    model.save(args.out)
    _print_summary(model, elapsed, args.out)


def _print_summary(model, elapsed_s, out):
    fit = model.fit
    print(f"identified {model.name}: alpha = {', '.join(model.alpha)}, order "
          f"{model.em_order}, dynamic degree {model.dynamic_degree}, {elapsed_s:.2f} s -> "
          f"{out}")
    for var, rep in fit["manifold"]["variables"].items():
        grad = (f", gradient RMSE {rep['gradient_rmse']:.4g}" if "gradient_rmse" in rep
                else "")
        print(f"  EM {var:>6}: error {rep['error_min']:+.4f} .. {rep['error_max']:+.4f}, "
              f"RMSE {rep['rmse']:.4g}{grad}")
    if "gradient_weight" in fit["manifold"]:
        print(f"  EM gradients at {fit['manifold']['gradient_points']} base points, weight "
              f"{fit['manifold']['gradient_weight']:g}")
    settle = fit["dynamics"].get("settle_correction", {})
    corrected = (f", settle correction on {settle['corrected']} of {settle['plateaus']} "
                 f"plateaus" if settle.get("enabled") else "")
    local = fit["dynamics"].get("local")
    if local:
        corrected = (f", local method: {local['groups']} groups around "
                     f"{len(local['base_points'])} base points")
    print(f"  dynamics: {fit['dynamics']['n_rows']} rows, condition number "
          f"{fit['dynamics']['condition_number']:.3g}{corrected}")
    st = fit["stability"]
    print(f"  stability: worst Re(eig A) {st['dense_worst_real']:.4g} 1/s on the dense grid "
          f"({'stable' if st['stable'] else 'UNSTABLE'})")
    for k, val in enumerate(fit.get("validation", [])):
        if "error" in val:
            print(f"  record {k + 1}: simulation failed: {val['error']}")
            continue
        text = ", ".join(f"{o} R2 " + ("undefined" if v["r2"] is None else f"{v['r2']:.4f}")
                         for o, v in val.items())
        print(f"  record {k + 1}: {text}")


# --------------------------------------------------------------------------- simulate
def run_simulate(args):
    """Simulate the model on the input CSV and write the response CSV."""
    from ..data.flight import FLIGHT_COLUMNS
    from ..data.table import read_table, write_table
    from ..eme.family import EMEFamily, load_model_or_family
    from ..errors import InputDataError
    from ..fmu import native_sim

    check_outputs([("--out", args.out)], [("--model", args.model), ("--input", args.input)])
    model = load_model_or_family(args.model)
    flight = isinstance(model, EMEFamily) or model.correction is not None
    required = ["time"] + list(model.inputs) + (list(FLIGHT_COLUMNS) if flight else [])
    table = read_table(args.input, required=required, time_column="time")
    if flight:
        # corrected models and families convert per row in Python (no compiled loop yet)
        if args.backend == "native":
            raise InputDataError(f"--backend native: {args.model} is in corrected variables "
                                 f"(per-row flight condition); expected --backend python or "
                                 f"auto")
        result = model.simulate(table, dt_max_s=args.dt_max, allow_unstable=args.allow_unstable)
    else:
        result = native_sim.simulate(model, table, backend=args.backend, dt_max_s=args.dt_max,
                                     allow_unstable=args.allow_unstable)
    write_table(args.out, result)


# --------------------------------------------------------------------------- linearize
def _points(model, path):
    import numpy as np

    from ..data.table import read_table
    from ..errors import InputDataError

    if path is None:
        if not len(model.steady_alpha):
            raise InputDataError(f"model {model.name} stores no steady points; give --at")
        return model.steady_alpha
    table = read_table(path)
    if all(a in table for a in model.alpha):
        cols = [table[a] for a in model.alpha]
        table.require(model.alpha, source=path)
        return np.column_stack([model.to_norm(a, c) for a, c in zip(model.alpha, cols)])
    if all(u in table for u in model.inputs):
        u = np.column_stack([model.to_norm(n, table[n]) for n in model.inputs])
        return np.array([model.steady_alpha_for_inputs(row) for row in u])
    raise InputDataError(f"{path}: needs the scheduling columns {', '.join(model.alpha)} or "
                         f"the input columns {', '.join(model.inputs)}")


def run_linearize(args):
    """Write the completed linear models at the requested points."""
    import numpy as np

    from ..data.atomic import write_json
    from ..data.flight import similarity
    from ..eme.family import EMEFamily, load_model_or_family
    from ..engine.ambient import FlightCondition
    from ..errors import InputDataError

    check_outputs([("--out", args.out)], [("--model", args.model), ("--at", args.at)])
    model = load_model_or_family(args.model)
    fc = FlightCondition(args.altitude, args.mach, args.dt_isa)
    rate = 1.0
    if isinstance(model, EMEFamily):
        model.check_usable(allow_unstable=args.allow_unstable)
        model = model.model_at(fc.H, fc.Ma, fc.dT_ISA)
    if model.correction is not None:
        theta, delta = similarity(fc.H, fc.Ma, fc.dT_ISA)
        rate = 1.0 / model.correction.time_factor(theta, delta)
    elif not fc.is_sls:
        raise InputDataError(f"--altitude/--mach/--dt-isa: {args.model} is a physical model "
                             f"identified at one condition; expected a corrected model or a "
                             f"family to linearize at {fc!r}")
    model.check_usable(allow_unstable=args.allow_unstable, context="linearize")
    points = _points(model, args.at)
    bad = np.argwhere(~np.isfinite(points))
    if bad.size:
        raise InputDataError(f"{args.at}: row {bad[0][0] + 1} has a non-finite value")
    linear = []
    for k, alpha in enumerate(points):
        where = (f"model {model.name}: linear model at point {k + 1} (alpha "
                 f"{', '.join(f'{float(v):.6g}' for v in alpha)})")
        try:
            point = model.linearize(alpha).to_dict()
            if rate != 1.0:     # corrected time -> physical seconds at the condition
                point["A"] = (np.asarray(point["A"]) * rate).tolist()
                point["B"] = (np.asarray(point["B"]) * rate).tolist()
                point["eigenvalues"] = [[re * rate, im * rate]
                                        for re, im in point["eigenvalues"]]
        except np.linalg.LinAlgError:   # numpy refuses the eigenvalues of a non-finite A
            raise InputDataError(f"{where}: A is not finite; the model's coefficients give no "
                                 f"finite linear model there") from None
        _require_finite(point, where)
        linear.append(point)
    result = {"states": list(model.states), "inputs": list(model.inputs),
              "outputs": list(model.outputs), "alpha_names": list(model.alpha),
              "units": "normalised" + (" corrected" if model.correction is not None else ""),
              "flight_condition": fc.as_dict(), "points": linear}
    write_json(args.out, result)


def _require_finite(value, where):
    """Refuse a non-finite number in *value* (a JSON-able dict), naming its field."""
    from ..data.atomic import first_non_finite
    from ..errors import InputDataError

    bad = first_non_finite(value)
    if bad is not None:
        raise InputDataError(f"{where}: {bad} is not finite; the model's coefficients give no "
                             f"finite linear model there")


# --------------------------------------------------------------------------- jacobian-check
def run_jacobian_check(args):
    """Write the EME-vs-NCL linear model comparison and print its summary."""
    from ..data.atomic import write_json
    from ..data.table import read_table
    from ..eme.model import EMEModel
    from ..engine import load_turbofan
    from ..errors import InputDataError
    from ..progress import Progress
    from ..study.jacobian_check import default_points, jacobian_check

    check_outputs([("--out", args.out)], [("--model", args.model), ("--at", args.at)])
    model = EMEModel.load(args.model)
    missing = [v for v in model.inputs if v not in ENGINE_INPUTS]
    if missing:
        raise InputDataError(f"model {model.name}: input(s) {', '.join(missing)} are not the "
                             f"engine's (W_f, A_n); jacobian-check compares with the NCL "
                             f"turbofan")
    model.check_usable(allow_unstable=args.allow_unstable, context="jacobian-check")
    if args.at is None:
        points = default_points()
    else:
        table = read_table(args.at, required=ENGINE_INPUTS, nonnegative=ENGINE_INPUTS)
        points = [(float(w), float(a)) for w, a in zip(table["W_f"], table["A_n"])]
    engine = load_turbofan(args.models_dir)
    with Progress(len(points), "jacobian-check", quiet=args.quiet) as bar:
        result = jacobian_check(model, engine, points, progress=bar)
    write_json(args.out, result)
    summary = result["summary"]
    eig = ", ".join(f"eig {e['rank']} median {100 * e['median']:.2f} % max "
                    f"{100 * e['max']:.2f} %" for e in summary["eigenvalues"])
    print(f"{model.name}: {summary['points']} points; {eig}; all within 5 % at "
          f"{100 * summary['all_eigenvalues_within_5pct']:.1f} % -> {args.out}")


# --------------------------------------------------------------------------- metrics
def run_metrics(args):
    """Compare two response files and write the metrics JSON."""
    import numpy as np

    from ..data.atomic import write_json
    from ..data.table import Table, read_table
    from ..eme.metrics import compare_responses
    from ..errors import InputDataError

    check_outputs([("--out", args.out)], [("--reference", args.reference),
                                          ("--candidate", args.candidate),
                                          ("--model", args.model)])
    ref = read_table(args.reference, required=["time"], time_column="time")
    cand = read_table(args.candidate, required=["time"], time_column="time")
    if args.model:
        from ..eme.model import EMEModel
        model = EMEModel.load(args.model)
        outputs, inputs, scaling = list(model.outputs), list(model.inputs), model.scaling
    else:
        inputs = [c for c in ENGINE_INPUTS if c in ref]
        outputs = [c for c in ref if c != "time" and c not in inputs and c in cand]
        scaling = None
    if not outputs:
        raise InputDataError(f"{args.candidate}: no output column in common with "
                             f"{args.reference}")
    # align on time: keep the rows whose times match to 1e-9 s
    key_r = np.round(ref["time"] * 1e9).astype(np.int64)
    key_c = np.round(cand["time"] * 1e9).astype(np.int64)
    common, i_r, i_c = np.intersect1d(key_r, key_c, return_indices=True)
    if common.size == 0:
        raise InputDataError(f"{args.candidate}: no time in common with {args.reference}")
    ref_a = Table((k, v[i_r]) for k, v in ref.items())
    cand_a = Table((k, v[i_c]) for k, v in cand.items())
    for name in outputs:
        for label, table in (("reference", ref_a), ("candidate", cand_a)):
            if name not in table or not np.all(np.isfinite(table[name])):
                raise InputDataError(f"{label}: column {name} is missing or not finite")
    result = {"reference": str(args.reference), "candidate": str(args.candidate),
              "rows": int(common.size),
              "units": "normalised" if scaling is not None else "as given",
              "outputs": compare_responses(ref_a, cand_a, outputs, inputs=inputs,
                                           scaling=scaling)}
    # atomic, finite numbers only: an undefined metric (R² of a constant reference) is null
    # with its reason, so an existing file is replaced by a complete one or left as it was
    write_json(args.out, result)


# --------------------------------------------------------------------------- show
def run_show(args):
    """Print the coefficient tables."""
    from ..eme.model import EMEModel
    from ..eme.show import format_model

    print(format_model(EMEModel.load(args.model)))
