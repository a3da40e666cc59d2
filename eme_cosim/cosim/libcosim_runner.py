"""Running an FMU with libcosimpy (Open Simulation Platform, FMI Library): a second importer.

The tests check that libcosim and fmpy give the same results. libcosim's step order differs
from the harness's: each ``execution.step()`` applies the override values set before it,
calls fmi2DoStep, then the observer samples the outputs, so an output sampled after step k
was computed with the inputs of step k. :func:`run_libcosim` therefore returns, for every
step, the outputs *after* the step; :func:`eme_cosim.cosim.runner.FmuRunner` reproduces that
order for the comparison (set inputs, step, read).

libcosim keeps time in integer nanoseconds and hands the FMU ``t_k = ns_k / 1e9`` and the
step ``t_{k+1} - t_k`` computed in doubles, which differs from the nominal step in the last
bits. The NCL's iterative match amplifies such a last-bit difference to ~1e-9 (normalised)
after a few thousand steps, so a comparison must drive fmpy with the same time points:
:func:`libcosim_time_points`.
"""

import numpy as np

from .. import interrupts
from ..errors import EmeCosimError

NANOSECONDS_PER_SECOND = 1_000_000_000


class LibcosimError(EmeCosimError, RuntimeError):
    """libcosim refused an FMU or a step."""


def libcosim_time_points(step_s, n_steps):
    """The communication points [s] libcosim uses for *n_steps* steps of *step_s* seconds.

    Parameters
    ----------
    step_s : float
        Communication step [s].
    n_steps : int
        Number of steps.

    Returns
    -------
    numpy.ndarray
        ``n_steps + 1`` times ``k * step_ns / 1e9``; libcosim's step k is their difference.
    """
    step_ns = int(round(step_s * NANOSECONDS_PER_SECOND))
    return np.array([k * step_ns / NANOSECONDS_PER_SECOND for k in range(n_steps + 1)])


def run_libcosim(fmu_path, inputs, outputs, step_s, n_steps, instance_name="fmu"):
    """Simulate *fmu_path* with libcosimpy, holding ``inputs[name][k]`` during step k.

    Parameters
    ----------
    fmu_path : path-like
    inputs : mapping of str to array_like
        Input name -> values, one per step (index 0 also initialises the FMU).
    outputs : sequence of str
        Output names to record.
    step_s : float
        Communication step [s]; must be a whole number of nanoseconds.
    n_steps : int
        Number of steps.
    instance_name : str

    Returns
    -------
    numpy.ndarray
        ``(n_steps, len(outputs))``: the outputs after each step.
    """
    from fmpy import read_model_description
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    from libcosimpy.CosimManipulator import CosimManipulator
    from libcosimpy.CosimObserver import CosimObserver
    from libcosimpy.CosimSlave import CosimLocalSlave

    log_output_level(CosimLogLevel.WARNING)  # libcosim logs every FMI call at debug level
    step_ns = int(round(step_s * NANOSECONDS_PER_SECOND))
    if abs(step_ns - step_s * NANOSECONDS_PER_SECOND) > 1e-3:
        raise LibcosimError(f"step {step_s!r} s is not a whole number of nanoseconds")
    md = read_model_description(str(fmu_path))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    execution = CosimExecution.from_step_size(step_size=step_ns)
    slave = CosimLocalSlave(fmu_path=str(fmu_path), instance_name=instance_name)
    index = execution.add_local_slave(local_slave=slave)
    if index < 0:
        raise LibcosimError(f"libcosim could not load {fmu_path}")
    manipulator = CosimManipulator.create_override()
    observer = CosimObserver.create_last_value()
    execution.add_manipulator(manipulator=manipulator)
    execution.add_observer(observer=observer)
    names = list(inputs)
    refs = [vr[n] for n in names]
    for name, ref in zip(names, refs):
        execution.real_initial_value(index, ref, float(inputs[name][0]))
    out_refs = [vr[n] for n in outputs]
    result = np.empty((n_steps, len(outputs)))
    for k in range(n_steps):
        manipulator.slave_real_values(index, refs, [float(inputs[n][k]) for n in names])
        stepped = execution.step()
        # Ctrl-C inside a Python FMU's step is swallowed there (the step fails): raise it
        interrupts.raise_pending()
        if not stepped:
            raise LibcosimError(f"libcosim step {k} of {fmu_path} failed")
        result[k] = observer.last_real_values(index, out_refs)
    return result
