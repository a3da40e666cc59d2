"""Benchmark: issue 9's targets for the local-model method (dynamic degree 3, both alphas).

``python benchmarks/local_accuracy.py`` runs the NCL engine on the 10 x 10 steady grid, the
default local-steps design (``eme-cosim paths local-steps``: 6 x 6 base points, 2 % steps,
1.5-s holds, 594 s of engine time), path12 and path3, identifies both alphas with
``method="local", dynamic_degree=3`` (timed, without the self-validation) and prints:

- the completed-Jacobian accuracy over the grid + midpoints (181 points) against
  ``engine.linearize``: per eigenvalue median / max relative error and the fraction within
  5 %, the fraction of points with both within 5 %, A and B entry medians (targets: >= 90 %,
  worst <= 10 %, medians <= 5 %);
- RMSE and R² per output on path12 and path3, normalised (targets: RMSE <= 0.003,
  R² >= 0.999; neither path was used for the identification);
- the dense-grid stability survey (target: stable);
- the identify time (target < 5 s) and the data's simulated duration (target <= 600 s).

``--gradient-line`` adds, for each alpha, the model whose manifold is a Hermite fit with the
local DC gains of small steps at 11 base points of the controller's default operating line
(``identify --gradient-steps``, as ``models/control/ncl_local_wf_an_t4.json``; 181 s more
engine time), and the manifold slope errors at 21 points of that line for both.
"""

import logging
import sys
import time

import numpy as np

OUTPUTS = ("n_HC", "n_LC", "EPR")


def line_slope_errors(model, engine, points=21):
    """Largest relative error of the manifold's gradient along the default operating line.

    Parameters
    ----------
    model : EMEModel
        Scheduled on W_f, A_n.
    engine : Turbofan
    points : int
        PLA points 0..1.

    Returns
    -------
    dict
        ``{"dnLC_dAn_at_0.5": relative error, "worst_entry": largest error of any state's
        DC gain, relative to that entry's largest |value| on the line}``.
    """
    from eme_cosim.control.design import line_inputs, ncl_linear

    got, want = [], []
    for pla in np.linspace(0, 1, points):
        u = line_inputs(pla)
        lin = ncl_linear(engine, model, u)
        want.append(np.linalg.solve(-lin["A"], lin["B"]))
        got.append(model.em_gradient(u)[:2])
    got, want = np.array(got), np.array(want)
    mid = points // 2
    return {"dnLC_dAn_at_0.5": float(got[mid, 1, 1] / want[mid, 1, 1] - 1),
            "worst_entry": float(np.max(np.abs(got - want) / np.max(np.abs(want), axis=0)))}


def main():
    """Run the benchmark and print the results."""
    import argparse

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--gradient-line", action="store_true",
                        help="also identify with the DC gains of local steps on the "
                        "default operating line (the control model's manifold)")
    args = parser.parse_args()
    from eme_cosim.data.paths import local_steps_path, standard_path
    from eme_cosim.eme.identify import identify
    from eme_cosim.eme.metrics import compare_responses
    from eme_cosim.engine import load_turbofan
    from eme_cosim.engine.grid import steady_grid
    from eme_cosim.study.jacobian_check import compare_point, default_points, summarise

    logging.basicConfig(level=logging.ERROR)
    engine = load_turbofan()
    steady = steady_grid(engine)
    design = local_steps_path()
    local = engine.simulate(design["time"], design["W_f"], design["A_n"])
    print(f"local-steps data: {design['time'][-1]:.0f} s of engine time, "
          f"{len(design['time'])} rows")
    paths = {}
    for name in ("path12", "path3"):
        table = standard_path(name)
        paths[name] = (table, engine.simulate(table["time"], table["W_f"], table["A_n"]))
    lins = [engine.linearize(w, a) for w, a, _ in default_points()]
    variants = {"": {}}
    if args.gradient_line:
        line = local_steps_path(segment=[0.1, 0.6, 0.9, 0.4])
        variants[", + DC gains on the line"] = {"gradient_steps": [engine.simulate(
            line["time"], line["W_f"], line["A_n"])]}
    for alpha, (label, extra) in ((a, v) for a in (("n_HC", "A_n"), ("W_f", "A_n"))
                                  for v in variants.items()):
        start, cpu = time.perf_counter(), time.process_time()
        model = identify(steady, [local], alpha, method="local", dynamic_degree=3,
                         validate=False, **extra)
        elapsed, cpu = time.perf_counter() - start, time.process_time() - cpu
        # CPU time too: on a loaded machine the wall time measures the other jobs
        print(f"\nalpha = {','.join(alpha)}{label}: manifold order {model.em_order}, identify "
              f"{elapsed:.2f} s wall, {cpu:.2f} s CPU (target < 5 s)")
        if alpha == ("W_f", "A_n"):
            e = line_slope_errors(model, engine)
            print(f"  manifold slope on the default line: dn_LC/dA_n at PLA 0.5 "
                  f"{100 * e['dnLC_dAn_at_0.5']:+.2f} %, worst state DC gain "
                  f"{100 * e['worst_entry']:.2f} % of its largest")
        s = summarise([compare_point(model, lin, engine.scaling) for lin in lins])
        for e in s["eigenvalues"]:
            print(f"  eigenvalue {e['rank']}: median {100 * e['median']:.2f} %, max "
                  f"{100 * e['max']:.2f} %, within 5 % at {100 * e['within_5pct']:.1f} %")
        print(f"  both within 5 %: {100 * s['all_eigenvalues_within_5pct']:.1f} % of "
              f"{s['points']} points; A median {100 * s['entries']['A']['median']:.2f} %, "
              f"B median {100 * s['entries']['B']['median']:.2f} %")
        for name, (table, response) in paths.items():
            sim = model.simulate(table)
            m = compare_responses(response, sim, OUTPUTS, inputs=("W_f", "A_n"),
                                  scaling=engine.scaling)
            print(f"  {name}: " + ", ".join(f"{o} RMSE {m[o]['rmse']:.4f} R2 {m[o]['r2']:.5f}"
                                            for o in OUTPUTS))
        st = model.fit["stability"]
        print(f"  stability: worst Re(eig A) {st['dense_worst_real']:.3f} 1/s on "
              f"{st['dense_points']} dense points ({'stable' if st['stable'] else 'UNSTABLE'})")
    return 0


if __name__ == "__main__":
    np.seterr(all="ignore")
    sys.exit(main())
