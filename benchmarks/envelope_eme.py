"""How far the SLS EME carries over the envelope in corrected variables (steady manifold).

For every condition of the 5 x 5 envelope grid (ISA) and every point of the paper's 10 x 10
input rectangle taken as CORRECTED inputs (W_f / (delta sqrt(theta)) relative to SLS, A_n), the
NCL engine is solved at the condition (physical W_f = corrected x factor) and its outputs are
corrected (n / sqrt(theta), EPR as is); the EME model identified at SLS
(``models/identified/ncl_wf_an.json``) gives its steady outputs at the corrected inputs. The
error is |EME - NCL corrected| over the SLS output range (the normalisation of the model).
At SLS the error is the model's own manifold error; elsewhere it adds what correction does
not capture (real-gas effects, ram: the nozzle pressure ratio rises with Mach).

``--theta-exponent x`` corrects the fuel flow as W_f / (delta theta^x) instead (x = 0.5 is the
classical form the engine uses; a larger x accounts for cp rising with temperature, the
"LHV-consistent" forms of the literature use x ~ 0.6-0.7).

Run ``.venv/bin/python benchmarks/envelope_eme.py [--theta-exponent 0.5]``; prints a table,
not a test.
"""

import argparse
import math
import time

import numpy as np

from eme_cosim.data.locations import models_dir
from eme_cosim.data.scaling import PAPER_INPUT_RANGES
from eme_cosim.eme.model import EMEModel
from eme_cosim.engine import load_turbofan
from eme_cosim.engine.envelope import flight_grid


def main():
    """Print the corrected SLS EME's steady error at every envelope condition."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--theta-exponent", type=float, default=0.5)
    args = parser.parse_args()
    model = EMEModel.load(models_dir() / "identified" / "ncl_wf_an.json")
    engine = load_turbofan()
    conditions, _ = flight_grid(5, 5)
    wf = np.linspace(*PAPER_INPUT_RANGES["W_f"], 10)
    an = np.linspace(*PAPER_INPUT_RANGES["A_n"], 10)
    # EME steady outputs at each corrected input (independent of the condition)
    eme = {}
    for w in wf:
        for a in an:
            u_n = np.array([model.to_norm("W_f", w), model.to_norm("A_n", a)])
            x_n = model.steady_state(u_n)
            y_n = np.asarray(model.output(x_n, u_n), dtype=float)
            eme[(w, a)] = {name: model.to_phys(name, y_n[k])
                           for k, name in enumerate(model.outputs)}
    t0 = time.perf_counter()
    print(f"{'H [m]':>7} {'Ma':>6} {'theta':>6} {'delta':>6} " + " ".join(
        f"{'max ' + n:>10}" for n in model.outputs) + f" {'max all':>8} {'rms all':>8}")
    worst = 0.0
    for fc in conditions:
        engine.set_flight_condition(fc)
        theta, delta = engine._correction
        factor = delta * theta ** args.theta_exponent
        errs = {n: [] for n in model.outputs}
        for w in wf:
            for a in an:
                op = engine.steady_state(float(w * factor), float(a))
                ncl = {"n_HC": op["n_HC"] / math.sqrt(theta),
                       "n_LC": op["n_LC"] / math.sqrt(theta), "EPR": op["EPR"]}
                for n in model.outputs:
                    errs[n].append(abs(eme[(w, a)][n] - ncl[n]) / engine.scaling.span(n))
        all_errs = np.concatenate([errs[n] for n in model.outputs])
        worst = max(worst, float(np.max(all_errs)))
        print(f"{fc.H:7.0f} {fc.Ma:6.3f} {theta:6.3f} {delta:6.3f} " + " ".join(
            f"{max(errs[n]):10.4f}" for n in model.outputs)
            + f" {np.max(all_errs):8.4f} {math.sqrt(np.mean(all_errs ** 2)):8.4f}")
    engine.set_flight_condition(None)
    print(f"worst normalised steady error over the envelope: {worst:.4f} "
          f"({time.perf_counter() - t0:.1f} s)")


if __name__ == "__main__":
    main()
