"""NCL speed: real-time factor on path12 at the default step, and time per steady point.

Run ``.venv/bin/python benchmarks/ncl_speed.py [--profile]``. Prints ratios; not a test.
"""

import argparse
import cProfile
import pstats
import time

import numpy as np

from eme_cosim.data.paths import standard_path
from eme_cosim.data.scaling import PAPER_INPUT_RANGES
from eme_cosim.engine import load_turbofan


def main():
    """Measure and print the real-time factor and the steady-point time."""
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--profile", action="store_true", help="print the top functions")
    parser.add_argument("--dt", type=float, default=0.01, help="internal step [s]")
    args = parser.parse_args()
    engine = load_turbofan()
    path = standard_path("path12")
    duration = float(path["time"][-1])

    t0 = time.perf_counter()
    engine.simulate(path["time"], path["W_f"], path["A_n"], dt_max_s=args.dt)
    wall = time.perf_counter() - t0
    steps = (path.n_rows - 1) * max(1, int(round(0.01 / args.dt)))
    print(f"path12: {duration:.0f} s simulated in {wall:.2f} s wall -> real-time factor "
          f"{duration / wall:.1f}x ({1e6 * wall / steps:.0f} us per {args.dt} s step)")

    sim = engine.transient(2.0, 0.29)
    solver = sim.solver
    e0, m0 = solver.evaluations, sim.matches
    for k in range(1000):
        sim.step(2.0 + 0.2 * np.sin(k / 50), 0.29, 0.01)
    print(f"sine-varying fuel, 1000 steps: {(solver.evaluations - e0) / (sim.matches - m0):.2f} "
          f"residual evaluations per match, {(sim.matches - m0) / 1000:.2f} matches per step "
          f"(fresh Jacobians: {solver.jacobians})")

    wf = np.linspace(*PAPER_INPUT_RANGES["W_f"], 10)
    an = np.linspace(*PAPER_INPUT_RANGES["A_n"], 10)
    t0 = time.perf_counter()
    for w in wf:
        for a in an:
            engine.steady_state(float(w), float(a))
    per = (time.perf_counter() - t0) / 100
    print(f"steady state: {1e3 * per:.2f} ms per point (10 x 10 grid, warm-started)")

    x = engine.steady_state(2.0, 0.29).unknowns[:4]
    n = 5000
    t0 = time.perf_counter()
    for _ in range(n):
        engine.evaluate(x, 2.0, 0.29, 13000.0, 9000.0)
    print(f"one cycle evaluation (residuals): {1e6 * (time.perf_counter() - t0) / n:.1f} us")

    if args.profile:
        prof = cProfile.Profile()
        prof.enable()
        engine.simulate(path["time"][:3001], path["W_f"][:3001], path["A_n"][:3001])
        prof.disable()
        pstats.Stats(prof).sort_stats("tottime").print_stats(18)


if __name__ == "__main__":
    main()
