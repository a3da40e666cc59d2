"""The one grammar of variable names (states, inputs, outputs, alpha, CSV columns).

Variable names travel into generated C source, FMI modelDescription XML, CSV headers, HTML
reports and file names. They are identifiers, so nothing a model file or a CSV header says
can reach those places as anything but a plain word: ``[A-Za-z_][A-Za-z0-9_]*``, at most
:data:`MAX_NAME_LENGTH` characters. Every name of the paper (``W_f``, ``A_n``, ``n_HC``,
``n_LC``, ``EPR``, ``T_t4``) fits. The model-file validator, the CSV readers and the FMU
interface builder all check names here; generated code still escapes every text it emits
(defence in depth), but never relies on that alone.

This module imports nothing but the standard library: it is vendored into FMU resources.
"""

import re

#: Longest variable name accepted [characters]. FMI allows longer names, but derived names
#: (``alpha_<x>_norm``, ``norm.<x>.low``, ``k_<x>_<ij>``) and C identifiers must stay readable.
MAX_NAME_LENGTH = 64

#: The grammar of a variable name (ASCII letters, digits and underscores, not starting with a
#: digit). ``\Z`` rather than ``$`` so a trailing newline is refused too.
NAME_PATTERN = re.compile(r"[A-Za-z_][A-Za-z0-9_]*\Z")

NAME_RULE = (f"an identifier: ASCII letters, digits and '_', not starting with a digit, "
             f"1-{MAX_NAME_LENGTH} characters")


def name_problem(name, what="name"):
    """The problem with *name* as a variable name, or ``None`` when it is valid.

    Parameters
    ----------
    name : object
        The candidate name (anything a file may contain).
    what : str
        How the message refers to it (e.g. ``"states[0]"``, ``"column 3"``).

    Returns
    -------
    str or None
        A one-line message naming *what*, the (shortened, escaped) value and the rule.
    """
    if isinstance(name, str) and len(name) <= MAX_NAME_LENGTH and NAME_PATTERN.match(name):
        return None
    return f"{what} is {shown(name)}; expected {NAME_RULE}"


def check_name(name, what="name", error=ValueError):
    """Return *name* if it is a valid variable name, else raise *error*.

    Parameters
    ----------
    name : object
        The candidate name.
    what : str
        How the message refers to it.
    error : type
        Exception class raised with the message (e.g. ``InputDataError``).

    Returns
    -------
    str
        *name*, unchanged.
    """
    problem = name_problem(name, what)
    if problem is not None:
        raise error(problem)
    return name


def shown(value, limit=40):
    """A short, printable, single-line representation of *value* for an error message.

    Parameters
    ----------
    value : object
        Anything (a hostile name may hold control characters or megabytes of text).
    limit : int
        Characters of the representation kept before it is cut with ``...``.

    Returns
    -------
    str
        ``ascii(value)`` (escapes every non-ASCII and control character), at most *limit*
        characters plus a note of the full length when cut.
    """
    text = ascii(value)
    if len(text) <= limit:
        return text
    size = f" ({len(value)} characters)" if isinstance(value, str) else ""
    return f"{text[:limit]}...{size}"
