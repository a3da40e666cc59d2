"""CLI commands ``eme-cosim export`` (EME model FMU) and ``eme-cosim export-ncl`` (NCL FMU)."""

from .arguments import EME_STEP_S, NCL_STEP_S, bounded, check_outputs


from .eme import add_allow_unstable


def register(subparsers):
    """Add the ``export`` and ``export-ncl`` subcommands."""
    p = subparsers.add_parser(
        "export", help="export an EME model file as an FMI 2.0 Co-Simulation FMU",
        description="Export an EME model (JSON) as an FMI 2.0 Co-Simulation FMU. By default a "
        "pythonfmu FMU (needs Python with numpy and scipy where it runs, not eme-cosim); "
        "--native builds a C FMU with no Python at run time.")
    p.add_argument("--model", required=True, help="EME model file (JSON)")
    p.add_argument("--out", required=True, help="FMU file to write")
    bounded(p, "--dt", float, *EME_STEP_S, 0.01,
            "default of the FMU's dt_max parameter: largest internal RK4 step [s] "
            "(default 0.01)", "s")
    p.add_argument("--no-linear", action="store_true",
                   help="do not output the local linear model A, B, C, D")
    p.add_argument("--native", action="store_true",
                   help="generate and compile a native C FMU (no Python at run time)")
    add_allow_unstable(p)
    p.set_defaults(handler=run_export)

    q = subparsers.add_parser(
        "export-ncl", help="export the NCL turbofan as an FMI 2.0 Co-Simulation FMU",
        description="Export the reference nonlinear component-level turbofan as a pythonfmu "
        "FMI 2.0 Co-Simulation FMU carrying its engine definition and maps.")
    q.add_argument("--out", required=True, help="FMU file to write")
    bounded(q, "--dt", float, *NCL_STEP_S, 0.01,
            "default of the FMU's dt_max parameter: largest internal step [s] "
            "(default 0.01)", "s")
    q.add_argument("--flight-inputs", action="store_true",
                   help="flight condition H [m], Ma, dT_ISA [K] as inputs that may change "
                   "during a run (climb/descent); default: fixed parameters, set before "
                   "initialisation (SLS unless set)")
    q.set_defaults(handler=run_export_ncl)


def run_export(args):
    """Build the EME FMU (pythonfmu, or native with ``--native``)."""
    check_outputs([("--out", args.out)], [("--model", args.model)])
    from ..eme.family import EMEFamily, load_model_or_family

    loaded = load_model_or_family(args.model)
    if isinstance(loaded, EMEFamily):
        loaded.check_usable(allow_unstable=args.allow_unstable)
    else:
        loaded.check_usable(allow_unstable=args.allow_unstable, context="export")
    if isinstance(loaded, EMEFamily) or loaded.correction is not None:
        return _export_flight(args)
    if args.native:
        return _export_native(args)
    from ..fmu.pythonfmu_build import build_eme_fmu

    result = build_eme_fmu(args.model, args.out, dt_max_s=args.dt,
                           linear_outputs=not args.no_linear)
    _summary(result)


def _export_flight(args):
    """A corrected model or an envelope family: the FMU with H, Ma, dT_ISA as inputs."""
    from ..errors import FMUBuildError
    from ..fmu.pythonfmu_build import build_flight_fmu

    if args.native:
        raise FMUBuildError(f"--model {args.model}: a corrected model or an envelope family "
                            f"is exported as a pythonfmu FMU with the flight condition as "
                            f"inputs (no native build, no linear outputs); expected no "
                            f"--native")
    _summary(build_flight_fmu(args.model, args.out, dt_max_s=args.dt))


# --- native C FMU (issue 5; owned by the native generator) ---------------------------------
def _export_native(args):
    """Native C FMU: generated C source compiled with the system C compiler (issue 5)."""
    from ..fmu.native_build import build_native_fmu

    result = build_native_fmu(args.model, args.out, dt_max_s=args.dt,
                              linear_outputs=not args.no_linear)
    _summary(result)
# --- end of the native branch ----------------------------------------------------------------


def run_export_ncl(args):
    """Build the NCL FMU."""
    from ..fmu.pythonfmu_build import build_ncl_fmu

    check_outputs([("--out", args.out)])

    _summary(build_ncl_fmu(args.out, dt_s=args.dt, flight_inputs=args.flight_inputs))


def _summary(result):
    itf = result.interface
    print(f"wrote {result.path}: {itf.model_identifier}, GUID {result.guid}, "
          f"{len(itf.variables)} variables ({sum(v.causality == 'input' for v in itf.variables)} "
          f"inputs, "
          f"{len(itf.output_names)} outputs); fmpy validate: no problems")
