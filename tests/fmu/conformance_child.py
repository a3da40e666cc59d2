"""One case of the FMU conformance table, run in its own process by test_conformance.py.

Usage: ``python conformance_child.py FMU CASE OUT.json``. The case drives the FMU through
fmpy with the importer's mistakes of issue 14 and records every FMI call's status (0 OK ...
4 Fatal), the log messages, and facts the test checks; the process surviving to write
OUT.json is itself part of the result (a segfault fails the test, not pytest). Debug logging
is off everywhere: errors must reach the importer anyway.
"""

import contextlib
import io
import json
import math
import os
import pathlib
import shutil
import sys
import tempfile

from fmpy import extract, read_model_description, simulate_fmu
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import (FMU2Slave, defaultCallbacks, fmi2CoSimulation, fmi2LastSuccessfulTime,
                       fmi2ModelExchange, fmi2Terminated)

from eme_cosim.cosim.runner import FmuRunner, StepRejected

NAN, INF = float("nan"), float("inf")
STEP_S = 0.01


class Probe:
    """An FmuRunner-driven instance recording ``(call, status)`` and messages."""

    def __init__(self, fmu_path, name="probe"):
        self.runner = FmuRunner(fmu_path, instance_name=name, logging_on=False)
        md = self.runner.model_description
        self.inputs = self.runner.inputs
        self.start = {v.name: float(v.start) for v in md.modelVariables
                      if v.causality == "input"}
        self.calls = []

    def call(self, label, function, *args):
        """Run ``function(*args)``; record its status; return its value (None on failure)."""
        try:
            value = function(*args)
            self.calls.append((label, 0))
            return value
        except StepRejected as exc:
            self.calls.append((label, exc.status))
        except FMICallException as exc:
            self.calls.append((label, int(exc.status)))
        return None

    def init(self, values=None):
        fmu = self.runner.fmu
        self.call("setupExperiment", fmu.setupExperiment, None, 0.0)
        self.call("enterInitializationMode", fmu.enterInitializationMode)
        if values:
            self.call("setReal", self.runner.set, values)
        self.call("exitInitializationMode", fmu.exitInitializationMode)

    def outputs(self):
        return self.runner.get(self.runner.outputs)

    def result(self, **extra):
        return {"calls": self.calls, "messages": [m for _, m in self.runner.messages],
                "message_status": [s for s, _ in self.runner.messages], **extra}


def _vr(probe, name):
    return probe.runner.vr[name]


def _first(probe, causality, variability=None):
    for v in probe.runner.model_description.modelVariables:
        if v.causality == causality and (variability is None or v.variability == variability):
            return v.name
    return None


def _fuel(probe):
    return probe.inputs[0]


# -------------------------------------------------------------------------------- cases
def case_get_unknown_vr(path):
    p = Probe(path)
    p.init()
    fmu = p.runner.fmu
    p.call("getReal", fmu.getReal, [9999])
    p.call("getReal", fmu.getReal, [9999])       # the second one used to segfault
    values = p.call("getReal", p.outputs)
    return p.result(finite_after=values is not None and all(map(math.isfinite, values)))


def case_set_unknown_vr(path):
    p = Probe(path)
    p.init()
    p.call("setReal", p.runner.fmu.setReal, [9999], [1.0])
    p.call("setReal", p.runner.fmu.setReal, [9999], [1.0])
    return p.result(alive=p.call("getReal", p.outputs) is not None)


def case_set_output(path):
    p = Probe(path)
    p.init()
    name = _first(p, "output")
    p.call("setReal", p.runner.fmu.setReal, [_vr(p, name)], [1.0])
    return p.result(variable=name, alive=p.call("getReal", p.outputs) is not None)


def case_set_constant(path):
    p = Probe(path)
    p.init()
    name = _first(p, "local", "constant")
    p.call("setReal", p.runner.fmu.setReal, [_vr(p, name)], [1.0])
    return p.result(variable=name)


def case_other_types(path):
    p = Probe(path)
    p.init()
    fmu, vr = p.runner.fmu, [_vr(p, _fuel(p))]
    p.call("getBoolean", fmu.getBoolean, vr)
    p.call("getInteger", fmu.getInteger, vr)
    p.call("getString", fmu.getString, vr)
    p.call("setBoolean", fmu.setBoolean, vr, [True])
    return p.result(alive=p.call("getReal", p.outputs) is not None)


def case_debug_categories(path):
    """fmi2SetDebugLogging with every category the modelDescription declares, then with an
    unknown one among known ones, then a step (the refusal must not spoil the instance)."""
    p = Probe(path)
    p.init()
    fmu = p.runner.fmu
    declared = [c.name for c in p.runner.model_description.logCategories]
    p.call("setDebugLogging", fmu.setDebugLogging, True, declared)
    p.call("setDebugLogging", fmu.setDebugLogging, True, [declared[0], "logBogus"])
    p.call("setDebugLogging", fmu.setDebugLogging, False, [])
    p.call("doStep", fmu.doStep, 0.0, STEP_S)
    return p.result(declared=declared)


def case_deserialize_junk(path):
    p = Probe(path)
    p.init()
    p.call("deSerializeFMUstate", p.runner.fmu.deSerializeFMUstate, b"junk" * 25)
    return p.result(alive=p.call("getReal", p.outputs) is not None)


def _raw_instantiate(path, kind=fmi2CoSimulation, guid=None, location=None, prepare=None):
    md = read_model_description(path)
    unzip = extract(path)
    fmu = FMU2Slave(guid=md.guid, unzipDirectory=unzip,
                    modelIdentifier=md.coSimulation.modelIdentifier, instanceName="raw")
    if location is None:
        location = pathlib.Path(unzip, "resources").as_uri()
    if prepare is not None:
        prepare(md)
    printed = io.StringIO()
    with contextlib.redirect_stdout(printed):  # fmpy's default logger prints
        component = fmu.fmi2Instantiate(b"raw", kind, (guid or md.guid).encode(),
                                        location.encode("utf-8"), defaultCallbacks, 0, 0)
    refused = component is None
    if not refused:
        fmu.fmi2FreeInstance(component)
    return {"refused": refused, "messages": printed.getvalue().splitlines(), "calls": []}


def case_wrong_guid(path):
    return _raw_instantiate(path, guid="{00000000-0000-0000-0000-000000000001}")


def case_model_exchange(path):
    return _raw_instantiate(path, kind=fmi2ModelExchange)


def case_resource_missing(path):
    return _raw_instantiate(path, location="file:///nonexistent/eme-cosim/resources")


def case_resource_non_ascii(path):
    folder = tempfile.mkdtemp(prefix="J\u00fcrgen \u00e4 ")
    tempfile.tempdir = folder  # FmuRunner extracts the FMU under it: a non-ASCII resources path
    try:
        copy = pathlib.Path(folder) / "M\u00fcller.fmu"
        shutil.copyfile(path, copy)
        p = Probe(copy)
        location = pathlib.Path(p.runner._unzip).as_uri()
        p.init()
        p.call("doStep", p.runner.step, 0.0, STEP_S)
        values = p.call("getReal", p.outputs)
        p.runner.close()
        return p.result(finite=values is not None and all(map(math.isfinite, values)),
                        location=location)
    finally:
        shutil.rmtree(folder, ignore_errors=True)


def _bad_step(path, size):
    p = Probe(path)
    p.init()
    p.call("doStep", p.runner.step, 0.0, size)
    return p.result(alive=p.call("getReal", p.outputs) is not None)


def case_step_huge(path):
    return _bad_step(path, 1e300)


def case_step_negative(path):
    return _bad_step(path, -1.0)


def case_step_zero(path):
    return _bad_step(path, 0.0)


def case_step_nan(path):
    return _bad_step(path, NAN)


def case_step_inf(path):
    return _bad_step(path, INF)


def case_dt_max_after_init(path):
    p = Probe(path)
    p.init()
    before = p.runner.get(["dt_max"])
    p.call("setReal", p.runner.set, {"dt_max": 0.5})
    return p.result(unchanged=p.runner.get(["dt_max"]) == before)


def _dt_max_before_init(path, value, step=False):
    p = Probe(path)
    fmu = p.runner.fmu
    p.call("setupExperiment", fmu.setupExperiment, None, 0.0)
    p.call("enterInitializationMode", fmu.enterInitializationMode)
    p.call("setReal", p.runner.set, {"dt_max": value})
    if step:
        p.call("exitInitializationMode", fmu.exitInitializationMode)
        p.call("doStep", p.runner.step, 0.0, STEP_S)
    return p.result(dt_max=p.runner.get(["dt_max"])[0])


def case_dt_max_zero(path):
    return _dt_max_before_init(path, 0.0)


def case_dt_max_nan(path):
    return _dt_max_before_init(path, NAN)


def case_dt_max_tiny(path):
    return _dt_max_before_init(path, 1e-300, step=True)


def case_coefficient_inf(path):
    p = Probe(path)
    p.init()
    name = _first(p, "parameter", "tunable")
    before = p.runner.get([name])
    p.call("setReal", p.runner.set, {name: INF})
    return p.result(variable=name, unchanged=p.runner.get([name]) == before)


def case_bad_input_step(path):
    p = Probe(path)
    p.init()
    fmu = p.runner.fmu
    p.call("doStep", p.runner.step, 0.0, STEP_S)
    saved = p.runner.get_state()
    before = p.outputs()
    p.call("setReal", p.runner.set, {_fuel(p): NAN})
    p.call("doStep", p.runner.step, STEP_S, STEP_S)
    facts = {"terminated": fmu.getBooleanStatus(fmi2Terminated),
             "last_successful_time": fmu.getRealStatus(fmi2LastSuccessfulTime),
             "outputs_unchanged": p.outputs() == before}
    p.call("setFMUstate", p.runner.set_state, saved)
    p.call("setReal", p.runner.set, {_fuel(p): p.start[_fuel(p)]})
    p.call("doStep", p.runner.step, STEP_S, STEP_S)
    facts["time_after_restore"] = fmu.getRealStatus(fmi2LastSuccessfulTime)
    return p.result(**facts)


def case_last_successful_time(path):
    p = Probe(path)
    p.init()
    fmu = p.runner.fmu
    first = fmu.getRealStatus(fmi2LastSuccessfulTime)
    p.call("doStep", p.runner.step, 0.0, STEP_S)
    return p.result(initial=first, after_step=fmu.getRealStatus(fmi2LastSuccessfulTime),
                    terminated=fmu.getBooleanStatus(fmi2Terminated))


def case_step_before_init(path):
    p = Probe(path)
    p.call("doStep", p.runner.step, 0.0, STEP_S)
    p.call("exitInitializationMode", p.runner.fmu.exitInitializationMode)
    p.init()  # a wrong call sequence does not destroy a good instance
    p.call("doStep", p.runner.step, 0.0, STEP_S)
    return p.result()


def _moved_inputs(p):
    """Inputs 30 % into their range from the start values (start is the low end)."""
    md = {v.name: v for v in p.runner.model_description.modelVariables}
    moved = {}
    for name in p.inputs:
        low, high = p.start[name], p.start[name]
        ranges = p.runner.normalisation_ranges()
        if name in ranges:
            low, high = ranges[name]
        elif md[name].min is not None and md[name].max is not None:
            low, high = float(md[name].min), float(md[name].max)
        moved[name] = p.start[name] + 0.3 * (high - low) if high > low else p.start[name] + 0.3
    if {"H", "Ma", "dT_ISA"} <= set(moved):
        # an FMU with the flight condition as inputs takes the fuel flow scaled to it
        # (corrected fuel flow: the range above is the one at SLS)
        from eme_cosim.data.flight import similarity
        theta, delta = similarity(moved["H"], moved["Ma"], moved["dT_ISA"])
        moved["W_f"] *= delta * math.sqrt(theta)
    return moved


def case_init_mode_outputs(path):
    p = Probe(path)
    fmu = p.runner.fmu
    p.call("setupExperiment", fmu.setupExperiment, None, 0.0)
    p.call("enterInitializationMode", fmu.enterInitializationMode)
    at_start = p.outputs()
    moved = _moved_inputs(p)
    p.call("setReal", p.runner.set, moved)
    in_init = p.outputs()
    p.call("exitInitializationMode", fmu.exitInitializationMode)
    after_exit = p.outputs()
    for k in range(10):
        p.call("doStep", p.runner.step, k * STEP_S, STEP_S)
    after_steps = p.outputs()
    return p.result(outputs=p.runner.outputs, at_start=at_start, in_init=in_init,
                    after_exit=after_exit, after_steps=after_steps, moved=moved)


def _run(p, n, change_at):
    rows = []
    moved = _moved_inputs(p)
    for k in range(n):
        if k == change_at:
            p.runner.set(moved)
        p.runner.step(k * STEP_S, STEP_S)
        rows.append(p.outputs())
    return rows


def case_reset_rerun(path):
    p = Probe(path)
    p.init()
    first = _run(p, 30, 5)
    p.call("reset", p.runner.fmu.reset)
    p.init()
    second = _run(p, 30, 5)
    return p.result(equal=first == second, rows=len(first))


def case_two_instances(path):
    alone = Probe(path, "alone")
    alone.init()
    expected = _run(alone, 30, 5)
    alone.runner.close()
    a, b = Probe(path, "a"), Probe(path, "b")
    a.init()
    b.init(_moved_inputs(b))
    rows = []
    moved = _moved_inputs(a)
    for k in range(30):
        if k == 5:
            a.runner.set(moved)
        a.runner.step(k * STEP_S, STEP_S)
        b.runner.step(k * STEP_S, STEP_S)
        rows.append(a.outputs())
        b.outputs()
    return {"calls": a.calls + b.calls, "messages": [], "equal": rows == expected}


def case_fmpy_simulate_bad_sample(path):
    """fmpy.simulate_fmu over 1 s with one NaN fuel sample at 0.5 s."""
    import numpy as np

    md = read_model_description(path)
    fuel = next(v for v in md.modelVariables if v.causality == "input")
    others = [v for v in md.modelVariables if v.causality == "input" and v is not fuel]
    times = np.array([0.0, 0.5, 0.5, 0.6, 0.6, 1.0])
    values = np.full(times.shape, float(fuel.start))
    values[2:4] = NAN
    dtype = [("time", float), (fuel.name, float)] + [(v.name, float) for v in others]
    signals = np.zeros(times.shape, dtype=dtype)
    signals["time"], signals[fuel.name] = times, values
    for v in others:
        signals[v.name] = float(v.start)
    printed = io.StringIO()
    error = None
    rows = None
    with contextlib.redirect_stdout(printed):
        try:
            result = simulate_fmu(path, start_time=0.0, stop_time=1.0, step_size=STEP_S,
                                  output_interval=STEP_S, input=signals)
            rows = len(result)
        except Exception as exc:  # noqa: BLE001 - the case records what fmpy does
            error = str(exc)
    return {"calls": [], "messages": printed.getvalue().splitlines(), "error": error,
            "rows": rows}


def case_input_limits(path):
    """Each input a hair inside its modelDescription max and min, and a hair outside: is it
    refused by the input range (a message naming the allowed range)?"""
    p = Probe(path)
    p.init()
    md = {v.name: v for v in p.runner.model_description.modelVariables}
    tried = []
    for name in p.inputs:
        low, high = float(md[name].min), float(md[name].max)
        eps = 1e-9 * (high - low)  # a hair inside and outside (rounding of phys <-> norm)
        for value in (high - eps, low + eps, high + eps, low - eps):
            saved = p.runner.get_state()
            p.call("setReal", p.runner.set, {name: value})
            before = len(p.runner.messages)
            p.call("doStep", p.runner.step, 0.0, STEP_S)
            texts = [m for _, m in p.runner.messages[before:]]
            tried.append({"input": name, "value": value, "status": p.calls[-1][1],
                          # a corrected model's FMU names the corrected value
                          "range_refused": any((f"input {name} = " in m
                                                or f"input {name} (corrected) = " in m)
                                               and "allowed range" in m for m in texts)})
            p.call("setFMUstate", p.runner.set_state, saved)
            p.runner.free_state(saved)
            p.runner.set({name: p.start[name]})
    return p.result(tried=tried)


class _Blocked:
    """A meta-path finder that makes *package* unimportable (a host Python without it)."""

    def __init__(self, package):
        self.package = package

    def find_spec(self, name, path=None, target=None):
        if name == self.package or name.startswith(self.package + "."):
            raise ImportError(f"No module named {name!r} (blocked by the test)")
        return None


def _instantiate_without(path, package):
    """Instantiate in a Python without *package*; fmpy has already imported numpy for itself,
    so the package is blocked for imports from now on."""
    def block(md):
        for name in [m for m in sys.modules if m == package or m.startswith(package + ".")]:
            del sys.modules[name]
        sys.meta_path.insert(0, _Blocked(package))

    result = _raw_instantiate(path, prepare=block)
    result["package"] = package
    return result


def case_missing_package(path):
    """Instantiate in a Python without numpy (every pythonfmu FMU needs it)."""
    return _instantiate_without(path, "numpy")


def case_without_scipy(path):
    """Instantiate in a Python without scipy (no FMU needs it: the engine's map slopes are
    numpy code)."""
    return _instantiate_without(path, "scipy")


CASES = {name[len("case_"):]: function for name, function in globals().items()
         if name.startswith("case_")}


def main(fmu_path, case, out_path):
    result = CASES[case](fmu_path)
    with open(out_path, "w") as handle:
        json.dump(result, handle, indent=1, allow_nan=True)


if __name__ == "__main__":
    main(*sys.argv[1:4])
    # pythonfmu 0.7's exit-time destructor (docs/fmu.md): skip the C exit handlers, also after
    # the raw instantiations FmuRunner did not see
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(0)
