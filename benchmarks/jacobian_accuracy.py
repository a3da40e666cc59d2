"""Benchmark: accuracy of EME completed Jacobians against the NCL engine's (issue 9).

``python benchmarks/jacobian_accuracy.py [MODEL.json ...]`` compares each model (default: the
committed ``models/identified/*.json``) with ``engine.linearize`` over the 10 x 10 steady grid
plus the 9 x 9 midpoints (:func:`eme_cosim.study.jacobian_check.jacobian_check`) and prints,
per model: per eigenvalue (sorted by real part, paired by least relative distance) the median
and max relative error and the fraction of points within 5 %; the fraction of points with both
eigenvalues within 5 %; the median and max relative error of the A, B, C, D entries (entries
below 10 % of their matrix's largest excluded). ``--json F`` also writes the full reports.

The engine's linear models are computed once and shared by all models.
"""

import argparse
import pathlib
import sys
import time

ROOT = pathlib.Path(__file__).resolve().parents[1]


def main(argv=None):
    """Run the benchmark and print the table."""
    from eme_cosim.data.atomic import write_json
    from eme_cosim.eme.model import EMEModel
    from eme_cosim.engine import load_turbofan
    from eme_cosim.study.jacobian_check import compare_point, default_points, summarise

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("models", nargs="*")
    parser.add_argument("--json", default=None)
    args = parser.parse_args(argv)
    paths = args.models or sorted(str(p) for p in (ROOT / "models" / "identified").glob("*.json"))
    engine = load_turbofan()
    start = time.perf_counter()
    points = default_points()
    lins = [(engine.linearize(w, a), kind) for w, a, kind in points]
    print(f"engine linearized at {len(lins)} points in {time.perf_counter() - start:.1f} s")
    reports = {}
    for path in paths:
        model = EMEModel.load(path)
        records = []
        for lin, kind in lins:
            rec = compare_point(model, lin, engine.scaling)
            rec["kind"] = kind
            records.append(rec)
        summary = summarise(records)
        reports[path] = {"summary": summary, "points": records}
        print(f"\n{path} (alpha = {', '.join(model.alpha)}), {summary['points']} points")
        for e in summary["eigenvalues"]:
            print(f"  eigenvalue {e['rank']}: median {100 * e['median']:6.2f} %, max "
                  f"{100 * e['max']:7.2f} %, within 5 % at {100 * e['within_5pct']:5.1f} %")
        print(f"  both eigenvalues within 5 %: "
              f"{100 * summary['all_eigenvalues_within_5pct']:.1f} % of points")
        for name, ent in summary["entries"].items():
            if ent["median"] is None:
                continue
            print(f"  {name} entries: median {100 * ent['median']:6.2f} %, max "
                  f"{100 * ent['max']:8.2f} % ({ent['compared']} compared)")
    if args.json:
        write_json(args.json, reports)
    return 0


if __name__ == "__main__":
    sys.exit(main())
