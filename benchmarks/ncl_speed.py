"""NCL speed: real-time factor on path12 and path12-noise at the default step, and time per
steady point.

Run ``.venv/bin/python benchmarks/ncl_speed.py [--profile]``. Prints ratios; not a test.
Real-time factors use CPU time (``time.process_time``, best of ``--repeat`` runs), which a
shared machine distorts less than wall time; wall time is printed too. Targets (issue 13):
path12 >= 100x, path12-noise >= 40x (every input sample a jump: two matches per step).
The last block repeats path12 and the steady grid at a flight condition (``--altitude``,
``--mach``; default 9 km, Ma 0.7) with the inputs scaled to it (corrected fuel flow) and
prints the ratio to SLS (target: within 20 %) in CPU time (best of 3) and in residual
evaluations (independent of the load), with the counts that explain it (``--flight-only``
runs this block alone), then times the 5 x 5 x 10 x 10 envelope map
(target: under 2 minutes on one core).

Both cycle backends are timed (``load_turbofan(cycle="python")`` and ``cycle="c"``, the
compiled evaluation of :mod:`eme_cosim.engine.compiled_cycle`, bit-identical results) and
their ratio printed; the rest of the blocks use the compiled engine when a C compiler is
available (``--cycle`` to choose). ``--profile`` prints, per backend, the split of a 30-s
path12 run into cycle evaluation, solver (``engine/solver.py``) and the rest (transient,
outputs, input checks), from cProfile (which inflates small functions), and the top functions.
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
    parser.add_argument("--cycle", choices=("auto", "python", "c"), default="auto",
                        help="cycle backend of the blocks after the backend comparison")
    parser.add_argument("--dt", type=float, default=0.01, help="internal step [s]")
    parser.add_argument("--altitude", type=float, default=9000.0, help="altitude [m]")
    parser.add_argument("--mach", type=float, default=0.7, help="flight Mach number")
    parser.add_argument("--repeat", type=int, default=2, help="runs per path (best is kept)")
    parser.add_argument("--flight-only", action="store_true",
                        help="only the last block (flight condition vs SLS, envelope map)")
    args = parser.parse_args()
    engine = load_turbofan(cycle=args.cycle)
    path = standard_path("path12")
    if args.flight_only:
        flight_speed(engine, path, args)
        return
    for name in ("path12", "path12-noise"):
        compare_backends(name, args)
    print(f"blocks below: cycle backend {engine.cycle!r}")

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
    t0 = time.process_time()
    for w in wf:
        for a in an:
            engine.steady_state(float(w), float(a))
    per = (time.process_time() - t0) / 100
    print(f"steady state: {1e3 * per:.2f} ms CPU per point (10 x 10 grid, warm-started)")

    for cycle, eng in backends().items():
        x = eng.steady_state(2.0, 0.29).unknowns[:4]
        n = 5000
        t0 = time.process_time()
        for _ in range(n):
            eng.evaluate(x, 2.0, 0.29, 13000.0, 9000.0)
        print(f"one cycle evaluation (residuals), {cycle}: "
              f"{1e6 * (time.process_time() - t0) / n:.1f} us CPU")

    flight_speed(engine, path, args)

    if args.profile:
        for cycle, eng in backends().items():
            profile_split(eng, path, cycle)


_BACKENDS = {}


def backends():
    """``{"python": engine, "c": engine}`` (only Python without a C compiler), loaded once."""
    if not _BACKENDS:
        _BACKENDS["python"] = load_turbofan(cycle="python")
        compiled = load_turbofan(cycle="auto")
        if compiled.cycle == "c":
            _BACKENDS["c"] = compiled
        else:
            print("no C compiler: the compiled cycle is not available, Python only")
    return _BACKENDS


def compare_backends(name, args):
    """Real-time factor of the standard path *name* with each cycle backend, and their ratio."""
    cpus = {cycle: real_time_factor(eng, name, args, cycle) for cycle, eng in backends().items()}
    if len(cpus) == 2:
        print(f"{name}: compiled cycle {cpus['python'] / cpus['c']:.2f}x faster than Python")


def profile_split(engine, path, label):
    """Profile 30 s of path12 and print evaluation / solver / rest and the top functions."""
    prof = cProfile.Profile()
    prof.enable()
    engine.simulate(path["time"][:3001], path["W_f"][:3001], path["A_n"][:3001])
    prof.disable()
    stats = pstats.Stats(prof)
    total = max(ct for _, _, _, ct, _ in stats.stats.values())
    evaluation = sum(ct for (file, _, func), (_, _, _, ct, _) in stats.stats.items()
                     if file.endswith("turbofan.py") and func == "evaluate")
    solver = sum(tt for (file, _, _), (_, _, tt, _, _) in stats.stats.items()
                 if file.endswith("solver.py"))
    # the compiled match (predictor, Broyden iterations with their evaluations, learning)
    match = sum(tt for (file, _, _), (_, _, tt, _, _) in stats.stats.items()
                if file.endswith("compiled_match.py"))
    print(f"profile ({label} cycle, 30 s of path12, cProfile): total {total:.2f} s = cycle "
          f"evaluation {100 * evaluation / total:.0f} % + solver {100 * solver / total:.0f} % + "
          f"compiled match (evaluations included) {100 * match / total:.0f} % + "
          f"transient, outputs, checks {100 * (total - evaluation - solver - match) / total:.0f} %")
    stats.sort_stats("tottime").print_stats(12)


def real_time_factor(engine, name, args, label=""):
    """Simulate the standard path *name* and print its real-time factor (CPU and wall);
    returns the CPU time."""
    path = standard_path(name)
    duration = float(path["time"][-1])
    cpus, walls = [], []
    for _ in range(max(1, args.repeat)):
        t0, c0 = time.perf_counter(), time.process_time()
        engine.simulate(path["time"], path["W_f"], path["A_n"], dt_max_s=args.dt)
        cpus.append(time.process_time() - c0)
        walls.append(time.perf_counter() - t0)
    cpu, wall = min(cpus), min(walls)
    steps = (path.n_rows - 1) * max(1, int(round(0.01 / args.dt)))
    print(f"{name} ({label} cycle): {duration:.0f} s simulated in {cpu:.2f} s CPU "
          f"({wall:.2f} s wall) -> "
          f"real-time factor {duration / cpu:.1f}x CPU, {duration / wall:.1f}x wall "
          f"({1e6 * cpu / steps:.0f} us CPU per {args.dt} s step)")
    return cpu


def _path12_run(engine, time_s, w_f, a_n, dt):
    """One ``engine.simulate`` with the simulator's counters: ``(cpu_s, wall_s, counts)``,
    counts = (internal steps, matches, residual evaluations, fresh Jacobians)."""
    from eme_cosim.engine import transient
    made = []
    init = transient.TransientSimulator.__init__

    def keep(self, *a, **k):
        init(self, *a, **k)
        made.append(self)
    transient.TransientSimulator.__init__ = keep
    try:
        t0, c0 = time.perf_counter(), time.process_time()
        engine.simulate(time_s, w_f, a_n, dt_max_s=dt)
        cpu, wall = time.process_time() - c0, time.perf_counter() - t0
    finally:
        transient.TransientSimulator.__init__ = init
    sim = made[-1]
    steps = int(round(sim.time_s / dt))
    return cpu, wall, (steps, sim.matches, sim.solver.evaluations, sim.solver.jacobians)


def flight_speed(engine, path, args):
    """path12 and the steady grid at SLS and at the flight condition; the envelope map.

    path12 at the condition is the SLS path with the fuel flow scaled to the same corrected
    value. Its cost ratio is printed from CPU time (best of 3) and from the load-independent
    count of residual evaluations (the cost per evaluation is the same at every condition),
    with the counts that explain it: matches per step, evaluations per match, Jacobians, and
    the evaluations per match of the same path stretched to corrected time (t sqrt(theta) /
    delta): the spools are that much slower at altitude in physical time, so the 10-s
    plateaus hold more transient motion, and a moving step needs the Newton iteration more
    often than a settled one (docs/engine.md, "Speed at altitude").
    """
    from eme_cosim.data.flight import similarity
    from eme_cosim.engine.envelope import envelope_map, flight_grid
    conditions = (("SLS", None), ("flight", {"H": args.altitude, "Ma": args.mach}))
    runs = {label: [] for label, _ in conditions}
    steady = {label: [] for label, _ in conditions}
    # interleaved, best of 3 each: on the shared machine the load (and with it even the CPU
    # time of a run) drifts within a minute, which a block of SLS runs followed by a block
    # of altitude runs turns into a ratio error
    for _ in range(max(3, args.repeat)):
        for label, flight in conditions:
            engine.set_flight_condition(flight)
            f = engine.corrected_fuel_factor()
            runs[label].append(_path12_run(engine, path["time"], np.asarray(path["W_f"]) * f,
                                           path["A_n"], args.dt))
            ranges = engine.input_ranges()
            t0 = time.process_time()
            for w in np.linspace(*ranges["W_f"], 10):
                for a in np.linspace(*ranges["A_n"], 10):
                    engine.steady_state(float(w), float(a))
            steady[label].append((time.process_time() - t0) / 100)
    results = {label: (min(r[0] for r in runs[label]), min(r[1] for r in runs[label]),
                       runs[label][0][2], min(steady[label])) for label, _ in conditions}
    (cs, ws, ns, ss), (cf, wf, nf, sf) = results["SLS"], results["flight"]
    for label, (steps, matches, evals, jac) in (("SLS", ns), ("flight", nf)):
        print(f"  path12 {label}: {matches / steps:.3f} matches per step, "
              f"{evals / matches:.3f} residual evaluations per match, {jac} fresh Jacobian(s)")
    theta, delta = similarity(args.altitude, args.mach, 0.0)
    stretch = np.sqrt(theta) / delta
    t = np.asarray(path["time"])
    tt = np.arange(0.0, t[-1] * stretch + 1e-9, args.dt)
    row = np.searchsorted(t * stretch, tt + 1e-9, side="right") - 1
    _, _, (steps, matches, evals, _) = _path12_run(
        engine, tt, np.asarray(path["W_f"])[row] * engine.corrected_fuel_factor(),
        np.asarray(path["A_n"])[row], args.dt)
    print(f"  path12 flight, stretched to corrected time (x {stretch:.3f}): "
          f"{evals / matches:.3f} residual evaluations per match")
    engine.set_flight_condition(None)
    print(f"flight H={args.altitude:g} m Ma={args.mach:g}: path12 {cf:.2f} s CPU vs SLS "
          f"{cs:.2f} s ({100 * (cf / cs - 1):+.1f} % CPU, best of 3 interleaved; wall {wf:.2f} vs "
          f"{ws:.2f} s, {100 * (wf / ws - 1):+.1f} %; residual evaluations "
          f"{100 * (nf[2] / ns[2] - 1):+.1f} %), steady {1e3 * sf:.2f} vs {1e3 * ss:.2f} ms CPU "
          f"per point ({100 * (sf / ss - 1):+.1f} %)")
    t0 = time.perf_counter()
    conditions, _ = flight_grid(5, 5)
    table, _ = envelope_map(engine, conditions, 10, 10)
    print(f"envelope map 5 x 5 conditions x 10 x 10 inputs: {table.n_rows} points, "
          f"{int(table['converged'].sum())} converged, {time.perf_counter() - t0:.1f} s")


if __name__ == "__main__":
    main()
