"""Benchmark: EME identification time and EME vs NCL simulation speed on path12.

``python benchmarks/eme_speed.py`` prints, in one run:

- the identification time of the alpha = (n_HC, A_n) and alpha = (W_f, A_n) models from the
  standard data (NCL steady grid + NCL path12; target < 10 s each),
- the wall time of simulating path12 (0.01-s rows) with the EME model and with the NCL engine,
  and their ratio (target: EME >= 100x faster).

Without the NCL engine the standard data come from the paper presets (synthetic plant) and the
NCL timing is reported as skipped.
"""

import logging
import time

import numpy as np

from eme_cosim.data.paths import standard_path
from eme_cosim.data.table import Table
from eme_cosim.eme.identify import identify
from eme_cosim.eme.model import EMEModel


def _ncl_data():
    try:
        from eme_cosim.engine import load_turbofan
        from eme_cosim.engine.grid import steady_grid
    except ImportError:
        return None, None, None
    engine = load_turbofan()
    steady = steady_grid(engine)
    path = standard_path("path12")
    start = time.perf_counter()
    dyn = engine.simulate(path["time"], path["W_f"], path["A_n"])
    ncl_s = time.perf_counter() - start
    return steady, dyn, ncl_s


def _synthetic_data():
    from eme_cosim.data.locations import models_dir
    plant = EMEModel.load(models_dir() / "presets" / "paper_wf_an.json")
    alphas = [[i / 9, j / 9] for i in range(10) for j in range(10)]
    steady = Table((v, np.array([plant.equilibrium(a)[v] for a in alphas]))
                   for v in plant.variables)
    path = standard_path("path12", input_ranges={"W_f": (0, 1), "A_n": (0, 1)})
    return steady, plant.simulate(path, dt_max_s=0.0025)


def main():
    """Run the benchmark and print the results."""
    logging.basicConfig(level=logging.WARNING)
    steady, dyn, ncl_s = _ncl_data()
    source = "NCL"
    scaling = "minmax"
    if steady is None:
        steady, dyn = _synthetic_data()
        source, scaling = "synthetic (paper preset plant)", "none"
    print(f"data: {source}; path12 {dyn.n_rows} rows")
    models = {}
    for alpha in (("n_HC", "A_n"), ("W_f", "A_n")):
        start = time.perf_counter()
        models[alpha] = identify(steady, [dyn], alpha=alpha, scaling=scaling, validate=False)
        elapsed = time.perf_counter() - start
        print(f"identify alpha = {','.join(alpha):9s}: {elapsed:6.2f} s (target < 10 s)")
    inputs = Table(time=dyn["time"], W_f=dyn["W_f"], A_n=dyn["A_n"])
    for alpha, model in models.items():
        runs = []
        for _ in range(3):
            start = time.perf_counter()
            model.simulate(inputs)
            runs.append(time.perf_counter() - start)
        eme_s = min(runs)
        line = f"simulate path12 EME alpha = {','.join(alpha):9s}: {eme_s:6.3f} s"
        if ncl_s is not None:
            line += f"; NCL {ncl_s:6.2f} s; ratio {ncl_s / eme_s:6.1f}x (target >= 100x)"
        else:
            line += "; NCL skipped (engine not available)"
        print(line)


if __name__ == "__main__":
    main()
