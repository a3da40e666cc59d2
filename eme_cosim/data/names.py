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

#: Longest name built from variable names (``alpha_<x>_norm``, ``k_<x>_<exponents>``,
#: ``norm.<x>.low``) [characters]: such names follow the same grammar with this bound.
MAX_DERIVED_NAME_LENGTH = 4 * MAX_NAME_LENGTH

#: The grammar of a variable name (ASCII letters, digits and underscores, not starting with a
#: digit). ``\Z`` rather than ``$`` so a trailing newline is refused too.
NAME_PATTERN = re.compile(r"[A-Za-z_][A-Za-z0-9_]*\Z")

NAME_RULE = (f"an identifier: ASCII letters, digits and '_', not starting with a digit, "
             f"1-{MAX_NAME_LENGTH} characters")


def name_problem(name, what="name", max_length=MAX_NAME_LENGTH):
    """The problem with *name* as a variable name, or ``None`` when it is valid.

    Parameters
    ----------
    name : object
        The candidate name (anything a file may contain).
    what : str
        How the message refers to it (e.g. ``"states[0]"``, ``"column 3"``).
    max_length : int
        Longest name accepted [characters]: :data:`MAX_NAME_LENGTH` for a variable name,
        :data:`MAX_DERIVED_NAME_LENGTH` for a name built from variable names.

    Returns
    -------
    str or None
        A one-line message naming *what*, the (shortened, escaped) value and the rule.
    """
    if isinstance(name, str) and len(name) <= max_length and NAME_PATTERN.match(name):
        return None
    rule = NAME_RULE if max_length == MAX_NAME_LENGTH else NAME_RULE.replace(
        f"1-{MAX_NAME_LENGTH}", f"1-{max_length}")
    return f"{what} is {shown(name)}; expected {rule}"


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


# ------------------------------------------------------------------ free text and units
#: Longest free text accepted (model name, descriptions) [characters].
MAX_TEXT_LENGTH = 200

TEXT_RULE = (f"printable text (no control, format or bidirectional-override characters), "
             f"at most {MAX_TEXT_LENGTH} characters")

#: The grammar of a unit string (``kg/s``, ``m2``, ``rpm``, ``%``, ``1/s``): ASCII letters,
#: digits and ``% / ^ . _ -``, at most :data:`MAX_UNIT_LENGTH` characters.
MAX_UNIT_LENGTH = 32
UNIT_PATTERN = re.compile(r"[A-Za-z0-9%/^._-]+\Z")

UNIT_RULE = (f"a unit: ASCII letters, digits and '%/^._-', 1-{MAX_UNIT_LENGTH} characters")


def text_problem(text, what="text", max_length=MAX_TEXT_LENGTH):
    """The problem with *text* as a free text (model name, description), or ``None``.

    Free text reaches XML attributes, C comments and C strings (always escaped there), log
    lines and error messages: it must be one printable line. ``str.isprintable`` refuses
    control characters (XML 1.0 cannot carry most of them, even escaped), format characters
    such as the bidirectional overrides U+202A-U+202E and U+2066-U+2069 (which make text
    display in another order than it is), line and paragraph separators, surrogates and
    unassigned code points.

    Parameters
    ----------
    text : object
        The candidate text.
    what : str
        How the message refers to it (e.g. ``"name"``).
    max_length : int
        Longest text accepted [characters].

    Returns
    -------
    str or None
        A one-line message naming *what*, the (shortened, escaped) value and the rule.
    """
    if isinstance(text, str) and len(text) <= max_length and text.isprintable():
        return None
    rule = TEXT_RULE if max_length == MAX_TEXT_LENGTH else TEXT_RULE.replace(
        str(MAX_TEXT_LENGTH), str(max_length))
    return f"{what} is {shown(text)}; expected {rule}"


def unit_problem(unit, what="unit"):
    """The problem with *unit* as a unit string, or ``None`` when it is valid.

    Parameters
    ----------
    unit : object
        The candidate unit.
    what : str
        How the message refers to it (e.g. ``"units.W_f"``).

    Returns
    -------
    str or None
        A one-line message naming *what*, the (shortened, escaped) value and the rule.
    """
    if isinstance(unit, str) and len(unit) <= MAX_UNIT_LENGTH and UNIT_PATTERN.match(unit):
        return None
    return f"{what} is {shown(unit)}; expected {UNIT_RULE}"
