"""CLI command ``eme-cosim envelope --out DIR``: corrected EME models over the flight envelope."""

from .arguments import GRID_LEVELS, bounded, check_outputs
from .ncl import envelope_grid_options

#: Climb duration bounds [s].
CLIMB_S = (10.0, 3600.0)


def register(subparsers):
    """Add the ``envelope`` command."""
    p = subparsers.add_parser(
        "envelope", help="report: corrected EME and envelope family vs the NCL over the "
        "envelope",
        description="Steady error maps of a corrected EME model and of an envelope family at "
        "the envelope grid, and a climb (0 -> 10 km, Ma 0.2 -> 0.8) on the NCL and the "
        "family side by side; writes envelope.png, error_maps.png, climb.png, climb.csv and "
        "envelope_eme.json into --out (docs/envelope.md).")
    envelope_grid_options(p)
    p.add_argument("--corrected", default=None, help="corrected model file (default "
                   "models/envelope/ncl_nhc_an_corrected.json)")
    p.add_argument("--family", default=None, help="family file (default "
                   "models/envelope/ncl_nhc_an_family.json)")
    bounded(p, "--levels", int, *GRID_LEVELS, 5, "input levels per axis of the steady error "
            "(default 5)")
    bounded(p, "--climb", float, *CLIMB_S, 300.0, "climb duration [s] (default 300)", "s")
    p.add_argument("--climb-in-process", action="store_true",
                   help="run the climb in process (the NCL simulator and the models' "
                   "simulate) instead of as FMUs side by side through the harness")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(handler=run)


def run(args):
    """Write the report folder."""
    from ..data.atomic import check_output_dir
    from ..data.locations import models_dir
    from ..eme.family import EMEFamily, load_model_or_family
    from ..engine import load_turbofan
    from ..errors import ModelFileError
    from ..progress import Progress
    from ..study.envelope import write_eme_envelope_report

    default = models_dir() / "envelope"
    corrected_path = args.corrected or default / "ncl_nhc_an_corrected.json"
    family_path = args.family or default / "ncl_nhc_an_family.json"
    check_outputs([], [("--corrected", corrected_path), ("--family", family_path)])
    check_output_dir(args.out)
    corrected = load_model_or_family(corrected_path)
    if isinstance(corrected, EMEFamily) or corrected.correction is None:
        raise ModelFileError(f"--corrected {corrected_path}: expected a model in corrected "
                             f"variables (eme-cosim identify --corrected)")
    family = load_model_or_family(family_path)
    if not isinstance(family, EMEFamily):
        raise ModelFileError(f"--family {family_path}: expected an envelope family file "
                             f"(format eme-cosim-family)")
    engine = load_turbofan()
    with Progress(args.h_levels * args.ma_levels, "envelope", quiet=args.quiet) as bar:
        doc = write_eme_envelope_report(engine, args.out, corrected, family, args.h_levels,
                                        args.ma_levels, args.levels, args.climb, progress=bar,
                                        fmus=not args.climb_in_process)
    if not args.quiet:
        w = doc["worst_steady"]
        c = doc["climb"]["rmse"]
        print(f"steady max error: corrected SLS {w['corrected_sls']:.4f}, family "
              f"{w['family']:.4f}; climb RMSE: family {c['family']['max']:.4f}, corrected SLS "
              f"{c['corrected_sls']['max']:.4f}; wrote {args.out}")
