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
    to nothing and the fourth closes UNKNOWN_ALPHA; the trailing ``//`` swallows the rest
    of each line. No ``/*`` inside, so the places that did escape (``*/`` -> ``* /``)
    still compile under ``-Wall -Werror``.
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
    monkeypatch.setattr(interface_module, "name_problem", _no_name_check)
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


def _payload_source():
    """C source of ncl_nhc_an with n_HC renamed to :func:`payload` (checks bypassed)."""
    data = renamed(json.loads(MODEL_FILE.read_text()), "n_HC", payload(MARKER))
    model = EMEModel(states=data["states"], inputs=data["inputs"], outputs=data["outputs"],
                     alpha=data["alpha"], em_order=data["em_order"],
                     em_coefficients=data["em_coefficients"],
                     dynamic_coefficients=data["dynamic_coefficients"], domain=data["domain"],
                     units=data["units"], scaling=None, name="hostile")
    return native_codegen.generate_model_source(model, model_interface(model, "EME_hostile"),
                                                GUID)


# ----------------------------------------------------------------------- the attack
def test_payload_is_live_against_a_generator_that_pastes_names(bypass_names, monkeypatch,
                                                               tmp_path):
    """Control: with the unpatched generator's comment handling (names pasted raw into the
    comments of the structure tables, ``*/`` -> ``* /`` everywhere else) the payload
    compiles under -Werror and runs when the library is loaded. So the next test can fail."""
    def weak(text):
        return str(text).replace("*/", "* /")

    def raw_in_structure(text):
        frame = sys._getframe(2)
        while frame.f_code.co_name in ("<listcomp>", "<genexpr>"):
            frame = frame.f_back
        return str(text) if frame.f_code.co_name in ("_structure", "grid_text") else weak(text)

    monkeypatch.setattr(native_codegen, "_comment", weak)
    monkeypatch.setattr(native_codegen, "_note", lambda text: f"/* {raw_in_structure(text)} */")
    monkeypatch.setattr(native_codegen, "_item",
                        lambda value, label: f"{value} /* {raw_in_structure(label)} */")
    _compile_and_load(_payload_source(), tmp_path)
    assert (tmp_path / MARKER).exists()


def test_injected_constructor_does_not_run(bypass_names, tmp_path):
    """With the name checks off, the payload compiles under -Werror but stays inert."""
    _compile_and_load(_payload_source(), tmp_path)
    assert not (tmp_path / MARKER).exists(), "the model file ran code when its FMU loaded"


def test_payload_model_file_is_refused_at_load(tmp_path):
    """Without the bypass, the same model file never gets as far as the generator."""
    path = tmp_path / "hostile.json"
    path.write_text(json.dumps(renamed(json.loads(MODEL_FILE.read_text()), "n_HC",
                                       payload(MARKER))))
    with pytest.raises(ModelFileError) as info:
        EMEModel.load(path)
    message = str(info.value)
    assert "states[0] is 'n_HC */\\n#if __COUNTER__" in message
    assert "expected an identifier" in message
    assert "\n" not in message


# ----------------------------------------------------------------------- every text field
def hostile(tag):
    """A short text with every C hazard: comment ends and starts, a trigraph, a
    backslash-newline, quotes, a NUL, a bidirectional override, non-ASCII."""
    return f'{tag}*/ "x\'??/\\\n/*\u202e\x00//\u00e9*'


#: Renamed variables of ncl_nhc_an (the tags tell the fields apart in the source).
HOSTILE_NAMES = {"n_HC": hostile("Zq1"), "n_LC": hostile("Zq2"), "W_f": hostile("Zq3"),
                 "A_n": hostile("Zq4"), "EPR": hostile("Zq5")}
HOSTILE_UNITS = {name: hostile(f"Zu{k}") for k, name in enumerate(HOSTILE_NAMES.values())}
HOSTILE_MODEL_NAME = hostile("Zname")
HOSTILE_IDENTIFIER = hostile("Zident")


def _strip_comments_and_strings(source):
    """The C source with comments and string/character literals removed (a small lexer of
    translation phases 2-3; the source must hold no trigraph and no backslash-newline)."""
    out, i, n = [], 0, len(source)
    while i < n:
        two = source[i:i + 2]
        if two == "/*":
            end = source.find("*/", i + 2)
            assert end >= 0, "unterminated comment"
            i = end + 2
            out.append(" ")
        elif two == "//":
            end = source.find("\n", i)
            i = n if end < 0 else end
        elif source[i] in "\"'":
            quote, i = source[i], i + 1
            while source[i] != quote:
                assert source[i] != "\n", "newline in a literal"
                i += 2 if source[i] == "\\" else 1
            i += 1
            out.append('""')
        else:
            out.append(source[i])
            i += 1
    return "".join(out)


@pytest.fixture
def hostile_source(bypass_names, monkeypatch):
    """C source of ncl_nhc_an with every variable, unit, the model name and the model
    identifier replaced by hostile text (name and unit checks bypassed)."""
    monkeypatch.setattr(interface_module, "KNOWN_UNITS",
                        interface_module.KNOWN_UNITS + tuple(HOSTILE_UNITS.values()))
    data = json.loads(MODEL_FILE.read_text())
    units = {HOSTILE_NAMES[k]: HOSTILE_UNITS[HOSTILE_NAMES[k]] for k in data["units"]}
    for old, new in HOSTILE_NAMES.items():
        data = renamed(data, old, new)
    from eme_cosim.data.scaling import Normalisation
    model = EMEModel(states=data["states"], inputs=data["inputs"], outputs=data["outputs"],
                     alpha=data["alpha"], em_order=data["em_order"],
                     em_coefficients=data["em_coefficients"],
                     dynamic_coefficients=data["dynamic_coefficients"], domain=data["domain"],
                     units=units, scaling=Normalisation(data["scaling"]),
                     name=HOSTILE_MODEL_NAME)
    interface = model_interface(model, HOSTILE_IDENTIFIER)
    return native_codegen.generate_model_source(model, interface, GUID)


def test_no_text_field_reaches_the_source_raw(hostile_source):
    source = hostile_source
    fields = [*HOSTILE_NAMES.values(), *HOSTILE_UNITS.values(), HOSTILE_MODEL_NAME,
              HOSTILE_IDENTIFIER]
    for value in fields:
        assert value not in source
        for line in value.split("\n"):
            assert line not in source  # not even the part before the newline
    # ASCII only, no trigraph, no line splice: the lexer below sees what the compiler sees
    assert source.isascii()
    assert "??" not in source and "\\\n" not in source
    code = _strip_comments_and_strings(source)
    # outside comments and literals a tag survives only inside a coefficient enumerator
    # (K_<name with every other character as '_'>_<exponents>: an identifier by design)
    for match in re.finditer(r"Z(q|u|name|ident)[0-9]*", code):
        start = code.rfind("K_", 0, match.start())
        assert start >= 0 and re.fullmatch(r"K_[A-Za-z0-9_]*", code[start:match.end()]), \
            code[max(0, match.start() - 80):match.end() + 80]
    # the generator's own text still reads as before
    assert "static const int ALPHA_POS[NALPHA] = {" in source
    assert "Zq1* / <U+0022>" not in source  # quotes are kept in comments ...
    assert 'Zq1* / "x\'<U+003F><U+003F>/<U+005C><U+000A>/ *<U+202E><U+0000>/ /<U+00E9>*' \
        in source
    assert '"Zq4* / ' not in source and r'"Zq4*/ \042x\047' not in source
    assert r'"Zq4*/ \042x' + "'" + r'\077\077/\134\012/*\342\200\256\000//\303\251*"' in source


def test_hostile_source_compiles_and_runs_nothing(hostile_source, tmp_path):
    _compile_and_load(hostile_source, tmp_path)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["eme_model.so", "sources"]


@pytest.mark.parametrize("field", ["alpha", "inputs", "outputs"])
def test_hostile_name_in_one_role_only_gives_a_one_line_message(field):
    """A name that is in no other role (so also "neither a state nor an input", or shared by
    two roles) is printed escaped everywhere, never raw."""
    data = json.loads(MODEL_FILE.read_text())
    bad = "x\n\u202e*/"
    data[field][-1] = bad
    if field == "inputs":
        data["states"][-1] = bad  # shared by two roles
    with pytest.raises(ModelFileError) as info:
        model_from_dict(data)
    message = str(info.value)
    assert names_module.shown(bad) in message
    assert "\n" not in message and "\u202e" not in message


def test_c_string_holds_exactly_the_text(tmp_path):
    """Compiled, every literal of c_string gives back the UTF-8 bytes of its text."""
    from eme_cosim.fmu.native_build import find_compiler
    texts = ['plain', 'a"b', "back\\slash", "??/ ??= ??' ??-", "tab\tnew\nline\r",
             "\u202eRTL", "caf\u00e9 \u6f22", "x\\\ny", "\x01\x1f\x7f", "oct\\0127 \x00after",
             "*/ /* //", "hex\\x41B"]
    lines = ["#include <stdio.h>", "#include <string.h>",
             "static const char *const T[] = {"
             + ", ".join(native_codegen.c_string(t) for t in texts) + "};",
             "static const size_t L[] = {"
             + ", ".join(f"sizeof({native_codegen.c_string(t)}) - 1" for t in texts) + "};",
             "int main(void) { size_t i, j; for (i = 0; i < sizeof L / sizeof L[0]; i++) {",
             "  for (j = 0; j < L[i]; j++) printf(\"%02x\", (unsigned char)T[i][j]);",
             "  printf(\"\\n\"); } return 0; }"]
    (tmp_path / "t.c").write_text("\n".join(lines) + "\n")
    proc = subprocess.run([find_compiler(), "-std=c99", "-Wall", "-Wextra", "-Wpedantic",
                           "-Werror", str(tmp_path / "t.c"), "-o", str(tmp_path / "t")],
                          capture_output=True, text=True)
    assert proc.returncode == 0 and not proc.stderr, proc.stderr
    out = subprocess.run([str(tmp_path / "t")], capture_output=True, text=True).stdout
    assert out.split("\n")[:-1] == [t.encode("utf-8").hex() for t in texts]


def test_comment_text_cannot_end_or_nest_a_comment():
    for text in ("*/", "/*", "a*/b", "*//*", "**//", "*\\\n/", "??/\n", "x\u202ey", "\n*/"):
        got = native_codegen._comment(text)
        assert "*/" not in got and "/*" not in got and "//" not in got
        assert "?" not in got and "\\" not in got and "\n" not in got and got.isascii()
    assert native_codegen._comment("d n_HC/dt (Eq. 13/16) x^2") == "d n_HC/dt (Eq. 13/16) x^2"


# ----------------------------------------------------------------------- the CLI
def _cli(*argv, cwd):
    return subprocess.run([sys.executable, "-m", "eme_cosim", *argv], capture_output=True,
                          text=True, cwd=cwd, timeout=600)


@pytest.mark.parametrize("command", [["simulate", "--input", "in.csv", "--out", "out.csv"],
                                     ["simulate", "--input", "in.csv", "--out", "out.csv",
                                      "--backend", "native"],
                                     ["export", "--native", "--out", "out.fmu"],
                                     ["export", "--out", "out.fmu"]])
def test_cli_refuses_the_payload_model_file(command, tmp_path):
    (tmp_path / "hostile.json").write_text(json.dumps(
        renamed(json.loads(MODEL_FILE.read_text()), "n_HC", payload(MARKER))))
    (tmp_path / "in.csv").write_text("time,W_f,A_n\n0,1.8,0.28\n1,1.9,0.28\n2,1.9,0.29\n")
    before = sorted(p.name for p in tmp_path.iterdir())
    proc = _cli(command[0], "--model", "hostile.json", *command[1:], cwd=tmp_path)
    assert proc.returncode == 2, proc.stderr
    lines = proc.stderr.strip().split("\n")
    assert len(lines) == 1 and "Traceback" not in proc.stderr, proc.stderr
    assert "states[0] is 'n_HC */\\n#if" in lines[0] and "expected an identifier" in lines[0]
    assert not (tmp_path / MARKER).exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == before  # nothing written


# ----------------------------------------------------------------------- plainer names
PLAIN_BAD_NAMES = {"comment": "a*/b", "trigraph": "??/", "bidi": "n_\u202eHC",
                   "long": "n" * 300, "space": "n HC", "newline": "n_HC\n", "empty": "",
                   "digit": "1n", "dot": "norm.n_HC", "nul": "n\x00"}


@pytest.mark.parametrize("kind", sorted(PLAIN_BAD_NAMES))
def test_plain_bad_state_name_is_refused_at_load(kind, tmp_path):
    bad = PLAIN_BAD_NAMES[kind]
    path = tmp_path / "model.json"
    path.write_text(json.dumps(renamed(json.loads(MODEL_FILE.read_text()), "n_LC", bad)))
    with pytest.raises(ModelFileError) as info:
        EMEModel.load(path)
    message = str(info.value)
    assert f"states[1] is {names_module.shown(bad)}" in message
    assert names_module.NAME_RULE in message
    assert "\n" not in message and message.isascii() and len(message) < 2000


@pytest.mark.parametrize("field", ["units", "scaling", "domain", "em_coefficients",
                                   "dynamic_coefficients", "em_coefficients.EPR"])
def test_bad_key_in_a_name_field_is_refused(field, tmp_path):
    data = json.loads(MODEL_FILE.read_text())
    table = data
    for part in field.split("."):
        table = table[part]
    table["a*/b\u202e"] = next(iter(table.values()))
    with pytest.raises(ModelFileError) as info:
        model_from_dict(data, source="m.json")
    message = str(info.value)
    assert f"{field} key {len(table) - 1} is 'a*/b\\u202e'" in message
    assert "\n" not in message and "\u202e" not in message


@pytest.mark.parametrize("unit", ["kg/s\n", "a" * 33, "\u00b0C", "m 2", "*/", ""])
def test_bad_unit_is_refused(unit):
    data = json.loads(MODEL_FILE.read_text())
    data["units"]["W_f"] = unit
    with pytest.raises(ModelFileError, match=r"units\.W_f is .*; expected a unit"):
        model_from_dict(data)


def test_unit_or_range_of_an_unknown_variable_is_refused():
    data = json.loads(MODEL_FILE.read_text())
    data["units"]["T_t4"] = "K"
    data["scaling"]["T_t4"] = [1000.0, 1500.0]
    with pytest.raises(ModelFileError) as info:
        model_from_dict(data)
    assert "units has T_t4, which are not variables" in str(info.value)


@pytest.mark.parametrize("name", ["bell\x07", "x" * 201, "rtl\u202e", 3, "", "line\nbreak"])
def test_bad_model_name_is_refused(name):
    data = json.loads(MODEL_FILE.read_text())
    data["name"] = name
    with pytest.raises(ModelFileError, match="name is"):
        model_from_dict(data)


def test_non_ascii_printable_model_name_is_accepted():
    data = json.loads(MODEL_FILE.read_text())
    data["name"] = "Modèle d'essai (Lv 2021)"
    assert model_from_dict(data).name == "Modèle d'essai (Lv 2021)"


def test_save_refuses_a_model_that_load_would_refuse(tmp_path):
    model = model_from_dict(json.loads(MODEL_FILE.read_text()))
    model.name = "bad\nname"
    with pytest.raises(ModelFileError, match="refusing to write"):
        model.save(tmp_path / "m.json")
    assert not (tmp_path / "m.json").exists()


# ----------------------------------------------------------------------- interface builder
def test_interface_builder_refuses_bad_names():
    from eme_cosim.fmu.interface import eme_interface
    with pytest.raises(FMUBuildError, match=r"FMU interface: alpha\[0\] is 'a\*/b'; expected"):
        eme_interface(["W_f", "A_n"], ["n_HC"], ["a*/b", "A_n"], {}, None, {"k_l00": 0.5},
                      "EME_x", n_states=1)
    with pytest.raises(FMUBuildError, match=r"coefficients\[0\] is 'k\\n'"):
        eme_interface(["W_f"], ["n_HC"], ["n_HC"], {}, None, {"k\n": 0.5}, "EME_x",
                      n_states=1)


@pytest.mark.parametrize("identifier", ["EME x", "EME_*/", "1EME", "EME_\u00e9", "E" * 65])
def test_interface_refuses_a_model_identifier_that_is_not_a_c_identifier(identifier):
    model = model_from_dict(json.loads(MODEL_FILE.read_text()))
    with pytest.raises(FMUBuildError, match="model_identifier is"):
        model_interface(model, identifier)


def test_interface_refuses_hostile_variable_text():
    from eme_cosim.fmu.interface import FmuVariable, check_variables
    good = FmuVariable("W_f", 0, "input", "continuous", None, "kg/s", "fuel", 1.0, "input",
                       "W_f")
    check_variables([good])
    for change, pattern in (({"name": "W_f*/"}, "variable 0 name is"),
                            ({"name": "norm..x"}, "variable 0 name is"),
                            ({"description": "fuel\x00"}, "description is 'fuel\\\\x00'"),
                            ({"description": "\u202efuel"}, "description is"),
                            ({"source": "W f"}, "source 'W f'; expected a variable name")):
        import dataclasses
        with pytest.raises(FMUBuildError, match=pattern):
            check_variables([dataclasses.replace(good, **change)])


def test_native_export_of_a_non_ascii_model_name(tmp_path):
    """A printable non-ASCII model name is valid text: the FMU gets an ASCII identifier."""
    from eme_cosim.fmu.native_build import build_native_fmu
    data = json.loads(MODEL_FILE.read_text())
    data["name"] = "Modèle ٣ essai"
    path = tmp_path / "model.json"
    path.write_text(json.dumps(data), encoding="utf-8")
    result = build_native_fmu(path, tmp_path / "m.fmu")
    assert result.model_identifier.startswith("EME_native_Mod_le")
    assert result.model_identifier.isascii()
    assert result.interface.model_name.startswith("EME Modèle ٣ essai")


def test_longest_names_build_a_native_fmu_that_runs_like_the_original(tmp_path):
    """Names of the maximum length (64) pass every check, compile under -Werror (message
    buffers included) and give the same numbers as the original names."""
    from eme_cosim.cosim.runner import FmuRunner
    from eme_cosim.fmu.native_build import build_native_fmu
    original = json.loads(MODEL_FILE.read_text())
    longest = original
    new_names = {}
    for k, old in enumerate(("n_HC", "n_LC", "W_f", "A_n", "EPR")):
        new_names[old] = f"v{k}_" + "x" * (names_module.MAX_NAME_LENGTH - 3)
        longest = renamed(longest, old, new_names[old])
    assert all(len(n) == names_module.MAX_NAME_LENGTH for n in new_names.values())
    paths = {"original": tmp_path / "original.json", "longest": tmp_path / "longest.json"}
    paths["original"].write_text(json.dumps(original))
    paths["longest"].write_text(json.dumps(longest))
    rows = {}
    for label, path in paths.items():
        fmu = build_native_fmu(path, tmp_path / f"{label}.fmu")
        names = new_names if label == "longest" else {n: n for n in new_names}
        with FmuRunner(fmu.path) as runner:
            runner.initialize({names["W_f"]: 1.9, names["A_n"]: 0.28})
            runner.set({names["W_f"]: 2.1})
            for k in range(50):
                runner.step(k * 0.01, 0.01)
            rows[label] = runner.get([names["n_HC"], names["EPR"], f"alpha_{names['n_HC']}_norm"])
            assert not [m for m in runner.messages if m[0] >= 2]
    assert rows["longest"] == rows["original"]
