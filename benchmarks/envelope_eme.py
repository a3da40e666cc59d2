"""How far corrected EME models carry over the flight envelope: steady manifold error and path
RMSE against the NCL engine, for the corrected SLS EME and for the envelope family.

Models (``models/envelope/``, ``python models/envelope/generate_family.py``):

- ``ncl_wf_an_corrected.json``: identified at SLS in corrected variables (theta, delta of the
  engine face, corrected time; ``eme-cosim identify --corrected``);
- ``ncl_wf_an_family.json``: 16 corrected models on a (T_s, Ma) grid, bilinearly interpolated.

Errors (:mod:`eme_cosim.study.family`): at each flight condition, the steady outputs over the
paper's 10 x 10 input rectangle scaled to the condition (``steady max``), and the RMSE of the
response on the standard paths path12 and path3 scaled to the condition (``path12``,
``path3``), all in corrected units normalised by the SLS output ranges (``engine.scaling``).

Conditions: ``--set envelope`` the 5 x 5 envelope grid (ISA; ``ncl envelope``'s grid);
``--set between`` the family's cell centres in (T_s, Ma) (each at its standard-day altitude,
or a hot/cold day where T_s has none) and mid-envelope points at ISA-15 K / ISA+15 K: all
between the family's grid points. ``--set climb``: a climb 0 -> 10 km, Ma 0.2 -> 0.8 in 300 s
with a throttle schedule, NCL (in-process transient with the flight condition changing every
row) vs the family, as the envelope report runs it through FMUs.

Run ``.venv/bin/python benchmarks/envelope_eme.py --set between [--paths path12,path3]
[--models family] [--family FILE]``;
prints a table (and CPU seconds), not a test.
"""

import argparse
import time

import numpy as np

from eme_cosim.data.locations import models_dir
from eme_cosim.eme.family import EMEFamily
from eme_cosim.eme.model import EMEModel
from eme_cosim.engine import load_turbofan
from eme_cosim.engine.ambient import FlightCondition
from eme_cosim.engine.envelope import flight_grid
from eme_cosim.study import family as F


def between_conditions():
    """Conditions between the family's grid points (module docstring)."""
    t, m = F.FAMILY_T_S_K, F.FAMILY_MA
    out = []
    for i in range(len(t) - 1):
        for j in range(len(m) - 1):
            out.append(F.condition_for(0.5 * (t[i] + t[i + 1]), 0.5 * (m[j] + m[j + 1])))
    out += [FlightCondition(3000.0, 0.5, -15.0), FlightCondition(7500.0, 0.65, 15.0),
            FlightCondition(10500.0, 0.7, 0.0), FlightCondition(1500.0, 0.3, 15.0)]
    return out


def main():
    """Print the error table."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--set", choices=("envelope", "between", "climb"), default="between")
    parser.add_argument("--paths", default="path12,path3",
                        help="comma-separated standard paths ('' for steady only)")
    parser.add_argument("--models", default="corrected,family")
    parser.add_argument("--family", default=None,
                        help="family file (default models/envelope/ncl_wf_an_family.json; "
                             "e.g. a former version, for before/after)")
    args = parser.parse_args()
    engine = load_turbofan()
    d = models_dir() / "envelope"
    models = {}
    if "corrected" in args.models:
        sls = EMEModel.load(d / "ncl_wf_an_corrected.json")
        models["corrected SLS"] = ((lambda *c: sls), sls.simulate)
    if "family" in args.models:
        fam = EMEFamily.load(args.family or d / "ncl_wf_an_family.json")
        models["family"] = (fam.model_at, fam.simulate)
    if args.set == "climb":
        return climb(engine, models)
    conditions = flight_grid(5, 5)[0] if args.set == "envelope" else between_conditions()
    paths = [p for p in args.paths.split(",") if p]
    t0 = time.process_time()
    worst = {k: {"steady": 0.0, **{p: 0.0 for p in paths}} for k in models}
    print(f"{'model':>14} {'H [m]':>7} {'Ma':>6} {'dT':>5} {'T_s':>7} {'steady max':>10} "
          + " ".join(f"{p:>8}" for p in paths))
    for fc in conditions:
        for label, (model_at, simulate) in models.items():
            st = F.steady_errors(engine, fc, model_at)["max"]
            worst[label]["steady"] = max(worst[label]["steady"], st)
            row = []
            for p in paths:
                r = F.path_errors(engine, fc, simulate, p)["max"]
                worst[label][p] = max(worst[label][p], r)
                row.append(r)
            print(f"{label:>14} {fc.H:7.0f} {fc.Ma:6.3f} {fc.dT_ISA:5.1f} {fc.T_s_K:7.2f} "
                  f"{st:10.4f} " + " ".join(f"{r:8.4f}" for r in row), flush=True)
    for label, w in worst.items():
        print(f"worst {label}: " + ", ".join(f"{k} {v:.4f}" for k, v in w.items()))
    print(f"CPU {time.process_time() - t0:.1f} s")


def climb(engine, models):
    """Print the climb RMSE of each model."""
    table = F.climb_profile()
    t0 = time.process_time()
    ncl = F.ncl_climb(engine, table)
    print(f"NCL climb: CPU {time.process_time() - t0:.1f} s")
    for label, (_, simulate) in models.items():
        t0 = time.process_time()
        out = simulate(table)
        cpu = time.process_time() - t0
        rm = F.rmse_normalised(engine, table, out, ncl)
        print(f"{label}: climb RMSE " + ", ".join(f"{k} {v:.4f}" for k, v in rm.items())
              + f" (CPU {cpu:.1f} s)")


if __name__ == "__main__":
    main()
