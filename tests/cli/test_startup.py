"""The CLI starts without loading the engine, scipy or the C generator (start-up cost)."""

import json
import subprocess
import sys

#: Modules that cost most of the start-up time before they were kept out of it (issue 13).
HEAVY = ("scipy", "eme_cosim.engine.turbofan", "eme_cosim.engine.transient",
         "eme_cosim.fmu.native_codegen", "eme_cosim.fmu.native_build", "fmpy", "matplotlib")


def _loaded_after(code):
    """Names of the ``HEAVY`` modules loaded in a fresh interpreter after running ``code``."""
    script = (f"import json, sys\n{code}\n"
              f"print(json.dumps([m for m in {HEAVY!r} if m in sys.modules]))")
    out = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                         check=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


def test_import_cli_is_light():
    assert _loaded_after("import eme_cosim.cli") == []


def test_building_the_whole_parser_is_light():
    # every command registers its arguments, as for `eme-cosim paths --help`
    assert _loaded_after("import eme_cosim.cli as c; c.build_parser()") == []


def test_the_check_sees_a_heavy_import():
    # the engine package is lazy, but asking for the turbofan loads it
    loaded = _loaded_after("from eme_cosim.engine import load_turbofan")
    assert "eme_cosim.engine.turbofan" in loaded
    assert "eme_cosim.fmu.native_codegen" in _loaded_after("import eme_cosim.fmu.native_sim")
