"""Driving one FMI 2.0 Co-Simulation FMU with fmpy, step by step.

:class:`FmuRunner` wraps ``fmpy.fmi2.FMU2Slave``: it reads the modelDescription once, keeps
the value references of inputs and outputs, collects the FMU's log messages (with their FMI
status) instead of printing them, and turns a non-OK status into a :class:`StepRejected`
that carries the messages, so the harness, the tests and the benchmark handle a refused step
the same way. It also reads the normalisation ranges the eme-cosim FMUs carry as constants
(``norm.X.low`` / ``norm.X.high``).
"""

import ctypes
import itertools
import logging
import os
import pathlib
import shutil
import sys
import tempfile

from .. import interrupts
from ..errors import EmeCosimError, InputDataError

STATUS_NAMES = ("OK", "Warning", "Discard", "Error", "Fatal", "Pending")

# fmpy's logger proxy (it formats the variadic FMI message) keeps ONE process-wide target
# function, so every runner shares one callback and messages are routed by the
# componentEnvironment pointer, which FMUs pass back unchanged.
_MESSAGES = {}
_ENVIRONMENT_IDS = itertools.count(1)
_SHARED = {}

#: Whether a pythonfmu FMU has been instantiated in this process (see :func:`exit_process`).
_PYTHONFMU = {"loaded": False}


def exit_process(status):
    """End the process with exit *status*, safely also after pythonfmu FMUs were loaded.

    pythonfmu 0.7's shared library runs a destructor at process exit
    (``finalizePythonInterpreter``, from ``_dl_fini``) that reads an object its own static
    destructor has already freed (valgrind: invalid read of a block freed in
    ``__run_exit_handlers``). Usually harmless, now and then it corrupts the heap and the
    process aborts after all its work is done ("corrupted double-linked list", status -6).
    Where such an FMU was loaded, this flushes Python's streams and logging and leaves with
    ``os._exit``, which skips the C exit handlers; otherwise it is ``sys.exit(status)``.
    Call it last, from a program's entry point only (never from a library or a test process).
    """
    if not _PYTHONFMU["loaded"]:
        sys.exit(status)
    logging.shutdown()
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except (OSError, ValueError):
            pass
    os._exit(int(status or 0))


def _dispatch(environment, _instance, status, _category, message):
    target = _MESSAGES.get(environment)
    if target is not None:
        target.append((int(status), message.decode("utf-8", "replace")))


def _shared_logger():
    if "logger" not in _SHARED:
        from fmpy.fmi2 import fmi2CallbackLoggerTYPE
        # Ctrl-C inside the callback is recorded, raised after the FMI call (interrupts)
        _SHARED["logger"] = fmi2CallbackLoggerTYPE(interrupts.callback(_dispatch))
    return _SHARED["logger"]


class StepRejected(EmeCosimError, RuntimeError):
    """An FMU call returned fmi2Discard, fmi2Error or fmi2Fatal.

    Parameters
    ----------
    function : str
        The FMI function that failed.
    status : int
        Its FMI status.
    messages : list of (int, str)
        The log messages the FMU wrote during the call.

    Attributes
    ----------
    function : str
        The FMI function (``fmi2DoStep``).
    status : int
        Its FMI status.
    messages : list of (int, str)
        The log messages (status, text) the FMU wrote during the call.
    """

    def __init__(self, function, status, messages):
        self.function, self.status, self.messages = function, status, list(messages)
        texts = "; ".join(text for _, text in messages) or "no message logged"
        super().__init__(f"{function} returned {STATUS_NAMES[status]}: {texts}")


def _read_model_description(read, path):
    """fmpy's ``read_model_description`` of *path*; a file that is not an FMU (not a zip, no
    or an invalid modelDescription.xml) is an :class:`InputDataError` naming the file."""
    import zipfile

    if not os.path.isfile(path):
        raise FileNotFoundError(2, "FMU not found", path)
    try:
        return read(path)
    except (zipfile.BadZipFile, KeyError, ValueError, SyntaxError) as exc:
        # fmpy's ValidationError is an Exception listing the schema problems; lxml's parse
        # errors are SyntaxErrors; a zip without modelDescription.xml raises KeyError
        raise InputDataError(f"{path}: not a valid FMI 2.0 FMU: {exc}") from None
    except Exception as exc:  # noqa: BLE001 - fmpy.model_description.ValidationError
        if type(exc).__name__ == "ValidationError":
            raise InputDataError(f"{path}: not a valid FMI 2.0 FMU: {exc}") from None
        raise


class FmuRunner:
    """One instance of an FMU, loaded with fmpy.

    Parameters
    ----------
    fmu_path : path-like
        The ``.fmu`` file.
    instance_name : str, optional
        FMI instance name (default the file stem).
    logging_on : bool
        FMI debug logging. Every eme-cosim FMU delivers errors and warnings either way
        (docs/fmu.md, "FMU error policy"); it adds the debug messages.

    Attributes
    ----------
    model_description : fmpy.model_description.ModelDescription
    inputs, outputs : list of str
        Variable names by causality, in modelDescription order.
    messages : list of (int, str)
        Every log message so far, ``(FMI status, text)``.
    """

    def __init__(self, fmu_path, instance_name=None, logging_on=False):
        from fmpy import extract, read_model_description
        from fmpy.fmi2 import FMU2Slave

        self.fmu_path = str(fmu_path)
        self.model_description = _read_model_description(read_model_description,
                                                         self.fmu_path)
        md = self.model_description
        self.variables = {v.name: v for v in md.modelVariables}
        self.vr = {v.name: v.valueReference for v in md.modelVariables}
        self.inputs = [v.name for v in md.modelVariables if v.causality == "input"]
        self.outputs = [v.name for v in md.modelVariables if v.causality == "output"]
        self.messages = []
        self._environment = next(_ENVIRONMENT_IDS)
        _MESSAGES[self._environment] = self.messages
        self._unzip = extract(self.fmu_path, unzipdir=tempfile.mkdtemp(prefix="emecosim_run_"))
        if (pathlib.Path(self._unzip) / "resources" / "slavemodule.txt").is_file():
            _PYTHONFMU["loaded"] = True       # a pythonfmu FMU: see exit_process
        self._callbacks = self._make_callbacks()
        name = instance_name or md.modelName
        self.fmu = FMU2Slave(guid=md.guid, unzipDirectory=self._unzip,
                             modelIdentifier=md.coSimulation.modelIdentifier,
                             instanceName=name)
        self.fmu.instantiate(callbacks=self._callbacks, loggingOn=logging_on)
        self._closed = False
        try:
            interrupts.raise_pending()
        except KeyboardInterrupt:
            self.close()
            raise

    def _make_callbacks(self):
        from fmpy import calloc, free
        from fmpy.fmi2 import (fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE,
                               fmi2CallbackFunctions)

        callbacks = fmi2CallbackFunctions()
        callbacks.logger = _shared_logger()
        callbacks.componentEnvironment = self._environment
        callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
        try:
            from fmpy.logging import addLoggerProxy
            # the FMI logger is variadic; the proxy formats the message before our callback
            addLoggerProxy(ctypes.byref(callbacks))
        except Exception:  # noqa: BLE001 - without the proxy, messages arrive unformatted
            pass
        return callbacks

    # ------------------------------------------------------------------ metadata
    def normalisation_ranges(self):
        """``{name: (low, high)}`` from the FMU's ``norm.<name>.low/high`` constants."""
        ranges = {}
        for name, var in self.variables.items():
            parts = name.split(".")
            if len(parts) == 3 and parts[0] == "norm" and parts[2] in ("low", "high"):
                ranges.setdefault(parts[1], {})[parts[2]] = float(var.start)
        return {n: (r["low"], r["high"]) for n, r in ranges.items() if len(r) == 2}

    def unit(self, name):
        """Unit of variable *name* (its own or its declared type's; ``""`` when none)."""
        var = self.variables[name]
        declared = getattr(var, "declaredType", None)
        return var.unit or (getattr(declared, "unit", None) if declared is not None else None) \
            or ""

    # ------------------------------------------------------------------ calls
    def _call(self, function, call):
        from fmpy.fmi1 import FMICallException

        before = len(self.messages)
        try:
            result = call()
        except FMICallException as exc:
            interrupts.raise_pending()      # Ctrl-C during the call comes first
            raise StepRejected(function, int(exc.status), self.messages[before:]) from None
        interrupts.raise_pending()
        return result

    def initialize(self, start_values, start_time_s=0.0, stop_time_s=None):
        """Set up, set *start_values* (name -> value) in initialization mode, and exit it.

        Parameters
        ----------
        start_values : mapping
            ``variable name -> value`` set in initialization mode.
        start_time_s : float, optional
            Start time [s].
        stop_time_s : float, optional
            Stop time [s] passed to fmi2SetupExperiment, if known.
        """
        self._call("fmi2SetupExperiment",
                   lambda: self.fmu.setupExperiment(startTime=start_time_s, stopTime=stop_time_s))
        self._call("fmi2EnterInitializationMode", self.fmu.enterInitializationMode)
        self.set(start_values)
        self._call("fmi2ExitInitializationMode", self.fmu.exitInitializationMode)

    def set(self, values):
        """Set real variables ``{name: value}``."""
        if values:
            names = list(values)
            self._call("fmi2SetReal", lambda: self.fmu.setReal(
                [self.vr[n] for n in names], [float(values[n]) for n in names]))

    def get(self, names):
        """Real values of *names*, as a list."""
        refs = [self.vr[n] for n in names]
        return self._call("fmi2GetReal", lambda: self.fmu.getReal(refs))

    def step(self, time_s, step_s):
        """One fmi2DoStep from *time_s* over *step_s* seconds; :class:`StepRejected` if not OK.

        Parameters
        ----------
        time_s : float
            Current communication point [s].
        step_s : float
            Communication step [s].
        """
        self._call("fmi2DoStep", lambda: self.fmu.doStep(currentCommunicationPoint=time_s,
                                                         communicationStepSize=step_s))

    def get_state(self):
        """fmi2GetFMUstate (free it with :meth:`free_state`)."""
        return self._call("fmi2GetFMUstate", self.fmu.getFMUstate)

    def set_state(self, state):
        """fmi2SetFMUstate."""
        self._call("fmi2SetFMUstate", lambda: self.fmu.setFMUstate(state))

    def free_state(self, state):
        """fmi2FreeFMUstate."""
        self._call("fmi2FreeFMUstate", lambda: self.fmu.freeFMUstate(state))

    def close(self):
        """Terminate, free the instance and remove the extracted files."""
        if self._closed:
            return
        self._closed = True
        try:
            self.fmu.terminate()
        except Exception:  # noqa: BLE001 - an instance after an error may refuse; still free
            pass
        self.fmu.freeInstance()
        _MESSAGES.pop(self._environment, None)
        shutil.rmtree(self._unzip, ignore_errors=True)
        interrupts.raise_pending()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
        return False
