"""Closed-loop co-simulation master: a plant FMU and a controller (reference law or FMU).

Master algorithm (fixed communication step ``h``, Gauss-Seidel with the controller first):
at each communication point ``t_k``

1. the controller's outputs (the actuator positions ``W_f``, ``A_n``: a state of the
   controller, no direct feedthrough) are set as the plant's inputs;
2. the plant's outputs ``y_k`` are read *after* its inputs are set (so a direct feedthrough
   ``D`` of the plant is seen at ``t_k``), and the row ``t_k`` is recorded;
3. the controller's inputs are set to ``PLA(t_k)``, ``EPR_offset(t_k)`` and ``y_k``, and both
   advance from ``t_k`` to ``t_k + h`` with their inputs held.

So the controller samples the plant at ``t_k`` and its new actuator positions act from
``t_{k+1}``: one communication step of delay between a measurement and the actuator moving
on it (plus the actuator lags), as a sampled digital controller with a zero-order hold.

Initialisation in equilibrium at the first PLA: in the plant's initialization mode its inputs
are adjusted by Newton's method (finite-difference Jacobian, every evaluation a set + get in
initialization mode, where the FMUs' outputs are those of the steady state of the inputs set)
until its n_LC and EPR equal the controller's references at ``PLA(0)``; the controller then
starts bumpless at those inputs (:meth:`..control.law.ControlLaw.initialise`).
"""

import time

import numpy as np

from ..data.variables import ENGINE_INPUTS
from ..errors import ConvergenceError, InputDataError

#: Initial equilibrium: relative tolerance (of the normalisation range) and iterations.
INIT_TOL = 1e-10
INIT_ITERATIONS = 30
#: The variables a plant FMU must have (checked by :class:`FmuPlant`, and by batch studies
#: before any case runs).
PLANT_INPUTS = ENGINE_INPUTS
PLANT_OUTPUTS = ("n_HC", "n_LC", "EPR", "T_t4")


class FmuPlant:
    """A plant FMU behind the master's small interface (an :class:`.runner.FmuRunner`).

    Parameters
    ----------
    path : str or path-like
        The plant FMU (inputs ``W_f``, ``A_n``; outputs at least n_HC, n_LC, EPR, T_t4).
    """

    def __init__(self, path):
        from .runner import FmuRunner

        self.runner = FmuRunner(path)
        self.inputs = list(PLANT_INPUTS)
        missing = [n for n in self.inputs if n not in self.runner.inputs]
        missing += [n for n in PLANT_OUTPUTS if n not in self.runner.outputs]
        if missing:
            self.runner.close()
            raise InputDataError(f"plant FMU {path}: variable(s) {', '.join(missing)} missing; "
                                 f"expected inputs W_f, A_n and outputs n_HC, n_LC, EPR, T_t4 "
                                 f"(export the EME with T_t4: models/control/ncl_wf_an_t4.json)")
        self.outputs = [n for n in self.runner.outputs if not n.endswith("_norm")
                        and not n.startswith("alpha_")]

    def enter_initialization(self, start_time_s, stop_time_s):
        """setupExperiment + enterInitializationMode.

        Parameters
        ----------
        start_time_s : float
            Start time of the run [s].
        stop_time_s : float or None
            Stop time of the run [s], if known.
        """
        fmu = self.runner.fmu
        self.runner._call("fmi2SetupExperiment", lambda: fmu.setupExperiment(
            startTime=start_time_s, stopTime=stop_time_s))
        self.runner._call("fmi2EnterInitializationMode", fmu.enterInitializationMode)

    def exit_initialization(self):
        """exitInitializationMode."""
        self.runner._call("fmi2ExitInitializationMode", self.runner.fmu.exitInitializationMode)

    def set(self, values):
        """Set inputs ``{name: value}``."""
        self.runner.set(values)

    def get(self, names):
        """Values of *names* (list)."""
        return self.runner.get(names)

    def step(self, time_s, step_s):
        """One doStep.

        Parameters
        ----------
        time_s : float
            Communication point at the start of the step [s].
        step_s : float
            Communication step [s].
        """
        self.runner.step(time_s, step_s)

    def close(self):
        """Free the instance."""
        self.runner.close()


class LawController:
    """The reference control law (:class:`..control.law.ControlLaw`) as the master's controller.

    Parameters
    ----------
    controller : Controller
    step_s : float
    """

    def __init__(self, controller, step_s):
        from ..control.law import ControlLaw

        self.law = ControlLaw(controller, step_s)
        self.references = controller

    def initialise(self, inputs, W_f, A_n):
        """Bumpless start (see :meth:`ControlLaw.initialise`).

        Parameters
        ----------
        inputs : mapping
            The controller's inputs (PLA, EPR_offset and the measurements, physical) at the start.
        W_f, A_n : float
            The plant's inputs at the start [kg/s, m²].
        """
        self.law.initialise(inputs, W_f, A_n)

    def step(self, inputs, time_s, step_s):
        """One sample with *inputs* held.

        Parameters
        ----------
        inputs : mapping
            The controller's inputs (physical), held over the sample.
        time_s : float
            Communication point at the start of the step [s].
        step_s : float
            Communication step [s].
        """
        self.law.step(inputs, step_s)

    def outputs(self):
        """Actuator positions, selected loop, references."""
        return self.law.outputs()

    def close(self):
        """Nothing to free."""


class FmuController:
    """A controller FMU (``eme-cosim control export``) as the master's controller.

    Parameters
    ----------
    path : str or path-like
    """

    OUTPUTS = ("W_f", "A_n", "W_f_loop", "n_LC_ref", "EPR_ref")

    def __init__(self, path):
        import zipfile

        from ..control.controller_file import Controller
        from .runner import FmuRunner

        try:
            with zipfile.ZipFile(path) as archive:
                data = archive.read("resources/controller.json")
        except (OSError, KeyError, zipfile.BadZipFile) as exc:
            raise InputDataError(f"controller FMU {path}: cannot read its "
                                 f"resources/controller.json ({exc}); expected an FMU of "
                                 f"eme-cosim control export") from None
        import json
        try:
            self.controller = Controller(json.loads(data), source=f"controller FMU {path}")
        except ValueError as exc:
            raise InputDataError(f"controller FMU {path}: resources/controller.json is not "
                                 f"JSON ({exc})") from None
        self.runner = FmuRunner(path)

    def law_for(self, step_s):
        """The reference law of the FMU's controller file (references, scaling)."""
        from ..control.law import ControlLaw
        return ControlLaw(self.controller, step_s)

    def initialise(self, inputs, W_f, A_n):
        """Set the start inputs and W_f_start, A_n_start in initialization mode; exit it.

        Parameters
        ----------
        inputs : mapping
            The controller's inputs (PLA, EPR_offset and the measurements, physical) at the start.
        W_f, A_n : float
            The plant's inputs at the start [kg/s, m²].
        """
        values = dict(inputs)
        values.update({"W_f_start": W_f, "A_n_start": A_n})
        self.runner.initialize(values)

    def step(self, inputs, time_s, step_s):
        """Set the inputs; one doStep.

        Parameters
        ----------
        inputs : mapping
            The controller FMU's inputs by name, held over the step.
        time_s : float
            Communication point at the start of the step [s].
        step_s : float
            Communication step [s].
        """
        self.runner.set(inputs)
        self.runner.step(time_s, step_s)

    def outputs(self):
        """The FMU's outputs by name."""
        return dict(zip(self.OUTPUTS, self.runner.get(list(self.OUTPUTS))))

    def close(self):
        """Free the instance."""
        self.runner.close()


def initial_inputs(plant, law, pla, epr_offset, guess):
    """Plant inputs whose steady n_LC, EPR equal the references at *pla* (Newton, init mode).

    Parameters
    ----------
    plant : FmuPlant
        In initialization mode.
    law : ControlLaw
        Gives the references and the scaling.
    pla, epr_offset : float
    guess : sequence of float
        Starting inputs (W_f, A_n) [kg/s, m²] (the controller's feed-forward).
    """
    s = law._setpoints(pla, epr_offset)
    target = np.array([s["n_LC"], s["EPR"]])
    spans = np.array([law._span("W_f"), law._span("A_n")])

    def residual(u):
        plant.set({"W_f": float(u[0]), "A_n": float(u[1])})
        y = plant.get(["n_LC", "EPR"])
        return np.array([law._norm("n_LC", y[0]), law._norm("EPR", y[1])]) - target

    u = np.array(guess, dtype=float)
    res = residual(u)
    for _ in range(INIT_ITERATIONS):
        if np.max(np.abs(res)) < INIT_TOL:
            return u
        jac = np.empty((2, 2))
        for j in range(2):
            du = np.zeros(2)
            du[j] = 1e-6 * spans[j]
            jac[:, j] = (residual(u + du) - res) / du[j]
        u = u - np.linalg.solve(jac, res)
        res = residual(u)
    if np.max(np.abs(res)) < 1e3 * INIT_TOL:
        return u
    raise ConvergenceError(f"closed-loop initialisation at PLA={pla!r}: the plant's n_LC, EPR "
                           f"miss the references by {res.tolist()} (normalised) after "
                           f"{INIT_ITERATIONS} Newton iterations; expected < {INIT_TOL}",
                           inputs={"W_f": float(u[0]), "A_n": float(u[1])},
                           residuals=res.tolist(), iterations=INIT_ITERATIONS)


def run_closed_loop(plant, controller, scenario, step_s=0.01, law=None, progress=None,
                    order="gauss-seidel"):
    """Run *scenario* in closed loop (the master algorithm of the module docstring).

    Parameters
    ----------
    plant : FmuPlant or compatible
        ``inputs``, ``outputs``, ``enter_initialization``, ``exit_initialization``, ``set``,
        ``get``, ``step``.
    controller : LawController or compatible
        ``initialise(inputs, W_f, A_n)``, ``step(inputs, t, h)``, ``outputs()``.
    scenario : Scenario
    step_s : float
        Communication step [s].
    law : ControlLaw, optional
        Gives the references and scaling for the initialisation (default: the
        controller's own law).
    progress : callable, optional
        Called with the fraction done.
    order : {"gauss-seidel", "jacobi"}
        ``gauss-seidel`` (default): the plant's outputs are read after its new inputs are
        set (the module docstring). ``jacobi``: read before (the outputs of the previous
        step's inputs), as libcosim's fixed-step master does; for the importer comparison.

    Returns
    -------
    dict
        ``{"table": {column: array}, "timing": {"plant_s", "controller_s", "master_s"}}``;
        columns ``time, PLA, EPR_offset, n_LC_ref, EPR_ref``, the plant's outputs, ``W_f``,
        ``A_n``, ``W_f_loop``.
    """
    if law is None:
        law = controller.law if hasattr(controller, "law") else controller.law_for(step_s)
    if order not in ("gauss-seidel", "jacobi"):
        raise InputDataError(f"order is {order!r}; expected 'gauss-seidel' or 'jacobi'")
    n_steps = int(round(scenario.duration_s / step_s))
    if n_steps < 1 or abs(n_steps * step_s - scenario.duration_s) > 1e-9 * scenario.duration_s:
        raise InputDataError(f"--step is {step_s!r} s; expected a divisor of the scenario's "
                             f"{scenario.duration_s:g} s")
    times = np.arange(n_steps + 1) * step_s
    pla = scenario.pla(times)
    offset = scenario.epr_offset(times)
    names = list(plant.outputs)
    measured = ("n_HC", "n_LC", "EPR", "T_t4")
    pos = [names.index(n) for n in measured]
    clock = {"plant_s": 0.0, "controller_s": 0.0}
    t0 = time.perf_counter()
    plant.enter_initialization(0.0, float(times[-1]))
    s0 = law._setpoints(float(pla[0]), float(offset[0]))
    guess = [law._phys("W_f", s0["W_f"]), law._phys("A_n", s0["A_n"])]
    u0 = initial_inputs(plant, law, float(pla[0]), float(offset[0]), guess)
    plant.set({"W_f": float(u0[0]), "A_n": float(u0[1])})
    y0 = plant.get(names)
    plant.exit_initialization()
    inputs = {"PLA": float(pla[0]), "EPR_offset": float(offset[0])}
    inputs.update({n: float(y0[p]) for n, p in zip(measured, pos)})
    controller.initialise(inputs, float(u0[0]), float(u0[1]))
    rows = np.empty((n_steps + 1, len(names)))
    cmd = np.empty((n_steps + 1, 5))
    for k in range(n_steps + 1):
        out = controller.outputs()
        a = time.perf_counter()
        if order == "jacobi":
            y = plant.get(names)
            plant.set({"W_f": out["W_f"], "A_n": out["A_n"]})
        else:
            plant.set({"W_f": out["W_f"], "A_n": out["A_n"]})
            y = plant.get(names)
        b = time.perf_counter()
        rows[k] = y
        inputs = {"PLA": float(pla[k]), "EPR_offset": float(offset[k])}
        inputs.update({n: float(y[p]) for n, p in zip(measured, pos)})
        if k == n_steps:
            # the last row's references: those of its inputs (no step follows)
            law._setpoints(float(pla[k]), float(offset[k]))
            cmd[k] = [out["W_f"], out["A_n"], out["W_f_loop"],
                      law._phys("n_LC", law.refs[0]), law._phys("EPR", law.refs[1])]
            break
        controller.step(inputs, float(times[k]), step_s)
        c = time.perf_counter()
        # the references of row k are those of the inputs of row k (set in this step)
        after = controller.outputs()
        cmd[k] = [out["W_f"], out["A_n"], out["W_f_loop"], after["n_LC_ref"],
                  after["EPR_ref"]]
        plant.step(float(times[k]), step_s)
        d = time.perf_counter()
        clock["plant_s"] += (b - a) + (d - c)
        clock["controller_s"] += c - b
        if progress is not None and k % 100 == 0:
            progress(k / n_steps)
    total = time.perf_counter() - t0
    clock["master_s"] = max(0.0, total - clock["plant_s"] - clock["controller_s"])
    table = {"time": times, "PLA": pla, "EPR_offset": offset, "n_LC_ref": cmd[:, 3],
             "EPR_ref": cmd[:, 4]}
    for j, n in enumerate(names):
        table[n] = rows[:, j]
    table["W_f"] = cmd[:, 0]
    table["A_n"] = cmd[:, 1]
    table["W_f_loop"] = cmd[:, 2]
    return {"table": table, "timing": clock}


def scenario_metrics(result, scenario, controller):
    """``metrics.json`` content of one run (:mod:`..control.metrics`).

    Parameters
    ----------
    result : dict
        From :func:`run_closed_loop`.
    scenario : Scenario
    controller : Controller
    """
    from ..control import metrics as cm

    tab = result["table"]
    t = tab["time"]
    # a window ending before the run stops just before the next move (its row has the new
    # reference already)
    end = scenario.window_end_s
    window = t <= end + 1e-9 if end >= scenario.duration_s else t < end - 1e-9
    outputs, undefined = {}, {}
    for name, ref in (("n_LC", "n_LC_ref"), ("EPR", "EPR_ref")):
        span = controller.scaling[name][1] - controller.scaling[name][0]
        outputs[name], und = cm.output_metrics(t[window], tab[name][window], tab[ref][window],
                                               scenario.move_s, span)
        for key, why in und.items():
            undefined[f"outputs.{name}.{key}"] = why
    lim = controller.limits
    limits = {"T_t4": cm.limit_metrics(t, tab["T_t4"], lim["T_t4_max"]),
              "n_HC": cm.limit_metrics(t, tab["n_HC"], lim["n_HC_max"])}
    sat = {n: cm.saturation_seconds(t, tab[n], *lim[n]) for n in ENGINE_INPUTS}
    return {"scenario": scenario.name, "outputs": outputs, "limits": limits,
            "saturation_s": sat, "undefined": undefined, "timing_s": result["timing"]}


def _plot(table, columns, ylabel, path, limit=None):
    from ..report.plots import pyplot, save_time_plot

    plt = pyplot()
    fig, ax = plt.subplots(figsize=(7.0, 3.2))
    for name, style in columns:
        ax.plot(table["time"], table[name], style, linewidth=1.2, label=name)
    if limit is not None:
        ax.axhline(limit, color="red", linewidth=0.8, linestyle=":", label="limit")
    return save_time_plot(plt, fig, ax, ylabel, path)


#: Columns of timeseries.csv before and after the plant's outputs.
LEADING = ("time", "PLA", "n_LC_ref", "EPR_ref")
TRAILING = ENGINE_INPUTS


def write_closed_loop_report(result, metrics, controller, out_dir, title, plant_outputs):
    """timeseries.csv, metrics.json, PNG plots and a self-contained index.html in *out_dir*.

    Built in a temporary sibling folder and renamed to *out_dir* when complete
    (:func:`..data.atomic.atomic_dir`).

    Parameters
    ----------
    result : dict
        From :func:`run_closed_loop`.
    metrics : dict
        From :func:`scenario_metrics`.
    controller : Controller
    out_dir : str or path-like
    title : str
    plant_outputs : sequence of str
        The plant's output columns, in its order.
    """
    from ..data.atomic import atomic_dir, write_json, write_text
    from ..data.table import write_table
    from ..report import html

    tab = result["table"]
    columns = list(LEADING) + [n for n in plant_outputs if n not in TRAILING] + list(TRAILING)
    with atomic_dir(out_dir, "closed-loop") as tmp:
        write_table(tmp / "timeseries.csv", tab, columns)
        write_json(tmp / "metrics.json", metrics)
        lim = controller.limits
        images = [
            ("n_LC and its reference [rpm]", _plot(tab, [("n_LC_ref", "k--"), ("n_LC", "b-")],
                                                   "n_LC [rpm]", tmp / "n_LC.png")),
            ("EPR and its reference", _plot(tab, [("EPR_ref", "k--"), ("EPR", "b-")], "EPR",
                                            tmp / "EPR.png")),
            ("T_t4 [K] and its limit", _plot(tab, [("T_t4", "b-")], "T_t4 [K]",
                                             tmp / "T_t4.png", lim["T_t4_max"])),
            ("n_HC [rpm] and its limit", _plot(tab, [("n_HC", "b-")], "n_HC [rpm]",
                                               tmp / "n_HC.png", lim["n_HC_max"])),
            ("fuel flow W_f [kg/s] (actuator position)", _plot(tab, [("W_f", "g-")],
                                                               "W_f [kg/s]", tmp / "W_f.png")),
            ("nozzle area A_n [m²] (actuator position)", _plot(tab, [("A_n", "g-")],
                                                               "A_n [m2]", tmp / "A_n.png")),
        ]
        rows = []
        for name, m in metrics["outputs"].items():
            rows.append([name, m["rise_time_s"], m["t95_s"], m["overshoot_percent"],
                         m["settling_time_s"], m["steady_error_percent"], m["coupling_percent"]])
        lim_rows = [[n, v["limit"], v["seconds_over"], v["worst_excess"]]
                    for n, v in metrics["limits"].items()]
        timing = metrics.get("timing_s", {})
        sections = [
            ("", f"<p>Scenario <b>{html.escape(metrics['scenario'])}</b>, controller "
                 f"<b>{html.escape(controller.name)}</b> ({html.escape(controller.method)}, "
                 f"{html.escape(controller.schedule)} schedule). Percentages of the commanded "
                 f"change; times from the start of the move.</p>"),
            ("Tracking", html.table(["output", "rise 10-90 % [s]", "t95 [s]", "overshoot %",
                                     "2 % settling [s]", "steady error % of range",
                                     "coupling % of range"], rows)),
            ("Limits", html.table(["variable", "limit", "seconds over", "worst excess"],
                                  lim_rows)),
            ("Time split", html.table(["part", "wall time [s]"],
                                      [[k, v] for k, v in timing.items()])),
            ("Figures", "".join(html.image(p, c) for c, p in images)),
        ]
        write_text(tmp / "index.html", html.page(title, sections))
    return metrics


def run_closed_loop_libcosim(ssp_path, scenario, start, step_s=0.01):
    """Run the SSP archive *ssp_path* in libcosim (a second importer) through *scenario*.

    libcosim's fixed-step master is Jacobi: every FMU steps from ``t_k`` with the inputs it
    holds, then the outputs are transferred along the SSP's connections. So the controller
    sees the plant's outputs of ``t_k`` computed with the plant's inputs of the step before
    (this module's master reads them after the new inputs are set); the two differ by the
    plant's direct feedthrough times one step's actuator move.

    Parameters
    ----------
    ssp_path : path-like
        From :func:`..fmu.ssp.write_ssp`.
    scenario : Scenario
    start : mapping
        Initial values: ``W_f``, ``A_n`` (the plant's inputs, also the controller's
        ``W_f_start``, ``A_n_start``) and the measurements ``n_HC``, ``n_LC``, ``EPR``,
        ``T_t4`` at the start (e.g. row 0 of :func:`run_closed_loop`).
    step_s : float

    Returns
    -------
    dict
        ``{column: array}``: ``time`` and the plant outputs and controller outputs after
        each step, with row 0 the start.
    """
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    from libcosimpy.CosimManipulator import CosimManipulator
    from libcosimpy.CosimObserver import CosimObserver

    from .libcosim_runner import NANOSECONDS_PER_SECOND, LibcosimError

    log_output_level(CosimLogLevel.WARNING)
    step_ns = int(round(step_s * NANOSECONDS_PER_SECOND))
    execution = CosimExecution.from_ssp_file(ssp_path=str(ssp_path), step_size=step_ns)
    slaves = {s: execution.slave_index_from_instance_name(s) for s in ("plant", "controller")}
    refs = {}
    for name, index in slaves.items():
        refs[name] = {v.name.decode(): v.reference for v in execution.slave_variables(index)}
    ctl, plant = slaves["controller"], slaves["plant"]
    n_steps = int(round(scenario.duration_s / step_s))
    times = np.arange(n_steps + 1) * step_s
    pla, offset = scenario.pla(times), scenario.epr_offset(times)
    for name in ENGINE_INPUTS:
        execution.real_initial_value(plant, refs["plant"][name], float(start[name]))
        execution.real_initial_value(ctl, refs["controller"][f"{name}_start"],
                                     float(start[name]))
    for name in ("n_HC", "n_LC", "EPR", "T_t4"):
        execution.real_initial_value(ctl, refs["controller"][name], float(start[name]))
    execution.real_initial_value(ctl, refs["controller"]["PLA"], float(pla[0]))
    execution.real_initial_value(ctl, refs["controller"]["EPR_offset"], float(offset[0]))
    manipulator = CosimManipulator.create_override()
    observer = CosimObserver.create_last_value()
    execution.add_manipulator(manipulator=manipulator)
    execution.add_observer(observer=observer)
    p_names = ["n_HC", "n_LC", "EPR", "T_t4"]
    c_names = ["W_f", "A_n", "W_f_loop"]
    sig = [refs["controller"]["PLA"], refs["controller"]["EPR_offset"]]
    rows = {n: np.empty(n_steps + 1) for n in p_names + c_names}
    for n in p_names:
        rows[n][0] = start[n]
    rows["W_f"][0], rows["A_n"][0], rows["W_f_loop"][0] = start["W_f"], start["A_n"], 0.0
    for k in range(n_steps):
        manipulator.slave_real_values(ctl, sig, [float(pla[k]), float(offset[k])])
        if not execution.step():
            raise LibcosimError(f"libcosim step {k} of {ssp_path} failed")
        for n, v in zip(p_names, observer.last_real_values(plant,
                                                           [refs["plant"][n] for n in p_names])):
            rows[n][k + 1] = v
        for n, v in zip(c_names, observer.last_real_values(
                ctl, [refs["controller"][n] for n in c_names])):
            rows[n][k + 1] = v
    rows["time"] = times
    return rows
