"""The import graph between eme_cosim's subpackages follows docs/CONTRACTS.md.

Every module of the package is parsed with :mod:`ast` (not imported); every intra-package
import, absolute or relative, at module level or inside a function, is mapped to the
subpackage (or top-level module: ``errors``, ``progress``, ``testing``, ``__main__``) it
names. The allowed edges are read from the "may import" column of the layout table in
docs/CONTRACTS.md (the one copy of the rule): the backtick-quoted names in that cell, or
``anything``. The test fails on an import the table does not allow, on a subpackage the
table does not list, and on any cycle between subpackages (also within the table itself).
Imports by string (``importlib.import_module``) are not seen; the CLI's command registry is
the only one and it imports its own modules.
"""

import ast
import functools
import pathlib
import re

import pytest

REPO_ROOT = pathlib.Path(__file__).resolve().parents[1]
PACKAGE = REPO_ROOT / "eme_cosim"
CONTRACTS = REPO_ROOT / "docs" / "CONTRACTS.md"

#: The heading of the layout table in CONTRACTS.md.
LAYOUT_HEADING = "## Package layout"
#: The "may import" cell's word for "every other subpackage".
ANYTHING = "anything"


def module_imports(path, package_dir):
    """Intra-package imports of one module, as (line, target unit) pairs.

    Parameters
    ----------
    path : pathlib.Path
        The module file.
    package_dir : pathlib.Path
        The package's folder (its name is the package's import name).

    Returns
    -------
    list of tuple
        ``(line number, unit)`` for every import of the package's own modules.
    """
    package = package_dir.name
    # the package a relative import of this module starts from (a module's or __init__'s
    # folder, as dotted parts below the package)
    here = list(path.relative_to(package_dir).parts[:-1])
    found = []
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"), filename=str(path))):
        if isinstance(node, ast.Import):
            found.extend((node.lineno, alias.name.split(".")[1]) for alias in node.names
                         if alias.name.startswith(package + "."))
            continue
        if not isinstance(node, ast.ImportFrom):
            continue
        module = node.module.split(".") if node.module else []
        if node.level:
            if node.level - 1 > len(here):
                raise AssertionError(f"{path}:{node.lineno}: relative import above the package")
            base = here[:len(here) - (node.level - 1)] + module
        elif module and module[0] == package:
            base = module[1:]
        else:
            continue
        if base:
            found.append((node.lineno, base[0]))
        else:    # from eme_cosim import x / from .. import x: each submodule named is a
            # unit (other names, such as __version__, are the import-free __init__'s)
            found.extend((node.lineno, alias.name) for alias in node.names
                         if (package_dir / alias.name).is_dir()
                         or (package_dir / f"{alias.name}.py").is_file())
    return found


def import_graph(package_dir):
    """Edges between the package's units.

    Parameters
    ----------
    package_dir : pathlib.Path
        The package's folder.

    Returns
    -------
    dict
        ``{(source unit, target unit): [where, ...]}`` with ``where`` as ``"file:line"``;
        imports inside one unit are left out.
    """
    edges = {}
    for path in sorted(package_dir.rglob("*.py")):
        rel = path.relative_to(package_dir)
        source = rel.with_suffix("").parts[0]
        if source == "__init__":
            source = None     # the package's own __init__ (kept import-free)
        for line, target in module_imports(path, package_dir):
            if target is None or target == source or target == "__init__":
                continue
            edges.setdefault((source, target), []).append(f"{rel}:{line}")
    return edges


def documented_layers(text):
    """The allowed imports from CONTRACTS.md's layout table.

    Parameters
    ----------
    text : str
        The markdown.

    Returns
    -------
    dict
        ``{unit: set of units it may import, or None for anything}``.
    """
    start = text.index(LAYOUT_HEADING)
    allowed = {}
    for line in text[start:].splitlines()[1:]:
        if line.startswith("## "):
            break
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if len(cells) < 3:
            continue
        match = re.fullmatch(r"`eme_cosim/([A-Za-z_][A-Za-z0-9_]*)(?:/|\.py)`", cells[0])
        if not match:
            continue
        unit = match.group(1)
        assert unit not in allowed, f"CONTRACTS.md lists {unit} twice"
        may = cells[-1]
        if may.split(" ")[0].strip(",;") == ANYTHING:
            allowed[unit] = None
        else:
            allowed[unit] = {name.split(".")[0] for name in re.findall(r"`([^`]+)`", may)}
    assert allowed, f"no layout table under {LAYOUT_HEADING!r}"
    return allowed


def layer_problems(edges, allowed):
    """Imports the table does not allow, and units it does not list.

    Parameters
    ----------
    edges : dict
        From :func:`import_graph`.
    allowed : dict
        From :func:`documented_layers`.

    Returns
    -------
    list of str
        One message per offending edge, naming its places.
    """
    problems = []
    units = set(allowed)
    for unit, may in allowed.items():
        for name in sorted((may or set()) - units):
            problems.append(f"CONTRACTS.md: {unit} may import {name!r}, which is not a listed "
                            f"subpackage")
    for (source, target), where in sorted(edges.items(), key=lambda e: str(e[0])):
        if source not in allowed:
            problems.append(f"{source} is not in CONTRACTS.md's layout table ({where[0]})")
        elif allowed[source] is not None and target not in allowed[source]:
            problems.append(f"{source} imports {target} ({', '.join(where)}); CONTRACTS.md "
                            f"allows {', '.join(sorted(allowed[source])) or 'nothing'}")
    return problems


def find_cycle(graph):
    """One cycle of a directed graph, or ``None``.

    Parameters
    ----------
    graph : dict
        ``{node: iterable of successors}``.

    Returns
    -------
    list or None
        ``[a, b, ..., a]``.
    """
    state, stack = {}, []

    def visit(node):
        state[node] = "open"
        stack.append(node)
        for nxt in sorted(graph.get(node, ())):
            if state.get(nxt) == "open":
                return stack[stack.index(nxt):] + [nxt]
            if nxt not in state:
                cycle = visit(nxt)
                if cycle:
                    return cycle
        stack.pop()
        state[node] = "done"
        return None

    for node in sorted(graph):
        if node not in state:
            cycle = visit(node)
            if cycle:
                return cycle
    return None


def successors(edges):
    """``{source: {targets}}`` of :func:`import_graph`'s edges.

    Parameters
    ----------
    edges : dict
        From :func:`import_graph`.

    Returns
    -------
    dict
    """
    graph = {}
    for source, target in edges:
        graph.setdefault(source, set()).add(target)
    return graph


# ------------------------------------------------------------------------------ the package
@functools.lru_cache(maxsize=None)
def package_graph():
    """:func:`import_graph` of eme_cosim (parsed once per session)."""
    return import_graph(PACKAGE)


def test_the_package_follows_the_documented_layers():
    problems = layer_problems(package_graph(), documented_layers(CONTRACTS.read_text()))
    assert not problems, "\n".join(problems)


def test_no_cycle_between_subpackages():
    edges = package_graph()
    cycle = find_cycle(successors(edges))
    assert cycle is None, " -> ".join(cycle) + "; " + "; ".join(
        f"{a}->{b}: {edges[(a, b)][0]}" for a, b in zip(cycle, cycle[1:]))


def test_the_documented_table_has_no_cycle():
    """The table itself is an order: "anything" means every part that does not import the
    unit back."""
    allowed = documented_layers(CONTRACTS.read_text())
    graph = {}
    for unit, may in allowed.items():
        if may is None:
            may = {u for u, m in allowed.items() if u != unit and not (m is None or unit in m)}
        graph[unit] = may
    assert find_cycle(graph) is None, find_cycle(graph)


def test_eme_imports_nothing_from_fmu_or_above():
    """Issue 13: the simulation backend choice lives above eme (no eme -> fmu edge)."""
    targets = {t for (s, t) in package_graph() if s == "eme"}
    assert targets <= {"errors", "data"}, targets


# ------------------------------------------------------------------------------ the checker
TABLE = """# contracts
## Package layout (one concept per module)
| folder | concept | may import |
|---|---|---|
| `eme_cosim/errors.py` | exceptions | stdlib |
| `eme_cosim/data/` | tables | numpy, `errors` |
| `eme_cosim/eme/` | model | numpy; `errors`, `data.table` |
| `eme_cosim/fmu/` | FMUs | `eme`, `data`, `errors` |
| `eme_cosim/cli/` | commands | anything |
| `fmu_src/` | slaves | vendored copies only |

## Next section
| `eme_cosim/ignored/` | not the layout table | `fmu` |
"""


def _tree(root, files):
    package = root / "eme_cosim"
    for rel, text in files.items():
        path = package / rel
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text)
    return package


def test_the_table_is_parsed():
    assert documented_layers(TABLE) == {"errors": set(), "data": {"errors"},
                                        "eme": {"errors", "data"},
                                        "fmu": {"eme", "data", "errors"}, "cli": None}


CLEAN = {"__init__.py": "", "errors.py": "class E(Exception):\n    pass\n",
         "data/__init__.py": "", "data/table.py": "from ..errors import E\n",
         "eme/__init__.py": "from . import model\n",
         "eme/model.py": "import numpy\nfrom ..data.table import x\nfrom .. import errors\n",
         "fmu/__init__.py": "", "fmu/sim.py": "from eme_cosim.eme.model import M\n",
         "cli/__init__.py": "", "cli/main.py": "import eme_cosim.fmu.sim\nfrom ..eme import m\n"}


def test_a_clean_tree_passes_and_edges_are_found(tmp_path):
    edges = import_graph(_tree(tmp_path, CLEAN))
    assert set(edges) == {("data", "errors"), ("eme", "data"), ("eme", "errors"),
                          ("fmu", "eme"), ("cli", "fmu"), ("cli", "eme")}
    assert edges[("eme", "data")] == ["eme/model.py:2"]
    assert layer_problems(edges, documented_layers(TABLE)) == []
    assert find_cycle(successors(edges)) is None


@pytest.mark.parametrize("upward", [
    "from ..fmu import sim\n",                      # relative, module level
    "from ..fmu.sim import simulate\n",
    "import eme_cosim.fmu.sim\n",                   # absolute
    "from eme_cosim import fmu, __version__\n",
    "def lazy():\n    from ..fmu import sim\n",     # inside a function
    "class K:\n    def f(self):\n        import eme_cosim.cli.main\n",
])
def test_an_injected_upward_import_fails(tmp_path, upward):
    files = dict(CLEAN, **{"eme/model.py": CLEAN["eme/model.py"] + upward})
    edges = import_graph(_tree(tmp_path, files))
    problems = layer_problems(edges, documented_layers(TABLE))
    assert len(problems) == 1 and problems[0].startswith("eme imports "), problems
    last = len(files["eme/model.py"].splitlines())
    assert f"eme/model.py:{last}" in problems[0], problems
    cycle = find_cycle(successors(edges))
    assert cycle is not None and cycle[0] == cycle[-1] and "eme" in cycle


def test_an_unlisted_subpackage_and_an_unknown_name_fail(tmp_path):
    files = dict(CLEAN, **{"extra/__init__.py": "from ..data import table\n"})
    problems = layer_problems(import_graph(_tree(tmp_path, files)), documented_layers(TABLE))
    assert problems == ["extra is not in CONTRACTS.md's layout table (extra/__init__.py:1)"]
    bad_table = TABLE.replace("`errors`, `data.table`", "`errors`, `dta`")
    problems = layer_problems({}, documented_layers(bad_table))
    assert problems == ["CONTRACTS.md: eme may import 'dta', which is not a listed subpackage"]


def test_a_cycle_is_found():
    assert find_cycle({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == ["a", "b", "c", "a"]
    assert find_cycle({"a": {"b"}, "b": set(), "c": {"a", "b"}}) is None
