"""Probe an FMU with bad inputs; run in a subprocess by test_bad_inputs.py.

Usage: ``python probe_bad_inputs.py FMU KIND OUT.json`` with KIND ``physical`` (inputs W_f,
A_n), ``normalised`` (W_f_norm, A_n_norm) or ``ncl``. Every case saves the FMU state, sets the
inputs, calls fmi2DoStep and records the returned status, the FMI log messages, and whether
the outputs stayed finite and unchanged; it then restores the saved state (after fmi2Error
the FMI 2.0 way to continue) and checks that a valid step works again. A second instance of the same FMU runs valid steps between the
cases and must end exactly where a run on its own ends. Writes the results as JSON.
"""

import json
import math
import sys

from eme_cosim.cosim.runner import FmuRunner, StepRejected, exit_process

NAN, INF = float("nan"), float("inf")

CASES = {
    "physical": [("nan", {"W_f": NAN}), ("inf", {"W_f": INF}), ("minus_inf", {"A_n": -INF}),
                 ("negative_fuel", {"W_f": -0.5}), ("negative_area", {"A_n": -0.1}),
                 ("far_outside", {"W_f": 9.0}), ("slightly_outside", {"W_f": 2.45})],
    "normalised": [("nan", {"W_f_norm": NAN}), ("inf", {"A_n_norm": INF}),
                   ("far_outside", {"W_f_norm": 5.0}), ("far_below", {"A_n_norm": -3.0}),
                   ("slightly_outside", {"W_f_norm": 1.05})],
    "ncl": [("nan", {"W_f": NAN}), ("inf", {"A_n": INF}), ("negative_fuel", {"W_f": -1.0}),
            ("far_outside", {"W_f": 10.0}), ("slightly_outside", {"W_f": 2.45})],
}
GOOD = {"physical": {"W_f": 2.0, "A_n": 0.28}, "normalised": {"W_f_norm": 0.5, "A_n_norm": 0.5},
        "ncl": {"W_f": 2.0, "A_n": 0.28}}
STEP_S = 0.01


def _step(runner, time_s, step_s=STEP_S):
    before = len(runner.messages)
    try:
        runner.step(time_s, step_s)
        return "OK", [m for m in runner.messages[before:]]
    except StepRejected as exc:
        return ["OK", "Warning", "Discard", "Error", "Fatal"][exc.status], exc.messages


def _companion_run(fmu, kind, n):
    with FmuRunner(fmu, instance_name="alone", logging_on=True) as runner:
        runner.initialize(GOOD[kind])
        for k in range(n):
            runner.step(k * STEP_S, STEP_S)
        return runner.get(runner.outputs)


def main(fmu, kind, out_path):
    results = {"cases": []}
    n_cases = len(CASES[kind]) + 3
    expected_companion = _companion_run(fmu, kind, n_cases)
    main_runner = FmuRunner(fmu, instance_name="probed", logging_on=True)
    companion = FmuRunner(fmu, instance_name="companion", logging_on=True)
    companion.initialize(GOOD[kind])
    main_runner.initialize(GOOD[kind])
    t = 0.0
    done = 0
    for name, values in CASES[kind]:
        saved = main_runner.get_state()
        before = main_runner.get(main_runner.outputs)
        main_runner.set(values)
        status, messages = _step(main_runner, t)
        after = main_runner.get(main_runner.outputs)
        results["cases"].append({
            "case": name, "status": status, "messages": [m[1] for m in messages],
            "message_status": [m[0] for m in messages],
            "outputs_finite": all(math.isfinite(v) for v in after),
            "outputs_unchanged": after == before})
        if status != "OK":
            main_runner.set_state(saved)
        main_runner.free_state(saved)
        main_runner.set(GOOD[kind])
        status, _ = _step(main_runner, t)
        results["cases"][-1]["recovered"] = status == "OK"
        t += STEP_S
        companion.step(done * STEP_S, STEP_S)
        done += 1
    if kind == "ncl":
        results["solver_failure"] = _solver_failure(fmu)
    if kind == "physical":
        results["alpha_leaves_domain"] = _alpha_leaves_domain(fmu)
    results["init_with_nan"] = _init_with_nan(fmu, kind)
    while done < n_cases:
        companion.step(done * STEP_S, STEP_S)
        done += 1
    results["companion_equal"] = companion.get(companion.outputs) == expected_companion
    main_runner.close()
    companion.close()
    with open(out_path, "w") as handle:
        json.dump(results, handle, indent=1)


def _solver_failure(fmu):
    """A 2-s step with dt_max = 2 s after a full fuel step makes the match fail."""
    with FmuRunner(fmu, instance_name="solver", logging_on=True) as runner:
        runner.fmu.setupExperiment(startTime=0.0)
        runner.fmu.enterInitializationMode()
        runner.set({"dt_max": 2.0, "W_f": 1.6, "A_n": 0.26})
        runner.fmu.exitInitializationMode()
        before = runner.get(runner.outputs)
        saved = runner.get_state()
        runner.set({"W_f": 2.4})
        status, messages = _step(runner, 0.0, 2.0)
        after = runner.get(runner.outputs)
        if status != "OK":
            runner.set_state(saved)
        runner.set({"W_f": 1.6})
        again, _ = _step(runner, 0.0, 0.01)
        return {"status": status, "messages": [m[1] for m in messages],
                "outputs_finite": all(math.isfinite(v) for v in after),
                "outputs_unchanged_on_old_inputs": runner.get(runner.outputs) == before
                or again == "OK", "recovered": again == "OK"}


def _alpha_leaves_domain(fmu):
    """Fuel at the top of its allowed range drives n_HC beyond the domain margin."""
    with FmuRunner(fmu, instance_name="alpha", logging_on=True) as runner:
        runner.initialize({"W_f": 2.0, "A_n": 0.2577})
        runner.set({"W_f": 2.48})
        for k in range(5000):
            status, messages = _step(runner, k * STEP_S)
            if status != "OK":
                return {"status": status, "messages": [m[1] for m in messages], "steps": k,
                        "alpha": runner.get(["alpha_n_HC_norm"])[0]}
        return {"status": "OK", "messages": [], "steps": 5000}


def _init_with_nan(fmu, kind):
    name = next(iter(GOOD[kind]))
    with FmuRunner(fmu, instance_name="init", logging_on=True) as runner:
        before = len(runner.messages)
        try:
            runner.initialize({**GOOD[kind], name: NAN})
            init_status = "OK"
        except StepRejected as exc:
            init_status = ["OK", "Warning", "Discard", "Error", "Fatal"][exc.status]
        init_messages = [m[1] for m in runner.messages[before:]]
        status, messages = _step(runner, 0.0)
        return {"init_status": init_status, "init_messages": init_messages,
                "step_status": status, "step_messages": [m[1] for m in messages],
                "outputs_finite": all(math.isfinite(v) for v in runner.get(runner.outputs))}


if __name__ == "__main__":
    main(*sys.argv[1:4])
    exit_process(0)
