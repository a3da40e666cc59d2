"""Helpers of the FMU tests: drive an FMU with fmpy over an input table."""

import numpy as np

from eme_cosim.cosim.runner import FmuRunner


def run_fmpy(fmu_path, inputs, outputs, step_s, read_after_step=False, start=None,
             time_s=None):
    """Run *fmu_path* over ``inputs[name][k]`` (one value per communication point).

    Communication points are ``k * step_s`` with steps of exactly ``step_s``, or *time_s*
    when given (then step k is ``time_s[k + 1] - time_s[k]``, exactly what an in-process
    simulation of the same table integrates).

    With ``read_after_step`` False (the harness's order) row k holds the outputs read after
    setting the inputs of point k, before stepping; with True, the outputs after the step
    (libcosim's order).

    Returns
    -------
    numpy.ndarray
        ``(n, len(outputs))``.
    """
    names = list(inputs)
    n = len(inputs[names[0]])
    if time_s is None:
        # a fixed communication step, as libcosim and most importers use
        starts, steps = np.arange(n) * step_s, np.full(n, float(step_s))
    else:
        time_s = np.asarray(time_s, dtype=float)
        starts, steps = time_s[:-1], np.diff(time_s)
    rows = []
    with FmuRunner(fmu_path, logging_on=True) as runner:
        runner.initialize(start or {k: inputs[k][0] for k in names})
        for k in range(n):
            runner.set({name: inputs[name][k] for name in names})
            if read_after_step:
                runner.step(starts[k], steps[k])
                rows.append(runner.get(outputs))
            else:
                rows.append(runner.get(outputs))
                if k + 1 < n:
                    runner.step(starts[k], steps[k])
        assert not [m for m in runner.messages if m[0] >= 2], runner.messages
    return np.array(rows)
