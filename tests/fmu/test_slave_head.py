"""The slave head (fmu_src/slave_head.py.in): the bootstrap of every pythonfmu slave, written
once and put into each slave script at build time (pythonfmu_build.slave_script)."""

import pathlib
import zipfile

import pytest

from eme_cosim.errors import FMUBuildError
from eme_cosim.fmu import pythonfmu_build, vendor

SLAVES = ("eme_slave.py", "ncl_slave.py", "flight_slave.py")


@pytest.mark.parametrize("slave", SLAVES)
def test_every_slave_script_gets_the_one_head(slave):
    source = pathlib.Path(vendor.fmu_source(slave)).read_text()
    assert "_rt = " not in source and "slave_base()" not in source   # no copy of its own
    text = pythonfmu_build.slave_script(vendor.fmu_source(slave), "emecosim_x_0123456789")
    head = pathlib.Path(vendor.fmu_source(pythonfmu_build.SLAVE_HEAD)).read_text()
    assert head.replace("{{PACKAGE}}", "emecosim_x_0123456789") in text
    assert '_importlib.import_module("emecosim_x_0123456789.fmu_runtime")' in text
    assert "{{" not in text
    compile(text, slave, "exec")


def test_a_script_without_or_with_two_head_lines_is_refused(tmp_path):
    for text, count in (("x = 1\n", 0), ("# {{SLAVE_HEAD}}\n# {{SLAVE_HEAD}}\n", 2)):
        script = tmp_path / "s.py"
        script.write_text(text)
        with pytest.raises(FMUBuildError, match=f"{count} '# {{{{SLAVE_HEAD}}}}' lines"):
            pythonfmu_build.slave_script(script, "emecosim_s_0")


def test_the_fmu_carries_the_script_with_its_head(synthetic_fmu):
    with zipfile.ZipFile(synthetic_fmu.path) as zf:
        script = zf.read(f"resources/{synthetic_fmu.module_name}.py").decode()
    assert f'_importlib.import_module("{synthetic_fmu.package_name}.fmu_runtime")' in script
    assert "{{SLAVE_HEAD}}" not in script
