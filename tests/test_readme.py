"""The documentation's commands run as written (issue 13).

README.md and docs/*.md mark every shell block that cannot run as written with a
``<!-- not-run: reason -->`` comment on the line before its fence (a synopsis with ``[...]``
optional arguments, placeholder files, a run of minutes). Here:

- every such marker carries a reason and stands right before a shell block;
- every ``eme-cosim`` command shown anywhere in the documentation (shell blocks and inline
  code) names an existing command and only options that command has;
- every relative link between the pages resolves, anchors included;
- every other shell block (README's five-minute tour; docs/*.md have none today) runs: a
  page's blocks in order, from a fresh folder laid out like the clone's top folder, with the
  venv's ``eme-cosim`` and ``fmpy`` first on PATH; each exits 0 and writes every file it names
  with ``--out``/``--output-file``/``--example`` (slow).
"""

import argparse
import os
import pathlib
import re
import shlex
import subprocess
import sys

import pytest

from eme_cosim.cli import build_parser

ROOT = pathlib.Path(__file__).resolve().parents[1]
PAGES = [ROOT / "README.md"] + sorted((ROOT / "docs").glob("*.md"))
SHELL_LANGS = ("sh", "bash", "shell", "console")
NOT_RUN = re.compile(r"^<!--\s*not-run:(.*?)-->\s*$")


def shell_blocks(path):
    """The shell blocks of a Markdown file.

    Parameters
    ----------
    path : pathlib.Path
        The Markdown file.

    Returns
    -------
    list of tuple
        ``(line, code, reason)`` per block: the fence's 1-based line, the block's text, and the
        not-run reason (``None`` for a block that runs; ``""`` for a marker without a reason).
    """
    lines = path.read_text(encoding="utf-8").split("\n")
    blocks, i = [], 0
    while i < len(lines):
        fence = re.match(r"^```(\w*)\s*$", lines[i])
        if not fence:
            i += 1
            continue
        start = i
        i += 1
        while i < len(lines) and not lines[i].startswith("```"):
            i += 1
        if fence.group(1) in SHELL_LANGS:
            before = lines[start - 1] if start else ""
            marker = NOT_RUN.match(before)
            reason = marker.group(1).strip() if marker else None
            blocks.append((start + 1, "\n".join(lines[start + 1:i]), reason))
        i += 1
    return blocks


def commands(code):
    """The commands of a shell block: continuation lines joined, comments dropped.

    Parameters
    ----------
    code : str
        The block's text.

    Returns
    -------
    list of str
    """
    joined = re.sub(r"\\\n\s*", " ", code)
    out = []
    for line in joined.split("\n"):
        line = re.sub(r"(^|\s)#.*$", "", line).strip()
        if line:
            out.append(line)
    return out


def _subparsers(parser):
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            return action.choices
    return {}


def check_command(parser, text):
    """Problems of one documented ``eme-cosim`` command line (an empty list when it is right).

    Parameters
    ----------
    parser : argparse.ArgumentParser
        The top-level parser of :func:`eme_cosim.cli.build_parser`.
    text : str
        The command line, starting at ``eme-cosim``; ``[...]``, ``(...|...)`` and ``=value``
        synopsis marks are allowed around options.

    Returns
    -------
    list of str
    """
    words = text.replace("[", " ").replace("]", " ").replace("(", " ").replace(")", " ")
    words = words.replace("|", " ").split()[1:]
    current, path = parser, ["eme-cosim"]
    options = set(parser._option_string_actions)
    for word in words:
        choices = _subparsers(current)
        if choices and not word.startswith("-"):
            if re.fullmatch(r"[A-Z]+|\.\.\.|<.*", word):
                return []                  # a placeholder: `eme-cosim COMMAND --help`
            if word not in choices:
                return [f"{' '.join(path)}: no command {word!r}"]
            current = choices[word]
            path.append(word)
            options = set(current._option_string_actions)
            continue
        if word.startswith("--"):
            name = word.split("=", 1)[0].rstrip(",.;:")
            if name not in options and name != "--":
                return [f"{' '.join(path)}: no option {name!r}"]
    if _subparsers(current) and "--help" not in words:
        return [f"{' '.join(path)}: a command is missing"]
    return []


def documented_command_lines():
    """Every ``eme-cosim`` command line in the documentation, with where it is.

    Returns
    -------
    list of tuple
        ``(where, command)`` pairs.
    """
    found = []
    for page in PAGES:
        text = page.read_text(encoding="utf-8")
        for line, code, _ in shell_blocks(page):
            for command in commands(code):
                for part in re.split(r"&&|;|\|(?!\w)", command):
                    part = part.strip()
                    if part.startswith("eme-cosim "):
                        found.append((f"{page.name}:{line}", part))
        for span in re.findall(r"`(eme-cosim [^`]+)`", text):
            found.append((f"{page.name} (inline)", span))
    return found


def test_documentation_shows_commands():
    # the checks below must have something to check
    assert len(documented_command_lines()) > 50
    assert sum(1 for _, _, reason in shell_blocks(ROOT / "README.md") if reason is None) >= 5


def test_every_not_run_block_says_why():
    for page in PAGES:
        lines = page.read_text(encoding="utf-8").split("\n")
        for number, line in enumerate(lines, start=1):
            if line.lstrip().startswith("<!--") and "not-run" in line:
                assert NOT_RUN.match(line), f"{page.name}:{number}: malformed marker {line!r}"
                following = lines[number] if number < len(lines) else ""
                assert re.match(rf"^```({'|'.join(SHELL_LANGS)})\s*$", following), (
                    f"{page.name}:{number}: a not-run marker must stand right before a shell "
                    "block")
        for line, _, reason in shell_blocks(page):
            assert reason is None or len(reason) >= 10, (
                f"{page.name}:{line}: not-run without a reason")


def test_check_command_catches_wrong_commands_and_options():
    parser = build_parser()
    assert check_command(parser, "eme-cosim ncl steady --out g.csv [--wf-levels 10]") == []
    assert check_command(parser, "eme-cosim ncl stedy --out g.csv")
    assert check_command(parser, "eme-cosim ncl steady --outt g.csv")
    assert check_command(parser, "eme-cosim control --out x")          # subcommand missing
    assert check_command(parser, "eme-cosim COMMAND --help") == []
    assert check_command(parser, "eme-cosim ncl COMMAND --outt") == []  # placeholder: not checked
    assert check_command(parser, "eme-cosim validate --fail-on=rmse=0.1 --bandd a") != []


def test_documented_commands_exist():
    parser = build_parser()
    problems = [f"{where}: {problem} in `{command}`"
                for where, command in documented_command_lines()
                for problem in check_command(parser, command)]
    assert not problems, "\n".join(problems)


def _slug(heading):
    """GitHub's anchor of a Markdown heading."""
    text = re.sub(r"[`*_]", "", heading.strip().lower())
    text = re.sub(r"[^\w\- ]", "", text)
    return text.replace(" ", "-")


def test_links_between_pages_resolve():
    problems = []
    for page in PAGES:
        text = page.read_text(encoding="utf-8")
        for target in re.findall(r"\]\(([^)\s]+)\)", text):
            if re.match(r"^[a-z]+:", target):
                continue                              # http:, https:, mailto:
            file_part, _, anchor = target.partition("#")
            linked = (page.parent / file_part).resolve() if file_part else page
            if not linked.exists():
                problems.append(f"{page.name}: {target}: no such file")
                continue
            if anchor and linked.suffix == ".md":
                headings = re.findall(r"^#+ (.*)$", linked.read_text(encoding="utf-8"), re.M)
                if anchor not in {_slug(h) for h in headings}:
                    problems.append(f"{page.name}: {target}: no heading with that anchor")
    assert not problems, "\n".join(problems)


def _clone_like_folder(tmp_path):
    """A working folder laid out like the clone's top folder (its entries linked, not copied).

    Parameters
    ----------
    tmp_path : pathlib.Path
        An empty folder.

    Returns
    -------
    pathlib.Path
    """
    work = tmp_path / "clone"
    work.mkdir()
    tracked = subprocess.run(["git", "ls-files"], cwd=ROOT, capture_output=True, text=True)
    tops = ({name.split("/", 1)[0] for name in tracked.stdout.split()}
            if tracked.returncode == 0 else {"models", "fmu_src", "docs", "benchmarks"})
    for name in sorted(tops):
        if (ROOT / name).exists():
            (work / name).symlink_to(ROOT / name)
    return work


def _written_files(code):
    """The files a shell block says it writes (``--out``, ``--output-file`` and ``--example``)."""
    names = []
    for command in commands(code):
        words = shlex.split(command, comments=True)
        for flag, value in zip(words, words[1:]):
            if flag in ("--out", "--output-file", "--example"):
                names.append(value)
    return names


RUNNABLE = [page for page in PAGES
            if any(reason is None for _, _, reason in shell_blocks(page))]


@pytest.mark.slow
@pytest.mark.parametrize("page", RUNNABLE, ids=[p.name for p in RUNNABLE])
def test_shell_blocks_run_as_written(page, tmp_path):
    """Each page's runnable blocks, in order, in a fresh clone-like folder (README: the tour)."""
    work = _clone_like_folder(tmp_path)
    env = dict(os.environ)
    env["PATH"] = f"{pathlib.Path(sys.executable).parent}{os.pathsep}{env.get('PATH', '')}"
    env["EME_COSIM_CACHE"] = str(tmp_path / "cache")     # the compiled backend's library cache
    env.pop("EME_COSIM_MODELS", None)
    for line, code, reason in shell_blocks(page):
        if reason is not None:
            continue
        result = subprocess.run(["bash", "-euo", "pipefail", "-c", code], cwd=work, env=env,
                                capture_output=True, text=True, timeout=600)
        assert result.returncode == 0, (
            f"{page.name}:{line}: exit {result.returncode}\n{code}\n{result.stderr[-3000:]}")
        for name in _written_files(code):
            written = work / name
            assert written.exists() and not written.is_symlink(), (
                f"{page.name}:{line}: {name} was not written")


def test_readme_has_a_runnable_tour():
    assert ROOT / "README.md" in RUNNABLE


def python_blocks(path):
    """The ``python`` blocks of a Markdown file: ``(line, code)`` pairs.

    Parameters
    ----------
    path : pathlib.Path
        The Markdown file.

    Returns
    -------
    list of tuple
    """
    lines = path.read_text(encoding="utf-8").split("\n")
    blocks, start = [], None
    for number, line in enumerate(lines):
        if start is None and re.match(r"^```python\s*$", line):
            start = number
        elif start is not None and line.startswith("```"):
            blocks.append((start + 1, "\n".join(lines[start + 1:number])))
            start = None
    return blocks


def test_python_examples_parse_and_import_what_exists():
    """The Python examples are not run (they stand for a user's session: ``t``, ``W_f`` are
    the user's arrays), but they are valid Python and every name they import exists."""
    import ast
    import importlib

    checked = 0
    # CONTRACTS.md writes signatures in a pseudo-Python notation (``f(x) -> type``)
    for page in [p for p in PAGES if p.name != "CONTRACTS.md"]:
        for line, code in python_blocks(page):
            tree = ast.parse(code, filename=f"{page.name}:{line}")
            for node in ast.walk(tree):
                if isinstance(node, ast.ImportFrom) and node.module.startswith("eme_cosim"):
                    module = importlib.import_module(node.module)
                    for alias in node.names:
                        assert hasattr(module, alias.name), (
                            f"{page.name}:{line}: {node.module} has no {alias.name}")
                        checked += 1
    assert checked >= 3


def _setup_module():
    """setup.py as a module (its ``setup()`` runs only as ``__main__``)."""
    import importlib.util

    spec = importlib.util.spec_from_file_location("eme_cosim_setup", ROOT / "setup.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _relative_targets(text):
    return [t.split("#", 1)[0] for t in re.findall(r"\]\(([^)\s]+)\)", text)
            if not re.match(r"^[a-z][a-z0-9+.-]*:", t)]


def test_every_readme_link_target_is_in_the_sdist():
    """Each file README.md links to is in the source distribution: MANIFEST.in includes it
    or grafts a folder above it (the links resolve in an unpacked sdist)."""
    included, grafted = set(), set()
    for line in (ROOT / "MANIFEST.in").read_text().splitlines():
        words = line.split()
        if words and words[0] == "include":
            included.update(words[1:])
        elif words and words[0] == "graft":
            grafted.update(words[1:])
    targets = _relative_targets((ROOT / "README.md").read_text(encoding="utf-8"))
    assert targets and any(t.startswith("docs/") for t in targets)
    missing = [t for t in targets
               if t not in included and not any(t.startswith(g + "/") for g in grafted)]
    assert missing == []


def test_the_index_page_description_has_no_relative_link():
    """The wheel's long description (a package index shows it, where a relative link leads
    nowhere) is README.md with every relative link made plain text naming the file."""
    setup = _setup_module()
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    described = setup.long_description(readme)
    assert _relative_targets(described) == []
    assert described.startswith("# eme-cosim\n")          # the title stays first
    assert setup.SOURCE_NOTE in described
    for target in set(_relative_targets(readme)):
        assert f"`{target}`" in described or f"({target})*" in described, target
    # absolute links are kept as they are
    assert setup.long_description("# t\n[x](https://e.org/a.md)") == (
        f"# t\n\n{setup.SOURCE_NOTE}\n[x](https://e.org/a.md)")
    assert setup.long_description("# t\nsee [the demo](docs/demo.md#run) and "
                                  "[docs/cli.md](docs/cli.md)").endswith(
        "see the demo (`docs/demo.md`) and `docs/cli.md`")
