"""Mutations of the committed engine-data files: every one loads or is one clean error.

The engine definition (``models/engine/turbofan.json``), its normalisation
(``turbofan_scaling.json``) and the component maps (``models/maps/*.json``) are data a user
may edit. Each mutation below (a deleted key, a wrong type, NaN, a negative or absurd number,
a shape change, a non-monotonic axis, undecodable bytes, ...) is applied to a copy of the
committed files; loading must then either succeed with a finite design point or raise an
:class:`~eme_cosim.errors.EmeCosimError` whose message is one line naming the file, never a
scipy ``ValueError``, a ``KeyError`` or a math domain error (27 of 80 such mutations did).
"""

import copy
import json
import math
import pathlib
import shutil

import pytest

from eme_cosim.engine import load_turbofan
from eme_cosim.engine.maps import load_map
from eme_cosim.errors import EmeCosimError

MODELS = pathlib.Path(__file__).resolve().parents[2] / "models"
ENGINE_MAPS = ("FanMap", "HPCMap", "HPTMap", "LPTMap")
OTHER_MAPS = ("AXI5", "LPCMap", "LPT2269")
NAN = float("nan")


def _load(name):
    return json.loads((MODELS / name).read_text())


def _set(path, value):
    def mutate(data):
        target = data
        for key in path[:-1]:
            target = target[key]
        target[path[-1]] = value
    return mutate


def _delete(path):
    def mutate(data):
        target = data
        for key in path[:-1]:
            target = target[key]
        del target[path[-1]]
    return mutate


def _apply(path, func):
    def mutate(data):
        target = data
        for key in path[:-1]:
            target = target[key]
        target[path[-1]] = func(copy.deepcopy(target[path[-1]]))
    return mutate


BAD_NUMBERS = (("nan", NAN), ("inf", math.inf), ("negative", -1.0), ("zero", 0.0),
               ("huge", 1e308), ("string", "1.0"), ("bool", True), ("null", None),
               ("list", [1.0]))


def _map_mutations(name):
    data = _load(f"maps/{name}.json")
    turbine = data["kind"] == "turbine"
    axes = ("Np", "PR") if turbine else ("Nc", "Rline")
    tables = ("Wp", "eff") if turbine else ("Wc", "eff", "PR")
    design = ("NpMap", "PRmap") if turbine else ("NcMap", "RlineMap")
    out = [("delete kind", _delete(["kind"])), ("kind fan", _set(["kind"], "fan")),
           ("kind number", _set(["kind"], 5)), ("delete defaults", _delete(["defaults"])),
           ("defaults list", _set(["defaults"], [1, 2]))]
    if not turbine:
        out += [("delete RlineStall", _delete(["RlineStall"])),
                ("RlineStall nan", _set(["RlineStall"], NAN)),
                ("RlineStall string", _set(["RlineStall"], "x"))]
    for key in design:
        out += [(f"delete defaults.{key}", _delete(["defaults", key]))]
        out += [(f"defaults.{key} {label}", _set(["defaults", key], v))
                for label, v in BAD_NUMBERS[:6]]
    for axis in axes:
        out += [
            (f"delete {axis}", _delete([axis])),
            (f"{axis} reversed", _apply([axis], lambda a: a[::-1])),
            (f"{axis} repeated value", _apply([axis], lambda a: [a[0]] + a[:-1])),
            (f"{axis} shorter", _apply([axis], lambda a: a[:-1])),
            (f"{axis} empty", _set([axis], [])),
            (f"{axis} one point", _apply([axis], lambda a: a[:1])),
            (f"{axis} nan", _apply([axis], lambda a: a[:2] + [NAN] + a[3:])),
            (f"{axis} string", _apply([axis], lambda a: a[:2] + ["x"] + a[3:])),
            (f"{axis} nested", _apply([axis], lambda a: [a])),
            (f"{axis} scalar", _set([axis], 1.0)),
        ]
    for table in tables:
        def cell(value):
            def put(t):
                t[2][3] = value
                return t
            return put
        out += [
            (f"delete {table}", _delete([table])),
            (f"{table} nan cell", _apply([table], cell(NAN))),
            (f"{table} inf cell", _apply([table], cell(math.inf))),
            (f"{table} null cell", _apply([table], cell(None))),
            (f"{table} string cell", _apply([table], cell("x"))),
            (f"{table} negative cell", _apply([table], cell(-5.0))),
            (f"{table} huge cell", _apply([table], cell(1e308))),
            (f"{table} short row", _apply([table], lambda t: [t[0][:-1]] + t[1:])),
            (f"{table} missing row", _apply([table], lambda t: t[:-1])),
            (f"{table} flat", _apply([table], lambda t: [v for row in t for v in row])),
            (f"{table} 3-D", _apply([table], lambda t: [[[v] for v in row] for row in t])),
            (f"{table} transposed", _apply([table], lambda t: [list(c) for c in zip(*t)])),
            (f"{table} all zero", _apply([table], lambda t: [[0.0] * len(r) for r in t])),
        ]
    return out


def _definition_mutations():
    data = _load("engine/turbofan.json")
    out = [("top level list", lambda d: (d.clear(), d.update({"x": [1]}))),
           ("delete design", _delete(["design"])), ("delete losses", _delete(["losses"])),
           ("delete dynamics", _delete(["dynamics"])), ("delete maps", _delete(["maps"])),
           ("delete ambient", _delete(["ambient"])),
           ("design list", _set(["design"], [1, 2])), ("losses string", _set(["losses"], "x")),
           ("maps list", _set(["maps"], ["FanMap"])),
           ("map missing file", _set(["maps", "fan"], "NoSuchMap")),
           ("map path traversal", _set(["maps", "fan"], "../engine/turbofan")),
           ("map absolute path", _set(["maps", "hpc"], "/etc/passwd")),
           ("map number", _set(["maps", "hpt"], 5)),
           ("map of the wrong kind", _set(["maps", "fan"], "HPTMap")),
           ("turbine map as compressor", _set(["maps", "lpt"], "HPCMap"))]
    for section in ("design", "losses", "dynamics", "ambient"):
        for key in data[section]:
            out.append((f"delete {section}.{key}", _delete([section, key])))
            out += [(f"{section}.{key} {label}", _set([section, key], v))
                    for label, v in BAD_NUMBERS]
    return out


def _scaling_mutations():
    return [("delete scaling", _delete(["scaling"])), ("scaling list", _set(["scaling"], [1])),
            ("delete W_f range", _delete(["scaling", "W_f"])),
            ("delete EPR range", _delete(["scaling", "EPR"])),
            ("W_f empty range", _set(["scaling", "W_f"], [1.0, 1.0])),
            ("W_f reversed range", _set(["scaling", "W_f"], [2.4, 1.5])),
            ("W_f nan", _set(["scaling", "W_f"], [NAN, 2.4])),
            ("W_f strings", _set(["scaling", "W_f"], ["1.5", "2.4"])),
            ("W_f three numbers", _set(["scaling", "W_f"], [1.5, 2.0, 2.4])),
            ("W_f huge span", _set(["scaling", "W_f"], [-1e308, 1e308])),
            ("unknown hostile name", _set(["scaling", "x\x1b[2J"], [0.0, 1.0])),
            ("top level list", lambda d: (d.clear(), d.update({"scaling": None})))]


CASES = ([(f"maps/{m}.json", label, f) for m in ENGINE_MAPS for label, f in _map_mutations(m)]
         + [("engine/turbofan.json", label, f) for label, f in _definition_mutations()]
         + [("engine/turbofan_scaling.json", label, f) for label, f in _scaling_mutations()])

BYTE_CASES = [("utf-16", lambda text: text.encode("utf-16")),
              ("latin-1", lambda text: (text[:-2] + ', "x": "\u00e9"}').encode("latin-1")),
              ("truncated", lambda text: text[: len(text) // 2].encode()),
              ("binary", lambda text: bytes(range(256)) * 4),
              ("empty", lambda text: b""),
              ("deep nesting", lambda text: b"[" * 100000 + b"]" * 100000),
              ("json list", lambda text: b"[1, 2, 3]"),
              ("json NaN token", lambda text: b"NaN")]


def test_there_are_enough_mutations():
    assert len(CASES) + 3 * len(BYTE_CASES) >= 80


@pytest.fixture()
def models_copy(tmp_path):
    root = tmp_path / "models"
    shutil.copytree(MODELS / "engine", root / "engine")
    shutil.copytree(MODELS / "maps", root / "maps")
    return root


def _loads_or_fails_cleanly(root, name):
    try:
        engine = load_turbofan(root)
    except EmeCosimError as exc:
        message = str(exc)
        assert "\n" not in message and len(message) < 2000, message
        assert name.split("/")[-1] in message or "map file" in message, message
        return exc
    design = engine.design_point
    assert all(math.isfinite(v) for v in design.values() if isinstance(v, float)), design
    return None


@pytest.mark.parametrize("name,label,mutate", CASES, ids=[f"{c[0]}:{c[1]}" for c in CASES])
def test_mutated_file_loads_or_fails_cleanly(models_copy, name, label, mutate):
    path = models_copy / name
    data = json.loads(path.read_text())
    mutate(data)
    path.write_text(json.dumps(data))
    _loads_or_fails_cleanly(models_copy, name)


@pytest.mark.parametrize("name", ["maps/FanMap.json", "engine/turbofan.json",
                                  "engine/turbofan_scaling.json"])
@pytest.mark.parametrize("label,encode", BYTE_CASES, ids=[c[0] for c in BYTE_CASES])
def test_undecodable_file_fails_cleanly(models_copy, name, label, encode):
    path = models_copy / name
    path.write_bytes(encode(path.read_text()))
    assert _loads_or_fails_cleanly(models_copy, name) is not None


OTHER_CASES = [(m, label, f) for m in OTHER_MAPS
               for i, (label, f) in enumerate(_map_mutations(m)) if i % 3 == 0]


@pytest.mark.parametrize("name,label,mutate", OTHER_CASES,
                         ids=[f"{c[0]}:{c[1]}" for c in OTHER_CASES])
def test_other_committed_maps_load_or_fail_cleanly(tmp_path, name, label, mutate):
    data = _load(f"maps/{name}.json")
    mutate(data)
    (tmp_path / f"{name}.json").write_text(json.dumps(data))
    try:
        load_map(tmp_path, name)
    except EmeCosimError as exc:
        assert "\n" not in str(exc) and name in str(exc)


def test_several_problems_are_reported_at_once(models_copy):
    path = models_copy / "maps" / "HPCMap.json"
    data = json.loads(path.read_text())
    data["Nc"] = data["Nc"][::-1]
    data["eff"][0][0] = None
    del data["RlineStall"]
    path.write_text(json.dumps(data))
    with pytest.raises(EmeCosimError) as info:
        load_turbofan(models_copy)
    problems = info.value.problems
    assert len(problems) == 3, problems
    assert any("Nc" in p and "increasing" in p for p in problems)
    assert any("eff[0][0]" in p for p in problems)
    assert any("RlineStall" in p for p in problems)


@pytest.mark.parametrize("value", ["../engine/turbofan", "/etc/passwd", "Fan Map", ""])
def test_map_names_cannot_leave_the_maps_folder(models_copy, value):
    path = models_copy / "engine" / "turbofan.json"
    data = json.loads(path.read_text())
    data["maps"]["fan"] = value
    path.write_text(json.dumps(data))
    with pytest.raises(EmeCosimError, match=r"maps\.fan is .*expected an identifier"):
        load_turbofan(models_copy)


@pytest.mark.parametrize("kind", [[], {}, ["compressor"], None])
def test_unhashable_map_kind_is_named(models_copy, kind):
    """Found by tests/test_fuzz.py: kind [] was a TypeError (unhashable type: 'list')."""
    path = models_copy / "maps" / "FanMap.json"
    data = json.loads(path.read_text())
    data["kind"] = kind
    path.write_text(json.dumps(data))
    with pytest.raises(EmeCosimError, match="FanMap.json: kind is .*; expected 'compressor'"):
        load_turbofan(models_copy)
