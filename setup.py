"""Build hook: the repository's top-level ``models/`` and ``fmu_src/`` go into the package.

The repository keeps the engine data (``models/``: engine definition, maps with their
provenance, presets, identified models) and the FMU sources (``fmu_src/``: slave scripts,
runtime, C templates) as top-level folders. A wheel carries them as
``eme_cosim/_bundled/models`` and ``eme_cosim/_bundled/fmu_src``, where
``eme_cosim.data.locations`` finds them with ``importlib.resources``. An editable install reads
the folders in place (``locations`` falls back to the checkout layout), so nothing is copied
then. The long description (the index page) is README.md with its relative links made plain
text (:func:`long_description`). Everything else is declared in pyproject.toml.
"""

import pathlib
import re

from setuptools import setup
from setuptools.command.build_py import build_py

ROOT = pathlib.Path(__file__).resolve().parent
#: Folder inside the package; eme_cosim/data/locations.py BUNDLED_FOLDER names the same one.
BUNDLED = pathlib.Path("eme_cosim", "_bundled")
#: Top-level folder -> file suffixes left out. Every other file ships. The generator scripts
#: in models/ (extract_pycycle_maps.py, generate_*.py) need the repository and the dev tools.
RESOURCES = {
    "models": (".py", ".pyc"),
    "fmu_src": (".pyc",),
}


def resource_files():
    """``(path inside the wheel, source path)`` of every bundled file, sorted."""
    found = []
    for folder, left_out in RESOURCES.items():
        base = ROOT / folder
        if not base.is_dir():
            raise SystemExit(f"{base} is missing: the wheel must carry the {folder}/ folder")
        for path in base.rglob("*"):
            if (path.is_file() and "__pycache__" not in path.parts
                    and path.suffix not in left_out):
                found.append((str(BUNDLED / folder / path.relative_to(base)), path))
    return sorted(found)


#: A Markdown link or image whose target is relative (no scheme such as https:).
RELATIVE_LINK = re.compile(r"(!?)\[([^\]]*)\]\((?![a-z][a-z0-9+.-]*:)([^)\s]+)\)")
#: Said under the title of the long description, where the links' pages are.
SOURCE_NOTE = ("*The `docs/` pages named here are in the source distribution "
               "(`eme_cosim-<version>.tar.gz`) and the repository.*")


def long_description(readme):
    """*readme* (README.md's text) as the package's long description.

    The README links to ``docs/*.md`` pages relatively: that resolves in the repository and
    in the sdist (MANIFEST.in grafts ``docs/``), but not on a package index's page of the
    wheel, where each link would lead nowhere. Here a relative link becomes its text with the
    file named in code (``[docs/cli.md](docs/cli.md#x)`` -> ```docs/cli.md```, ``[the
    tour](docs/demo.md)`` -> ``the tour (`docs/demo.md`)``), a relative image its alt text,
    and a note under the title says where the pages are; absolute links stay.

    Parameters
    ----------
    readme : str
        The README's Markdown.

    Returns
    -------
    str
    """
    def plain(match):
        image, text, target = match.groups()
        path = target.split("#", 1)[0]
        if image:
            return f"*{text} ({path})*"
        return f"`{path}`" if text.strip("`") == path else f"{text} (`{path}`)"

    text = RELATIVE_LINK.sub(plain, readme)
    title, _, rest = text.partition("\n")
    return f"{title}\n\n{SOURCE_NOTE}\n{rest}"


class build_py_with_resources(build_py):
    """``build_py`` that also copies :data:`RESOURCES` below ``eme_cosim/_bundled``."""

    def run(self):
        super().run()
        if getattr(self, "editable_mode", False):
            return
        for target, source in resource_files():
            dest = pathlib.Path(self.build_lib, target)
            self.mkpath(str(dest.parent))
            self.copy_file(str(source), str(dest), preserve_mode=False)

    def get_outputs(self, include_bytecode=True):
        outputs = super().get_outputs(include_bytecode)
        if getattr(self, "editable_mode", False):
            return outputs
        return outputs + [str(pathlib.Path(self.build_lib, t)) for t, _ in resource_files()]


if __name__ == "__main__":   # setuptools runs this file as __main__; tests import it
    setup(cmdclass={"build_py": build_py_with_resources},
          long_description=long_description((ROOT / "README.md").read_text(encoding="utf-8")),
          long_description_content_type="text/markdown")
