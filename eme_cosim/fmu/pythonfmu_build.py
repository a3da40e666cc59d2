"""Build the pythonfmu FMUs of the EME and NCL models.

``build_eme_fmu(model_path, out_path)`` and ``build_ncl_fmu(out_path, dt_s)`` assemble in a
temporary folder: the slave script from ``fmu_src/`` under a unique module name, the vendored
runtime package (:mod:`.vendor`), ``interface.json`` (:mod:`.interface`), ``slave.json`` and
the model or engine data files; pythonfmu packs them; :func:`.model_description.replace_in_fmu`
writes the full modelDescription (units, InitialUnknowns, content-derived GUID); and fmpy's
validator must find no problem, else :class:`FMUBuildError`. The FMU is built and validated
under a temporary name beside the output and renamed to it only then
(:func:`eme_cosim.data.atomic.atomic_path`): a failed build leaves an existing FMU as it was
and no partial file; an output path that is a directory is refused.
"""

import contextlib
import dataclasses
import json
import logging
import pathlib
import shutil
import sys
import tempfile

from ..data.atomic import atomic_path
from ..errors import FMUBuildError
from . import vendor
from .interface import model_interface, ncl_interface
from .model_description import replace_in_fmu

LOG = logging.getLogger(__name__)

#: Version of the build layout; part of every digest so a layout change renames the modules.
BUILD_LAYOUT = "pythonfmu-1"


@dataclasses.dataclass(frozen=True)
class BuildResult:
    """What a build produced.

    Attributes
    ----------
    path : pathlib.Path
        The FMU file.
    interface : FmuInterface
        Its variables.
    guid : str
        The modelDescription GUID.
    module_name : str
        The slave's (unique) Python module name.
    package_name : str
        The vendored package's (unique) name.
    """

    path: pathlib.Path
    interface: object
    guid: str
    module_name: str
    package_name: str


def build_eme_fmu(model_path, out_path, dt_max_s=0.01, linear_outputs=True):
    """Export an EME model file as a pythonfmu FMI 2.0 Co-Simulation FMU.

    Parameters
    ----------
    model_path : path-like
        EME model file (JSON, :mod:`eme_cosim.eme.model_file`).
    out_path : path-like
        The ``.fmu`` to write (parent folders are created).
    dt_max_s : float
        Default of the FMU's ``dt_max`` parameter: largest internal RK4 step [s].
    linear_outputs : bool
        Also output the local linear model A, B, C, D at the current alpha.

    Returns
    -------
    BuildResult

    Raises
    ------
    ModelFileError
        If the model file is invalid.
    FMUBuildError
        If packing fails or the FMU fails fmpy's validator.
    """
    from ..eme.model import EMEModel

    model_path = pathlib.Path(model_path)
    model = EMEModel.load(model_path)
    files = vendor.package_files("eme")
    script = vendor.fmu_source("eme_slave.py")
    options = json.dumps({"layout": BUILD_LAYOUT, "dt_max_s": dt_max_s,
                          "linear_outputs": linear_outputs}, sort_keys=True)
    content = vendor.digest([*files, ("model.json", model_path), ("slave.py", script)], options)
    tag = content[:10]
    interface = model_interface(model, f"EME_{vendor.c_identifier(model.name, 24)}_{tag}",
                                dt_max_s=dt_max_s, linear_outputs=linear_outputs)
    extra = {"model.json": model_path}
    return _build(script, f"eme_slave_{tag}", f"emecosim_eme_{tag}", files, extra, interface,
                  content, out_path, {"model_file": "model.json"})


def build_ncl_fmu(out_path, dt_s=0.01, models_dir=None):
    """Export the NCL turbofan as a pythonfmu FMI 2.0 Co-Simulation FMU.

    Parameters
    ----------
    out_path : path-like
        The ``.fmu`` to write.
    dt_s : float
        Default of the FMU's ``dt_max`` parameter: largest internal step [s].
    models_dir : path-like, optional
        The ``models/`` folder (default :func:`eme_cosim.data.locations.models_dir`); its
        ``engine/`` and ``maps/`` are copied into the FMU.

    Returns
    -------
    BuildResult
    """
    from ..data.locations import models_dir as default_models_dir
    from ..engine import load_turbofan

    models_dir = pathlib.Path(models_dir) if models_dir is not None else default_models_dir()
    engine = load_turbofan(models_dir=models_dir)
    data = [(f"models/{sub}/{rel}", path) for sub in ("engine", "maps")
            for rel, path in vendor.data_files(models_dir / sub)]
    if not data:
        raise FMUBuildError(f"{models_dir}: no engine or map data files found; expected "
                            f"engine/*.json and maps/*.json")
    files = vendor.package_files("engine")
    script = vendor.fmu_source("ncl_slave.py")
    options = json.dumps({"layout": BUILD_LAYOUT, "dt_s": dt_s}, sort_keys=True)
    content = vendor.digest([*files, *data, ("slave.py", script)], options)
    tag = content[:10]
    interface = ncl_interface(engine.OUTPUTS, engine.UNITS, engine.scaling, dt_s,
                              f"NCL_turbofan_{tag}")
    return _build(script, f"ncl_slave_{tag}", f"emecosim_ncl_{tag}", files, dict(data),
                  interface, content, out_path, {"models_dir": "models"})


def _build(script, module_name, package_name, package_entries, data_entries, interface,
           content, out_path, slave_config):
    out_path = pathlib.Path(out_path)
    with atomic_path(out_path) as partial, \
            tempfile.TemporaryDirectory(prefix="emecosim_fmu_") as tmp:
        tmp = pathlib.Path(tmp)
        src = tmp / "src"
        src.mkdir()
        slave_script = src / f"{module_name}.py"
        shutil.copyfile(script, slave_script)
        stage = tmp / "stage"
        vendor.copy_entries(package_entries, stage / package_name)
        vendor.copy_entries(data_entries.items(), stage)
        (stage / "interface.json").write_text(interface.to_json())
        (stage / "slave.json").write_text(json.dumps({"package": package_name,
                                                      **slave_config}, indent=1))
        project = sorted(stage.iterdir())
        with _isolated_import(module_name, package_name):
            built = _pythonfmu_build(slave_script, tmp / "out", project)
        guid = replace_in_fmu(built, interface, content_digest=content)
        shutil.move(str(built), partial)
        # validated under its temporary name: an invalid FMU never replaces out_path
        problems = validate(partial)
        if problems:
            raise FMUBuildError(f"{out_path}: fmpy validate found {len(problems)} problem(s): "
                                + "; ".join(problems) + " (nothing written)")
    LOG.info("wrote %s (GUID %s, module %s)", out_path, guid, module_name)
    return BuildResult(out_path, interface, guid, module_name, package_name)


def _pythonfmu_build(slave_script, dest, project_files):
    from pythonfmu.builder import FmuBuilder

    dest.mkdir()
    try:
        return pathlib.Path(FmuBuilder.build_FMU(slave_script, dest=dest,
                                                 project_files=project_files))
    except Exception as exc:  # pythonfmu raises bare exceptions from the slave import
        raise FMUBuildError(f"pythonfmu could not build {slave_script.name}: {exc}") from exc


@contextlib.contextmanager
def _isolated_import(module_name, package_name):
    """Undo what pythonfmu's build leaves in this process (sys.path entries, modules).

    pythonfmu imports the slave to write its XML; left in ``sys.modules`` the build-time copy
    would shadow the FMU's own copy when the same process later loads the FMU.
    """
    path_before = list(sys.path)
    try:
        yield
    finally:
        sys.path[:] = path_before
        for name in list(sys.modules):
            if name == module_name or name == package_name or name.startswith(package_name + "."):
                del sys.modules[name]


def validate(fmu_path):
    """Problems fmpy's validator finds in *fmu_path* (empty list: none)."""
    from fmpy.validation import validate_fmu

    return list(validate_fmu(str(fmu_path)))
