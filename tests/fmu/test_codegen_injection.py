"""A model file must never run code: the native C generator and the name grammar (issue 15).

The attack: rename a variable of a committed model file, consistently in every field, to a
string that closes a C comment of the generated source and defines an
``__attribute__((constructor))`` function creating a marker file. Loading the compiled
library (``eme-cosim simulate`` with the compiled backend, ``export --native``, or any
importer of the FMU) would run it.

Two defences, each tested on its own:

- the name grammar (:mod:`eme_cosim.data.names`) refuses such a model file at load, in the
  FMU interface builder and in the CLI (exit 2, one line);
- the generator emits user text into C only through ``_comment`` / ``c_string`` /
  ``_coefficient_identifier``; with the name checks bypassed (monkeypatched), a model whose
  every text field is hostile still gives C source in which no field appears raw, which
  compiles under ``-Werror`` and runs nothing when loaded.
"""

import json
import pathlib
import re
import shutil
import subprocess
import sys

import pytest

from eme_cosim.data import names as names_module
from eme_cosim.eme import polynomial
from eme_cosim.eme import structure as structure_module
from eme_cosim.eme.model import EMEModel
from eme_cosim.eme.model_file import model_from_dict
from eme_cosim.eme.structure import Structure
from eme_cosim.errors import FMUBuildError, ModelFileError
from eme_cosim.fmu import interface as interface_module
from eme_cosim.fmu import native_codegen
from eme_cosim.fmu.interface import model_interface

HERE = pathlib.Path(__file__).resolve().parent
REPO_ROOT = HERE.parents[1]
MODEL_FILE = REPO_ROOT / "models" / "identified" / "ncl_nhc_an.json"
#: Marker file the payload creates (relative: the library is loaded in tmp_path).
MARKER = "pwned"
GUID = "{00000000-0000-0000-0000-000000000015}"


def payload(marker):
    """A name that, pasted raw into a C comment, defines a constructor creating *marker*.

    It replaces the state ``n_HC`` of ``ncl_nhc_an`` (a scheduling state), which the
    unpatched generator pasted raw into four places: the ALPHA_POS initialiser, the
    G_COEFFICIENT row label, the ``#define N_UNKNOWN`` comment and the UNKNOWN_ALPHA
    initialiser. ``__COUNTER__`` tells the occurrences apart: the first completes and
    closes ALPHA_POS, defines the constructor and opens a dummy array, the next two expand
    to nothing and the fourth closes UNKNOWN_ALPHA; the trailing ``//`` swallows the rest of each line. No
    ``/*`` inside, so the places that did escape (``*/`` -> ``* /``) still compile under
    ``-Wall -Werror``.
    """
    return ("n_HC */\n#if __COUNTER__==0\n,3};__attribute__((constructor))static void "
            f'p(void){{int creat();creat("{marker}",384);}}const int q[]={{0\n'
            "#elif __COUNTER__==6\n};\n#endif\n//")


def renamed(data, old, new):
    """*data* (a parsed model file) with variable *old* renamed to *new* everywhere."""
    data = json.loads(json.dumps(data))
    for field in ("states", "inputs", "outputs", "alpha"):
        data[field] = [new if v == old else v for v in data[field]]
    for field in ("units", "domain"):
        data[field] = {new if k == old else k: v for k, v in data[field].items()}
    if data.get("scaling"):
        data["scaling"] = {new if k == old else k: v for k, v in data["scaling"].items()}
    em = data["em_coefficients"]
    if old in em:
        order = data["em_order"]
        m = len(data["inputs"])
        table = em.pop(old)
        mapping = dict(zip(polynomial.coefficient_names(old, m, order),
                           polynomial.coefficient_names(new, m, order)))
        em[new] = {mapping[k]: v for k, v in table.items()}
    return data


def _no_name_check(*_args, **_kwargs):
    return None


@pytest.fixture
def bypass_names(monkeypatch):
    """Switch the name grammar off where it is enforced, to test the generator alone."""
    monkeypatch.setattr(structure_module, "name_problem", _no_name_check)
    if hasattr(interface_module, "name_problem"):
        monkeypatch.setattr(interface_module, "name_problem", _no_name_check)
    if hasattr(interface_module, "text_problem"):
        monkeypatch.setattr(interface_module, "text_problem", _no_name_check)


def _compile_and_load(source, tmp_path):
    """Compile *source* as the native FMU's eme_model.c with the FMU's flags, then load the
    shared library in a child process (where a constructor would run)."""
    from eme_cosim.fmu.native_build import compile_binary, fmi_header_dir, FMI_HEADERS
    sources = tmp_path / "sources"
    sources.mkdir()
    (sources / "eme_model.c").write_text(source)
    shutil.copyfile(native_codegen.NATIVE_SOURCE_DIR / "fmi2_cosim.c", sources / "fmi2_cosim.c")
    for name in native_codegen.HEADER_FILES:
        shutil.copyfile(native_codegen.NATIVE_SOURCE_DIR / name, sources / name)
    for name in FMI_HEADERS:
        shutil.copyfile(fmi_header_dir() / name, sources / name)
    library = tmp_path / "eme_model.so"
    compile_binary(sources, library)
    proc = subprocess.run([sys.executable, "-c", "import ctypes, sys; ctypes.CDLL(sys.argv[1])",
                           str(library)], capture_output=True, text=True, timeout=60,
                          cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    return library


def _model(data):
    return model_from_dict(data, source="hostile")


# ----------------------------------------------------------------------- the attack
def test_injected_constructor_does_not_run(bypass_names, tmp_path):
    """With the name checks off, the payload compiles under -Werror but stays inert."""
    marker = tmp_path / MARKER
    data = renamed(json.loads(MODEL_FILE.read_text()), "n_HC", payload(MARKER))
    model = EMEModel(states=data["states"], inputs=data["inputs"], outputs=data["outputs"],
                     alpha=data["alpha"], em_order=data["em_order"],
                     em_coefficients=data["em_coefficients"],
                     dynamic_coefficients=data["dynamic_coefficients"], domain=data["domain"],
                     units=data["units"], scaling=None, name="hostile")
    source = native_codegen.generate_model_source(model, model_interface(model, "EME_hostile"),
                                                  GUID)
    _compile_and_load(source, tmp_path)
    assert not marker.exists(), "the model file ran code when its FMU library was loaded"
