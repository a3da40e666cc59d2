"""Command-line interface: ``eme-cosim <command> ...``.

Each command family lives in its own module of this package and contributes its parsers
through ``register(subparsers)``; handlers import their heavy dependencies lazily so that
``eme-cosim --help`` stays fast. Deliberate errors (:class:`eme_cosim.errors.EmeCosimError`,
file-system errors) become one line on stderr and exit status 2; ``--debug`` re-raises them
with the traceback.
"""

import argparse
import importlib
import logging
import sys
import warnings

from .. import __version__, interrupts
from ..data.atomic import OutputRefused
from ..errors import EmeCosimError
from .arguments import EXIT_INTERRUPTED, OneLineParser, one_line

#: Modules of this package that register subcommands, in the order ``--help`` lists them.
COMMAND_MODULES = ("ncl", "paths", "eme", "export", "validate", "batch", "demo", "control",
                   "envelope")

EXIT_USAGE = 2


def build_parser():
    """Build the top-level argument parser with every registered subcommand.

    Returns
    -------
    argparse.ArgumentParser
    """
    # subparsers inherit the class: every usage error of every command is one line
    parser = OneLineParser(
        prog="eme-cosim",
        description="Control-oriented EME modelling of a MIMO turbofan, with FMI 2.0 "
        "co-simulation FMUs and an fmpy validation harness.",
    )
    parser.add_argument("--version", action="version", version=f"eme-cosim {__version__}")
    parser.add_argument("--debug", action="store_true",
                        help="show tracebacks and debug logging")
    subparsers = parser.add_subparsers(dest="command", metavar="COMMAND")
    subparsers.required = True
    for name in COMMAND_MODULES:
        module = importlib.import_module(f"{__name__}.{name}")
        module.register(subparsers)
    return parser


def main(argv=None):
    """Run the CLI.

    Parameters
    ----------
    argv : list of str, optional
        Arguments without the program name; ``sys.argv[1:]`` when omitted.

    Returns
    -------
    int
        Process exit status: 0 on success, 2 on a usage or data error, 130 after Ctrl-C.
    """
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:  # usage error (one line already printed), --help, --version
        return EXIT_USAGE if exc.code not in (0, None) else 0
    logging.basicConfig(
        level=logging.DEBUG if args.debug else logging.WARNING,
        format="eme-cosim: %(levelname)s: %(message)s",
    )
    # third-party debug chatter (font matching, PIL) would drown our own --debug output
    for noisy in ("matplotlib", "PIL"):
        logging.getLogger(noisy).setLevel(logging.WARNING)
    try:
        # Ctrl-C inside an FMU's callback is kept and raised after the FMI call (interrupts)
        with warnings.catch_warnings(), interrupts.recorded():
            if not args.debug:
                # numpy's floating-point warnings ("overflow encountered in matmul") would print
                # next to the one error line; the checks on every result report the problem
                warnings.filterwarnings("ignore", message=r".* encountered in ",
                                        category=RuntimeWarning)
            status = args.handler(args)
    except KeyboardInterrupt:
        if args.debug:
            raise
        print("eme-cosim: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED
    except (EmeCosimError, OutputRefused, OSError) as exc:
        if args.debug:
            raise
        text = _one_line(exc)
        option = _option_of(parser, args, exc.filename) if isinstance(exc, OSError) else None
        print(f"eme-cosim: error: {text if option is None else option + ': ' + text}",
              file=sys.stderr)
        return EXIT_USAGE
    return 0 if status is None else int(status)


def console_main():
    """Entry point of the ``eme-cosim`` command and ``python -m eme_cosim``: :func:`main`,
    then :func:`eme_cosim.cosim.runner.exit_process` (a safe exit after pythonfmu FMUs)."""
    from ..cosim.runner import exit_process

    exit_process(main())


def _option_of(parser, args, filename):
    """The option of the command that was run whose value is *filename* (``--corrected``,
    or a positional's metavar), or None: a file-system error then names the option the
    file came from, not only the path.

    Parameters
    ----------
    parser : argparse.ArgumentParser
        The top-level parser (:func:`build_parser`).
    args : argparse.Namespace
        The parsed arguments.
    filename : str or path-like or None
        The error's file.
    """
    if filename is None:
        return None
    target = str(filename)

    def actions(p):
        for action in p._actions:
            if isinstance(action, argparse._SubParsersAction):
                chosen = action.choices.get(getattr(args, action.dest, None))
                if chosen is not None:
                    yield from actions(chosen)
            else:
                yield action

    try:
        for action in actions(parser):
            value = getattr(args, action.dest, None)
            values = value if isinstance(value, (list, tuple)) else [value]
            if any(v is not None and not isinstance(v, bool) and str(v) == target
                   for v in values):
                return action.option_strings[-1] if action.option_strings else (
                    action.metavar or action.dest.upper())
    except AttributeError:      # argparse's internals (_actions) changed: the path alone
        return None
    return None


def _one_line(exc):
    """*exc* as one printable line (:func:`.arguments.one_line`)."""
    text = str(exc) or type(exc).__name__
    if isinstance(exc, OSError) and exc.filename and str(exc.filename) not in text:
        text = f"{text}: {exc.filename}"
    return one_line(text)
