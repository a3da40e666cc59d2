"""Docstrings do not drift from signatures (numpydoc sections).

- Every public function, method and class of the package has a docstring.
- Every one that takes two or more parameters (``self``/``cls`` and ``*args``/``**kwargs``
  aside) has a ``Parameters`` section; a dataclass or named tuple may document its fields
  in an ``Attributes`` section instead (its constructor takes exactly its fields).
- A ``Parameters`` section names exactly the signature's parameters; an ``Attributes``
  section used as a constructor's documentation names at least every field.

Classes whose constructor comes from outside the package (``Exception``, ``argparse``) are
documented there.
"""

import dataclasses
import importlib
import inspect
import pkgutil
import re

import pytest

import eme_cosim as package

MODULES = [importlib.import_module(m.name)
           for m in pkgutil.walk_packages(package.__path__, prefix="eme_cosim.")
           if m.name != "eme_cosim.__main__"]
VARIADIC = (inspect.Parameter.VAR_POSITIONAL, inspect.Parameter.VAR_KEYWORD)


def _section(doc, title):
    """The names a numpydoc section documents, or ``None`` without that section.

    Parameters
    ----------
    doc : str
        A cleaned docstring (:func:`inspect.getdoc`).
    title : str
        ``"Parameters"`` or ``"Attributes"``.

    Returns
    -------
    set of str or None
    """
    match = re.search(rf"(?:^|\n){title}\n\s*-+\n(.*?)(\n\s*\n\s*[A-Z][a-z]+\n\s*-+\n|\Z)",
                      doc, re.S)
    if not match:
        return None
    names = set()
    for line in match.group(1).splitlines():
        head = re.match(r"^(\*{0,2}[A-Za-z_][\w, *]*?)(\s*:|$)", line)  # names at column 0
        if head and head.group(1).strip():
            names.update(n.strip().lstrip("*") for n in head.group(1).split(","))
    return names


def _own_constructor(cls):
    """Whether the package defines *cls*'s constructor (not Exception, tuple or argparse)."""
    for klass in cls.__mro__:
        if klass is object:
            return False
        if "__init__" in vars(klass) or "__new__" in vars(klass):
            return klass.__module__.startswith("eme_cosim") or klass.__module__ == cls.__module__
    return False


def _is_record(cls):
    """A dataclass or named tuple: its constructor takes exactly its fields."""
    return dataclasses.is_dataclass(cls) or (issubclass(cls, tuple) and hasattr(cls, "_fields"))


def _public_callables():
    for module in MODULES:
        for name, obj in vars(module).items():
            if name.startswith("_") or getattr(obj, "__module__", None) != module.__name__:
                continue
            if inspect.isfunction(obj):
                yield f"{module.__name__}.{name}", obj
            elif inspect.isclass(obj):
                yield f"{module.__name__}.{name}", obj
                for meth_name, meth in vars(obj).items():
                    if inspect.isfunction(meth) and not meth_name.startswith("_"):
                        yield f"{module.__name__}.{name}.{meth_name}", meth


def _parameters(obj):
    """The parameters a docstring must name (``self``/``cls`` dropped)."""
    if inspect.isclass(obj):
        if not _own_constructor(obj):
            return []
        params = inspect.signature(obj).parameters.values()
    else:
        params = inspect.signature(obj).parameters.values()
    return [p for p in params if p.name not in ("self", "cls")]


CALLABLES = list(_public_callables())


@pytest.mark.parametrize("qualname, obj", CALLABLES, ids=[q for q, _ in CALLABLES])
def test_parameters_section_matches_signature(qualname, obj):
    doc = inspect.getdoc(obj) or ""
    assert doc, f"{qualname} has no docstring"
    params = _parameters(obj)
    names = {p.name for p in params}
    required = len([p for p in params if p.kind not in VARIADIC]) >= 2
    documented = _section(doc, "Parameters")
    if documented is None and inspect.isclass(obj) and _is_record(obj):
        fields = _section(doc, "Attributes")
        if fields is not None:
            assert names <= fields, f"{qualname}: Attributes lacks fields {names - fields}"
            return
    if documented is None:
        assert not required, (
            f"{qualname} takes {sorted(names)} but has no numpydoc 'Parameters' section")
        return
    assert documented <= names, f"{qualname}: documents {documented - names}"
    assert names <= documented, f"{qualname}: undocumented {names - documented}"


def test_the_rule_catches_a_missing_section():
    def two(a, b):
        """Add."""

    def documented(a, b):
        """Add.

        Parameters
        ----------
        a, b : float
            Terms.
        """

    def star(a, *args, **kwargs):
        """Forward.

        Parameters
        ----------
        a : int
        *args, **kwargs
            Passed on.
        """

    with pytest.raises(AssertionError, match="no numpydoc 'Parameters' section"):
        test_parameters_section_matches_signature("two", two)
    test_parameters_section_matches_signature("documented", documented)
    test_parameters_section_matches_signature("star", star)

    @dataclasses.dataclass
    class Record:
        """A record.

        Attributes
        ----------
        x, y : float
            Coordinates.
        """
        x: float
        y: float

    test_parameters_section_matches_signature("Record", Record)

    @dataclasses.dataclass
    class Bare:
        """A record without field documentation."""
        x: float
        y: float

    with pytest.raises(AssertionError, match="Parameters"):
        test_parameters_section_matches_signature("Bare", Bare)
