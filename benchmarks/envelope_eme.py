"""How far corrected EME models carry over the flight envelope: steady manifold error and path
RMSE against the NCL engine, for the corrected SLS EME and for the envelope family.

Models (``models/envelope/``, ``python models/envelope/generate_family.py``):

- ``ncl_nhc_an_corrected.json``: identified at SLS in corrected variables (theta, delta of the
  engine face, corrected time; ``eme-cosim identify --corrected``);
- ``ncl_nhc_an_family.json``: corrected models on a (T_s, Ma) grid, bilinearly interpolated.

Errors (:mod:`eme_cosim.study.family`): at each flight condition, the steady outputs over the
paper's 10 x 10 input rectangle scaled to the condition (``steady``; ``--steady-levels 9``
adds a 9 x 9 rectangle, whose inner points lie between the identification's), and the RMSE of
the response on the standard paths path12 and path3 scaled to the condition (``path12``,
``path3``), all in corrected units normalised by the SLS output ranges (``engine.scaling``).

Condition sets (``--set``, comma-separated):

- ``envelope``: the 5 x 5 envelope grid (``ncl envelope``'s) at ISA, ISA-30 K and ISA+30 K
  (the grid points the envelope refuses, cold days high up, left out), plus the cold-day edge:
  static temperature 200 K (the envelope's coldest, the gas data's limit) at 9, 10.5 and 12 km
  from the ceiling line to Ma 0.8;
- ``between``: conditions between the family's grid points: every cell's centre in (T_s, Ma)
  (a cell whose centre lies outside the envelope, the coldest cells at low Mach, is sampled at
  its envelope point nearest the centre), each at its standard-day altitude or the
  smallest ISA offset that gives its T_s in the envelope, plus mid-envelope points at ISA-15 K,
  ISA+15 K and ISA;
- ``climb``: a climb 0 -> 10 km, Ma 0.2 -> 0.8 in 300 s with a throttle schedule, NCL
  (in-process transient with the flight condition changing every row) vs the family, as the
  envelope report runs it through FMUs.

The NCL's responses are computed once per condition and compared with every model, so
``--family A --family B`` measures a before/after on the same data. A condition a model refuses
(outside a family's grid) is reported as refused. The worst of each metric over the set, and
where, is printed per model.

Run ``.venv/bin/python benchmarks/envelope_eme.py --set between,envelope [--paths path12,path3]
[--models family] [--family FILE ...] [--steady-levels 9]``; prints a table (and CPU seconds),
not a test.
"""

import argparse
import time

import numpy as np

from eme_cosim.data.flight import LAPSE_K_M, T0_K, isa
from eme_cosim.data.locations import models_dir
from eme_cosim.eme.family import EMEFamily
from eme_cosim.eme.model import EMEModel
from eme_cosim.engine import load_turbofan
from eme_cosim.engine.ambient import ENVELOPE, FlightCondition, mach_limits
from eme_cosim.engine.envelope import flight_grid
from eme_cosim.engine.thermo import T_MIN_K
from eme_cosim.errors import OutOfDomainError
from eme_cosim.study import family as F


def envelope_condition(t_s, mach):
    """A condition inside the envelope with static temperature *t_s* at *mach* (the smallest
    |dT_ISA| over altitudes in 10-m steps), or None."""
    best = None
    for h in np.arange(0.0, ENVELOPE["H_m"][1] + 1.0, 10.0):
        dt = t_s - isa(float(h))[0]
        if best is not None and abs(dt) >= abs(best.dT_ISA):
            continue
        try:
            best = FlightCondition(float(h), mach, float(dt))
        except OutOfDomainError:
            pass
    return best


def between_conditions(t_levels=F.FAMILY_T_S_K, ma_levels=F.FAMILY_MA):
    """Conditions between the family's grid points (module docstring)."""
    out = []
    for i in range(len(t_levels) - 1):
        for j in range(len(ma_levels) - 1):
            t_c, m_c = 0.5 * (t_levels[i] + t_levels[i + 1]), 0.5 * (ma_levels[j] + ma_levels[j + 1])
            fc = envelope_condition(t_c, m_c)
            if fc is None:
                # nearest envelope point of the cell interior on a 9 x 9 raster
                cands = []
                for ft in np.linspace(0.1, 0.9, 9):
                    for fm in np.linspace(0.1, 0.9, 9):
                        t = t_levels[i] + ft * (t_levels[i + 1] - t_levels[i])
                        m = ma_levels[j] + fm * (ma_levels[j + 1] - ma_levels[j])
                        cands.append(((ft - 0.5) ** 2 + (fm - 0.5) ** 2, t, m))
                for _, t, m in sorted(cands):
                    fc = envelope_condition(t, m)
                    if fc is not None:
                        break
            if fc is not None:
                out.append(fc)
    out += [FlightCondition(3000.0, 0.5, -15.0), FlightCondition(7500.0, 0.65, 15.0),
            FlightCondition(10500.0, 0.7, 0.0), FlightCondition(1500.0, 0.3, 15.0)]
    return out


def envelope_conditions():
    """The envelope grid at ISA, ISA-30 K, ISA+30 K and the 200 K cold-day edge."""
    out = []
    for dt in (0.0, -30.0, 30.0):
        out += flight_grid(5, 5, dt)[0]
    h_cold = (T0_K - 30.0 - T_MIN_K) / LAPSE_K_M          # ISA-30 K reaches 200 K here
    for h in (h_cold, 10500.0, 12000.0):
        lo, hi = mach_limits(h)
        for ma in np.linspace(lo, hi, 4):
            out.append(FlightCondition(h, float(ma), T_MIN_K - isa(h)[0]))
    return out


def main():
    """Print the error table."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--set", default="between",
                        help="comma-separated: envelope, between, climb")
    parser.add_argument("--paths", default="path12,path3",
                        help="comma-separated standard paths ('' for steady only)")
    parser.add_argument("--models", default="corrected,family")
    parser.add_argument("--family", action="append", default=None,
                        help="family file (default models/envelope/ncl_nhc_an_family.json; "
                             "repeat for a before/after on the same NCL data)")
    parser.add_argument("--steady-levels", type=int, default=None,
                        help="also the steady error on an N x N input rectangle")
    args = parser.parse_args()
    engine = load_turbofan()
    d = models_dir() / "envelope"
    models = {}
    if "corrected" in args.models:
        sls = EMEModel.load(d / "ncl_nhc_an_corrected.json")
        models["corrected SLS"] = ((lambda *c: sls), sls.simulate)
    if "family" in args.models:
        for k, path in enumerate(args.family or [d / "ncl_nhc_an_family.json"]):
            fam = EMEFamily.load(path)
            label = "family" if not args.family or len(args.family) == 1 else f"family{k + 1}"
            print(f"{label}: {path} (T_s {fam.t_levels.round(2).tolist()}, "
                  f"Ma {fam.ma_levels.round(3).tolist()}, "
                  f"order {fam.template.em_order}, dynamic degree {fam.template.dynamic_degree})")
            models[label] = (fam.model_at, fam.simulate)
    sets = args.set.split(",")
    if "climb" in sets:
        climb(engine, models)
    conditions = []
    if "envelope" in sets:
        conditions += envelope_conditions()
    if "between" in sets:
        conditions += between_conditions()
    if not conditions:
        return
    paths = [p for p in args.paths.split(",") if p]
    metrics = ["steady"] + ([f"steady{args.steady_levels}"] if args.steady_levels else []) + paths
    t0 = time.process_time()
    worst = {k: {m: (0.0, None) for m in metrics} for k in models}
    print(f"{'model':>14} {'H [m]':>7} {'Ma':>6} {'dT':>6} {'T_s':>7} "
          + " ".join(f"{m:>8}" for m in metrics))
    for fc in conditions:
        data = {"steady": F.ncl_steady(engine, fc)}
        if args.steady_levels:
            data[metrics[1]] = F.ncl_steady(engine, fc, args.steady_levels, args.steady_levels)
        for p in paths:
            data[p] = F.ncl_path(engine, fc, p)
        for label, (model_at, simulate) in models.items():
            row = []
            try:
                for m in metrics:
                    if m.startswith("steady"):
                        n = args.steady_levels if m != "steady" else 10
                        v = F.steady_errors(engine, fc, model_at, n, n, steady=data[m])["max"]
                    else:
                        v = F.path_errors(engine, fc, simulate, m, ncl=data[m])["max"]
                    row.append(v)
                    if v > worst[label][m][0]:
                        worst[label][m] = (v, fc)
                text = " ".join(f"{v:8.4f}" for v in row)
            except OutOfDomainError as exc:
                text = f"refused ({str(exc)[:70]})"
            print(f"{label:>14} {fc.H:7.0f} {fc.Ma:6.3f} {fc.dT_ISA:6.2f} {fc.T_s_K:7.2f} "
                  + text, flush=True)
    for label, w in worst.items():
        print(f"worst {label}: " + "; ".join(
            f"{m} {v:.4f}" + ("" if fc is None else
                              f" at H {fc.H:.0f} m, Ma {fc.Ma:.3f}, dT {fc.dT_ISA:.2f} K "
                              f"(T_s {fc.T_s_K:.2f} K)")
            for m, (v, fc) in w.items()))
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
