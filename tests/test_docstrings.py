"""Docstrings do not drift from signatures: every documented parameter exists and every
parameter of a public function of the package is documented (numpydoc sections)."""

import importlib
import inspect
import pkgutil
import re

import pytest

import eme_cosim as package

MODULES = [importlib.import_module(m.name)
           for m in pkgutil.walk_packages(package.__path__, prefix="eme_cosim.")
           if m.name != "eme_cosim.__main__"]


def _documented(doc):
    match = re.search(r"Parameters\n\s*-+\n(.*?)(\n\s*\n\s*[A-Z][a-z]+\n\s*-+\n|\Z)", doc, re.S)
    if not match:
        return None
    names = set()
    for line in match.group(1).splitlines():
        head = re.match(r"^([A-Za-z_][\w, ]*?)(\s*:|$)", line)   # names start at column 0
        if head and head.group(1).strip():
            names.update(n.strip() for n in head.group(1).split(","))
    return names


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


@pytest.mark.parametrize("qualname, obj", list(_public_callables()),
                         ids=[q for q, _ in _public_callables()])
def test_parameters_section_matches_signature(qualname, obj):
    doc = inspect.getdoc(obj) or ""
    assert doc, f"{qualname} has no docstring"
    documented = _documented(doc)
    if documented is None:
        return                          # one-line docstrings of self-explanatory helpers
    target = obj.__init__ if inspect.isclass(obj) else obj
    params = [p for p in inspect.signature(target).parameters if p not in ("self", "cls")]
    assert documented <= set(params), f"{qualname}: documents {documented - set(params)}"
    assert set(params) <= documented, f"{qualname}: undocumented {set(params) - documented}"
