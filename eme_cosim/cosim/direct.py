"""Driving FMUs over a whole input grid with direct fmi2 calls (the fast path of batch cases).

fmpy's ``FMU2Slave.setReal``/``getReal`` build new ctypes arrays and Python lists on every
call, so a native FMU whose step costs under a microsecond in C costs several microseconds
per communication step through fmpy. :class:`DirectFmi2` calls the same standard FMI 2.0
functions (``fmi2SetReal``, ``fmi2GetReal``, ``fmi2DoStep``; no private entry point) of the
shared library fmpy has already loaded, through its own ctypes prototypes that take raw
addresses: the value-reference arrays are built once, and the value arguments point into
preallocated numpy arrays (row *k* of the inputs is read by the FMU, row *k* of the outputs
written by it), so no Python object is made per value.

:func:`run_grid` drives :class:`~eme_cosim.cosim.sidebyside.DrivenFmu` objects (the
harness's input mapping, unit conversion and normalisation) over the communication grid with
the calls of :func:`eme_cosim.cosim.sidebyside.run_side_by_side` and the same values, so
the recorded outputs are bit-identical to the harness's (tested). The FMUs are not coupled
(each gets its inputs from the table only), so each one runs a block of steps on its own
before the next FMU runs the same block; a refused call is reported as the lockstep loop
would report it (the earliest point, the first FMU at that point).
"""

import ctypes
import time

import numpy as np

from .. import interrupts
from .runner import StepRejected

#: Steps of the first block between two checks (timeout, stop request); blocks double while
#: one takes less than :data:`CHECK_S`, up to :data:`MAX_BLOCK` steps.
FIRST_BLOCK = 64
MAX_BLOCK = 65536
CHECK_S = 0.02

_SET, _GET, _STEP = "fmi2SetReal", "fmi2GetReal", "fmi2DoStep"


def _function(dll, name):
    # dll[name] is a new function object each time (getattr would return the one fmpy
    # configured with its argtypes). No argtypes: every argument is passed as a ctypes
    # object already of the C type, which skips ctypes' per-call argument conversion
    # (about 0.4 us of the ~3.5 us of a native FMU's step)
    function = dll[name]
    function.argtypes = None
    function.restype = ctypes.c_int
    return function


class DirectFmi2:
    """The fmi2 calls of one instantiated FMU with fixed inputs and outputs.

    Parameters
    ----------
    runner : eme_cosim.cosim.runner.FmuRunner
        The instance (initialised by the caller).
    inputs, outputs : sequence of str
        Variables set and read at every point, in the column order of the value arrays.
    """

    def __init__(self, runner, inputs, outputs):
        dll = runner.fmu.dll
        self._set, self._get = _function(dll, _SET), _function(dll, _GET)
        self._step = _function(dll, _STEP)
        self.runner = runner
        self.n_in, self.n_out = len(inputs), len(outputs)
        # kept referenced: the FMU reads them through their addresses
        self._in_vr = (ctypes.c_uint * max(1, self.n_in))(*[runner.vr[n] for n in inputs])
        self._out_vr = (ctypes.c_uint * max(1, self.n_out))(*[runner.vr[n] for n in outputs])

    def run(self, values, out, times, step_s, start, stop):
        """Points *start* .. *stop* - 1: set row *k* of *values*, read row *k* of *out*, then
        step from ``times[k]`` over *step_s* (not after the last point of *times*).

        Parameters
        ----------
        values : numpy.ndarray
            C-contiguous float64, ``(points, inputs)``.
        out : numpy.ndarray
            C-contiguous float64, ``(points, outputs)``, written.
        times : list of float
            The communication points.
        step_s : float
            Communication step [s].
        start, stop : int
            The points to run.

        Returns
        -------
        None or tuple
            ``None`` when every call returned OK or Warning, else ``(k, function, status,
            messages)`` of the refused call (messages: those logged at point *k*).
        """
        set_real, get_real, do_step = self._set, self._get, self._step
        # the C types of fmi2Component, size_t, fmi2Real and fmi2Boolean (see _function)
        c = ctypes.c_void_p(self.runner.fmu.component)
        in_vr, n_in = self._in_vr, ctypes.c_size_t(self.n_in)
        out_vr, n_out = self._out_vr, ctypes.c_size_t(self.n_out)
        in_base, in_row = values.ctypes.data, 8 * self.n_in
        out_base, out_row = out.ctypes.data, 8 * self.n_out
        in_at, out_at = ctypes.c_void_p(), ctypes.c_void_p()
        t, h, no_rollback = ctypes.c_double(), ctypes.c_double(step_s), ctypes.c_int(1)
        messages = self.runner.messages
        last = len(times) - 1
        for k in range(start, stop):
            before = len(messages)
            in_at.value = in_base + k * in_row
            status = set_real(c, in_vr, n_in, in_at)
            if status > 1:
                return k, _SET, status, messages[before:]
            out_at.value = out_base + k * out_row
            status = get_real(c, out_vr, n_out, out_at)
            if status > 1:
                return k, _GET, status, messages[before:]
            if k < last:
                t.value = times[k]
                status = do_step(c, t, h, no_rollback)
                if status > 1:
                    return k, _STEP, status, messages[before:]
        return None


def run_grid(driven, inputs, grid, step_s, check=None):
    """Drive initialised *driven* FMUs over *grid* with :class:`DirectFmi2`, as the harness's
    lockstep loop would: every point's inputs set, every output read, then one step.

    Each :class:`~eme_cosim.cosim.sidebyside.DrivenFmu` gets its ``records`` (a
    ``(points, outputs)`` array) and its ``wall_s`` (time in its calls) filled in, ready for
    its ``result``.

    Parameters
    ----------
    driven : sequence of eme_cosim.cosim.sidebyside.DrivenFmu
        The FMUs, reference first, each initialised on point 0.
    inputs : dict
        ``column -> array`` on *grid* (:func:`eme_cosim.cosim.sidebyside.communication_grid`).
    grid : numpy.ndarray
        The communication points [s].
    step_s : float
        Communication step [s].
    check : callable, optional
        ``check(k)`` between blocks of steps (*k*: the next point); it may raise to stop the
        run (a timeout, a stop request).

    Raises
    ------
    StepRejected
        For the earliest refused call (at the first FMU refusing at that point), naming the
        function, the FMU file and the time, as the harness does.
    """
    times = np.asarray(grid, dtype=float).tolist()
    n = len(times)
    calls = []
    for d in driven:
        values = np.ascontiguousarray(d.input_array(inputs), dtype=float)
        out = np.empty((n, len(d.output_vars)), dtype=float)
        calls.append((d, DirectFmi2(d.runner, list(d.input_map), d.output_vars), values, out))
    k, block = 0, FIRST_BLOCK
    while k < n:
        stop = min(n, k + block)
        t0 = time.perf_counter()
        failures = []
        for index, (d, fmi, values, out) in enumerate(calls):
            t1 = time.perf_counter()
            failure = fmi.run(values, out, times, step_s, k, stop)
            d.wall_s += time.perf_counter() - t1
            if failure is not None:
                failures.append((failure[0], index, failure))
        # Ctrl-C that an FMU's logger callback swallowed during the block (interrupts)
        interrupts.raise_pending()
        if failures:
            point, index, (_, function, status, messages) = min(failures, key=lambda f: f[:2])
            d = calls[index][0]
            raise StepRejected(f"{function} of {d.path.name} at t={times[point]!r} s", status,
                               messages)
        if time.perf_counter() - t0 < CHECK_S:
            block = min(MAX_BLOCK, 2 * block)
        k = stop
        if check is not None and k < n:
            check(k)
    for d, _, _, out in calls:
        d.records = out
