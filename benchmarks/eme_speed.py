"""Benchmark: EME identification time and EME vs NCL simulation speed on path12.

``python benchmarks/eme_speed.py`` prints, in one run:

- the identification time of the alpha = (n_HC, A_n) and alpha = (W_f, A_n) models from the
  standard data (NCL steady grid + NCL path12; target < 10 s each),
- the wall time of simulating path12 (0.01-s rows) with the EME model, once with the Python
  backend and once with the compiled backend (``native_sim.simulate(model, table,
  backend=...)``; its one-off compilation, or loading from the cache, is timed separately),
  the time per RK4 step, the largest difference between the two backends, and the ratio of
  each to the NCL engine's wall time (target: EME >= 100x faster).

Without the NCL engine the standard data come from the paper presets (synthetic plant) and the
NCL timing is reported as skipped.
Without a C compiler the compiled backend is reported as unavailable (with the reason).
"""

import logging
import time

import numpy as np

from eme_cosim.data.paths import standard_path
from eme_cosim.data.table import Table
from eme_cosim.eme.identify import identify
from eme_cosim.eme.model import EMEModel
from eme_cosim.fmu import native_sim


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
    n_steps = inputs.n_rows - 1
    for alpha, model in models.items():
        label = f"simulate path12 EME alpha = {','.join(alpha):9s}"
        results = {}
        for backend in ("python", "native"):
            if backend == "native":
                why = _native_unavailable(model, inputs)
                if why:
                    print(f"{label} compiled: unavailable ({why})")
                    continue
            wall_s, results[backend] = _best_of(model, inputs, backend)
            line = (f"{label} {BACKEND_NAMES[backend]:8s}: {wall_s:7.4f} s "
                    f"({wall_s / n_steps * 1e6:6.2f} us per row)")
            if ncl_s is not None:
                line += (f"; NCL {ncl_s:6.2f} s; ratio {ncl_s / wall_s:7.1f}x "
                         f"(target >= 100x)")
            else:
                line += "; NCL skipped (engine not available)"
            print(line)
        if len(results) == 2:
            diff = max(float(np.max(np.abs(model.to_norm(o, results["native"][o])
                                           - model.to_norm(o, results["python"][o]))))
                       for o in model.outputs)
            print(f"{label} compiled vs Python: max |difference| {diff:.2g} (normalised); "
                  f"compiled loop alone {_loop_time(model, inputs) / n_steps * 1e6:.2f} us "
                  f"per RK4 step")


#: How the backends are named in the output.
BACKEND_NAMES = {"python": "Python", "native": "compiled"}


def _best_of(model, inputs, backend, runs=5):
    """Shortest wall time of *runs* simulations and the last result."""
    times = []
    for _ in range(runs):
        start = time.perf_counter()
        result = native_sim.simulate(model, inputs, backend=backend)
        times.append(time.perf_counter() - start)
    return min(times), result


def _loop_time(model, inputs, runs=5):
    """Shortest time of the compiled RK4 loop alone (no steady state, checks or tables)."""
    u = np.column_stack([model.to_norm(name, inputs[name]) for name in model.inputs])
    x0 = model.steady_state(u[0])
    dt = np.diff(np.asarray(inputs["time"], dtype=float))
    n_sub = np.ones(dt.size, dtype=int)
    simulator = native_sim.simulator_for(model)
    times = []
    for _ in range(runs):
        start = time.perf_counter()
        simulator.run(model, x0, u, dt, n_sub)
        times.append(time.perf_counter() - start)
    return min(times)


def _native_unavailable(model, inputs):
    """Prepare the compiled backend (compile or load, timed); the reason if it cannot."""
    from eme_cosim.errors import NativeBackendError
    start = time.perf_counter()
    try:
        simulator = native_sim.simulator_for(model)
    except NativeBackendError as exc:
        return str(exc)
    how = "compiled" if simulator.compiled else "loaded from the cache"
    print(f"compiled backend for alpha = {','.join(model.alpha)}: {how} in "
          f"{time.perf_counter() - start:.2f} s ({simulator.path})")
    native_sim.simulate(model, inputs, backend="native")   # first call outside the timing
    return None

if __name__ == "__main__":
    main()
