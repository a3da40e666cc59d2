"""Benchmark: the paper's Table 3 cases with and without the plateau-end correction (issue 9).

``python benchmarks/settle_correction.py`` runs the NCL engine on the steady grid and the
paths path12, pathnew, path12-noise and path3 (as the demo does), identifies the four Table 3
cases (paper's two-step method) once with ``settle_correction=False`` and once with it, and
prints per case and output the RMSE and R² (normalised units) on the case's scoring path
(path12 for the noisy case) and, for the path12 cases, on path3 (not identified from); then the
completed-Jacobian accuracy against ``engine.linearize`` over the grid + midpoints
(eigenvalue median/max, A/B entry medians) of the two path12 models.
"""

import logging
import sys
import time

import numpy as np

CASES = (("path12", "n_HC,A_n"), ("pathnew", "n_HC,A_n"), ("path12-noise", "n_HC,A_n"),
         ("path12", "W_f,A_n"))
OUTPUTS = ("n_HC", "n_LC", "EPR")


def main():
    """Run the benchmark and print the tables."""
    from eme_cosim.data.paths import standard_path
    from eme_cosim.eme.identify import identify
    from eme_cosim.eme.metrics import compare_responses
    from eme_cosim.engine import load_turbofan
    from eme_cosim.engine.grid import steady_grid
    from eme_cosim.study.jacobian_check import compare_point, default_points, summarise

    logging.basicConfig(level=logging.ERROR)
    engine = load_turbofan()
    steady = steady_grid(engine)
    data = {}
    for name in ("path12", "pathnew", "path12-noise", "path3"):
        table = standard_path(name)
        data[name] = (table, engine.simulate(table["time"], table["W_f"], table["A_n"]))
    lins = [engine.linearize(w, a) for w, a, _ in default_points()]
    for correction in (False, True):
        print(f"\n=== settle_correction={correction}")
        for path, alpha in CASES:
            start = time.perf_counter()
            model = identify(steady, [data[path][1]], alpha.split(","), validate=False,
                             settle_correction=correction)
            elapsed = time.perf_counter() - start
            scored = ["path12" if path == "path12-noise" else path]
            if path == "path12":
                scored.append("path3")
            for on in scored:
                sim = model.simulate(data[on][0])
                m = compare_responses(data[on][1], sim, OUTPUTS, inputs=("W_f", "A_n"),
                                      scaling=engine.scaling)
                text = "  ".join(f"{o} RMSE {m[o]['rmse']:.4f} R2 {m[o]['r2']:.4f}"
                                 for o in OUTPUTS)
                print(f"{path:13s} alpha=({alpha:8s}) on {on:7s}: {text}  [{elapsed:.2f} s]")
            if path == "path12":
                s = summarise([compare_point(model, lin, engine.scaling) for lin in lins])
                eig = "; ".join(f"eig{e['rank']} median {100 * e['median']:.1f} % max "
                                f"{100 * e['max']:.1f} %" for e in s["eigenvalues"])
                print(f"    Jacobians: {eig}; both within 5 % at "
                      f"{100 * s['all_eigenvalues_within_5pct']:.1f} %; A median "
                      f"{100 * s['entries']['A']['median']:.1f} %, B median "
                      f"{100 * s['entries']['B']['median']:.1f} %; stable "
                      f"{model.fit['stability']['stable']}")
    return 0


if __name__ == "__main__":
    np.seterr(all="ignore")
    sys.exit(main())
