"""Argument rules shared by every command: bounded numbers, output paths, one-line errors.

Every numeric option that could hang a command (a step of 1e-300 s), exhaust memory (an
order of 1e5) or do nothing silently (a window of 0) is parsed by :func:`bounded` types
whose range is part of the option's ``--help`` text; a value outside it is a usage error
(one line on stderr, exit status 2) before anything runs. :class:`OneLineParser` makes every
argparse error one line. :func:`check_outputs` refuses an output path that is an input or an
existing directory.
"""

import argparse
import math
import sys

from ..data.atomic import check_distinct, check_file_target
from ..eme.polynomial import MAX_DYNAMIC_DEGREE, MAX_ORDER
from ..engine.ambient import ENVELOPE
from ..errors import MAX_MESSAGE, one_line  # noqa: F401  (the CLI's message rule)

#: Exit status of a command stopped by Ctrl-C (128 + SIGINT, as a shell reports it).
EXIT_INTERRUPTED = 130

# The accepted range of every bounded option, in one place (inclusive; shown in --help).
#: Largest internal RK4 step of the EME model [s] (``simulate --dt-max``, ``export --dt``):
#: below 1e-4 s a path takes minutes, above 1 s the step exceeds the spool time constants.
EME_STEP_S = (1e-4, 1.0)
#: Largest internal NCL step [s] (``ncl simulate --dt``, ``export-ncl --dt``).
NCL_STEP_S = (1e-3, 1.0)
#: Sample interval of a standard path [s] (``paths --dt``): finer gives millions of rows.
PATH_DT_S = (1e-3, 10.0)
#: Communication step of ``validate --step`` [s].
COMMUNICATION_STEP_S = (1e-4, 10.0)
#: Noise seed and standard deviation (normalised units) of ``path12-noise``.
SEED = (0, 2 ** 32 - 1)
NOISE = (0.0, 1.0)
#: Levels per input of ``ncl steady`` (the paper: 10).
GRID_LEVELS = (2, 100)
#: Flight condition of every ``ncl`` command (``--altitude``, ``--mach``, ``--dt-isa``): the
#: box of the flight envelope (its ceiling and floor lines are checked by the engine).
ALTITUDE_M = ENVELOPE["H_m"]
MACH = ENVELOPE["Ma"]
DT_ISA_K = ENVELOPE["dT_ISA_K"]
#: Flight-condition levels of ``ncl envelope`` (altitudes; Mach numbers per altitude).
ENVELOPE_LEVELS = (2, 20)
#: Manifold polynomial order of ``identify --em-order``.
EM_ORDER = (0, MAX_ORDER)
#: ``identify --dynamic-degree``: total degree of the dynamic entries (1 = paper's affine form).
DYNAMIC_DEGREE = (1, MAX_DYNAMIC_DEGREE)
#: Savitzky-Golay window [samples] and degree of ``identify``.
DERIVATIVE_WINDOW = (3, 501)
DERIVATIVE_DEGREE = (1, 10)


class OneLineParser(argparse.ArgumentParser):
    """An ``ArgumentParser`` whose usage errors are one line on stderr, exit status 2."""

    def error(self, message):
        """Print ``eme-cosim: error: PROG: MESSAGE (see PROG --help)`` and exit 2.

        Parameters
        ----------
        message : str
            The argparse message.
        """
        text = one_line(message)
        command = self.prog.split(" ", 1)[1] if " " in self.prog else self.prog
        print(f"eme-cosim: error: {command}: {text} (see {self.prog} --help)",
              file=sys.stderr)
        sys.exit(2)


def _number_text(value):
    return f"{value:g}" if isinstance(value, float) else str(value)


class Bounded:
    """An argparse ``type``: a finite number within ``[low, high]``.

    Parameters
    ----------
    kind : type
        ``float`` or ``int``.
    low, high : float or int
        Inclusive bounds.
    unit : str
        Unit shown with the bounds (``"s"``), or empty.
    """

    def __init__(self, kind, low, high, unit=""):
        self.kind, self.low, self.high, self.unit = kind, low, high, unit
        self.__name__ = kind.__name__  # argparse names the type in its messages

    @property
    def range_text(self):
        """The bounds as shown in ``--help`` and in messages (``1e-05..10 s``)."""
        unit = f" {self.unit}" if self.unit else ""
        return f"{_number_text(self.low)}..{_number_text(self.high)}{unit}"

    def __call__(self, text):
        from ..data.names import shown

        try:
            value = self.kind(text)
        except (TypeError, ValueError):
            raise argparse.ArgumentTypeError(
                f"{shown(text)} is not {'an integer' if self.kind is int else 'a number'}; "
                f"expected {self.range_text}") from None
        if not (math.isfinite(value) and self.low <= value <= self.high):
            raise argparse.ArgumentTypeError(f"{shown(text)} is out of range; expected "
                                             f"{self.range_text}")
        return value


def bounded(parser, flag, kind, low, high, default, help, unit=""):
    """Add option *flag* taking a number in ``[low, high]``; the bounds end its help text.

    Parameters
    ----------
    parser : argparse.ArgumentParser
        Where to add it.
    flag : str
        The option (``"--dt"``).
    kind : type
        ``float`` or ``int``.
    low, high : float or int
        Inclusive bounds.
    default : float or int or None
        Default value (``None``: the library's default, stated in *help*).
    help : str
        Help text; ``" [range LOW..HIGH UNIT]"`` is appended.
    unit : str
        Unit of the value, or empty.

    Returns
    -------
    argparse.Action
    """
    checked = Bounded(kind, low, high, unit)
    return parser.add_argument(flag, type=checked, default=default,
                               help=f"{help} [range {checked.range_text}]")


def check_outputs(outputs, inputs=()):
    """Refuse output files that are inputs or existing directories (before any work).

    Parameters
    ----------
    outputs : iterable of (str, path-like)
        ``(option, path)`` of each output file.
    inputs : iterable of (str, path-like)
        ``(option, path)`` of each input file.

    Raises
    ------
    eme_cosim.data.atomic.OutputRefused
        Reported by the CLI as one line, exit status 2.
    """
    outputs = list(outputs)
    for label, path in outputs:
        check_file_target(path, label)
    check_distinct(outputs, list(inputs))
