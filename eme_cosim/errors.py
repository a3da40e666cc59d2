"""Exception hierarchy of eme-cosim.

Every exception subclasses a built-in (mostly ``ValueError`` or ``RuntimeError``) so callers
that do not know this package can still catch it, and :class:`EmeCosimError` so the CLI can
turn any of them into one line on stderr with exit status 2.

This module imports nothing but the standard library: it is vendored into FMU resources.
"""

import re


class EmeCosimError(Exception):
    """Base class of every error raised deliberately by eme-cosim."""


class InputDataError(EmeCosimError, ValueError):
    """A data file or array is malformed: missing column, NaN, unsorted time, bad value.

    Messages name the file (if any), the column, the row and the offending value.
    """


class ModelFileError(EmeCosimError, ValueError):
    """A model file (JSON) is malformed or inconsistent; the message names the field."""


class ConvergenceError(EmeCosimError, RuntimeError):
    """A nonlinear solve did not converge.

    Attributes
    ----------
    inputs : dict
        The inputs (name -> value) of the point that failed.
    residuals : list of float
        The normalised residuals at the last iterate.
    iterations : int
        Number of iterations performed.
    unknowns : list of float
        The last iterate of the unknowns (empty if the solve could not start); callers use
        it to diagnose a stall, e.g. beyond the component maps.

    Parameters
    ----------
    message : str
    inputs : dict, optional
    residuals : sequence of float, optional
    iterations : int, optional
    unknowns : sequence of float, optional
    """

    def __init__(self, message, inputs=None, residuals=None, iterations=None, unknowns=None):
        super().__init__(message)
        self.inputs = dict(inputs or {})
        self.residuals = list(residuals) if residuals is not None else []
        self.iterations = iterations
        self.unknowns = list(unknowns) if unknowns is not None else []


class OutOfDomainError(EmeCosimError, ValueError):
    """An input lies outside the domain a model or map can represent."""


class IdentificationError(EmeCosimError, ValueError):
    """Identification cannot proceed: too few points, rank deficiency, bad roles."""


class CompilerError(EmeCosimError, RuntimeError):
    """No C compiler was found, or compiling a shared library failed (:mod:`eme_cosim.cbuild`).

    The message names the compilers tried, or the command and what the compiler printed.
    """


class FMUBuildError(EmeCosimError, RuntimeError):
    """Building, compiling or post-processing an FMU failed."""


class NativeBackendError(FMUBuildError):
    """The compiled EME simulation backend cannot be built or loaded.

    Raised by ``fmu.native_sim.simulate(..., backend="native")`` (no C compiler, a compiler error,
    an unwritable cache folder, a library that does not fit the model); with
    ``backend="auto"`` the simulation falls back to the Python backend instead.
    """


class ValidationError(EmeCosimError, ValueError):
    """A collection of validation problems, raised once with the full list.

    Parameters
    ----------
    problems : list of str
        Every problem found; the message joins them.
    """

    def __init__(self, problems):
        self.problems = list(problems)
        super().__init__("; ".join(self.problems))


class ControllerFileError(EmeCosimError, ValueError):
    """A controller file (JSON) is malformed, inconsistent or unsafe; lists every problem.

    Parameters
    ----------
    problems : list of str
        Every problem found (field, value, what was expected); the message joins them.
    """

    def __init__(self, problems):
        self.problems = list(problems)
        super().__init__("; ".join(self.problems))


# ----------------------------------------------------------------- messages on one line
#: Longest error message printed (a hostile model file can make one of megabytes).
MAX_MESSAGE = 1000

#: A numpy scalar's repr inside a message (``np.float64(100.0)``): printed as the number.
_NUMPY_REPR = re.compile(r"np\.(?:float|int|uint|complex|bool_?)\d*\(([^()]*)\)")


def one_line(text):
    """*text* as one line of at most :data:`MAX_MESSAGE` characters, numpy reprs as numbers.

    Parameters
    ----------
    text : str
        A message.

    Returns
    -------
    str
    """
    text = _NUMPY_REPR.sub(r"\1", " ".join(str(text).split()))
    if len(text) > MAX_MESSAGE:
        text = f"{text[:MAX_MESSAGE]}... (message of {len(text)} characters cut)"
    return text
