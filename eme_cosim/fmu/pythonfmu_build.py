"""Build the pythonfmu FMUs of the EME and NCL models.

``build_eme_fmu(model_path, out_path)`` and ``build_ncl_fmu(out_path, dt_s)`` assemble in a
temporary folder: the slave script from ``fmu_src/`` under a unique module name, the vendored
runtime package (:mod:`.vendor`), ``interface.json`` (:mod:`.interface`), ``slave.json`` and
the model or engine data files; pythonfmu packs them; :func:`.model_description.replace_in_fmu`
writes the full modelDescription (units, InitialUnknowns, content-derived GUID);
:func:`add_guard_layer` puts the compiled guard layer ``fmu_src/native/pythonfmu_shim.c`` in
front of pythonfmu's library (the FMI error policy pythonfmu 0.7 lacks, docs/fmu.md
"FMU error policy"); and fmpy's validator must find no problem, else :class:`FMUBuildError`. The FMU is
built and validated under a temporary name beside the output and renamed to it only then
(:func:`eme_cosim.data.atomic.atomic_path`): a failed build leaves an existing FMU as it was
and no partial file; an output path that is a directory is refused.
"""

import contextlib
import dataclasses
import importlib.util
import io
import json
import logging
import pathlib
import re
import shutil
import sys
import tempfile
import zipfile

from ..data.atomic import atomic_path
from ..errors import FMUBuildError
from . import vendor
from .interface import eme_interface, flight_input_limits, model_interface, ncl_interface
from .model_description import LOG_CATEGORIES, replace_in_fmu

LOG = logging.getLogger(__name__)

#: Version of the build layout; part of every digest so a layout change renames the modules.
BUILD_LAYOUT = "pythonfmu-2"

#: The guard layer's C source (in ``fmu_src/``).
SHIM_SOURCE = "native/pythonfmu_shim.c"

#: The bootstrap every slave script starts with (in ``fmu_src/``), written into the script at
#: the line :data:`SLAVE_HEAD_MARK` by :func:`slave_script`.
SLAVE_HEAD = "slave_head.py.in"
SLAVE_HEAD_MARK = re.compile(r"^# \{\{SLAVE_HEAD\}\}.*\n", re.M)
_HEAD_PLACEHOLDER = re.compile(r"\{\{([A-Z][A-Z0-9_]*)\}\}")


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
    shim = vendor.fmu_source(SHIM_SOURCE)
    content = vendor.digest([*files, ("model.json", model_path), *_script_entries(script),
                             ("shim.c", shim)], options)
    tag = content[:10]
    interface = model_interface(model, f"EME_{vendor.c_identifier(model.name, 24)}_{tag}",
                                dt_max_s=dt_max_s, linear_outputs=linear_outputs)
    extra = {"model.json": model_path}
    return _build(script, f"eme_slave_{tag}", files, extra, interface,
                  content, out_path, {"model_file": "model.json"}, needs_scipy=False)


def build_flight_fmu(model_path, out_path, dt_max_s=0.01):
    """Export a corrected EME model or an envelope family as a pythonfmu FMI 2.0
    Co-Simulation FMU whose inputs are the model's (physical) and the flight condition
    ``H`` [m], ``Ma`` [1], ``dT_ISA`` [K] (``fmu_src/flight_slave.py``, docs/envelope.md).

    Parameters
    ----------
    model_path : path-like
        A corrected EME model file or an ``eme-cosim-family`` file
        (:func:`eme_cosim.eme.family.load_model_or_family`).
    out_path : path-like
        The ``.fmu`` to write.
    dt_max_s : float
        Default of the FMU's ``dt_max`` parameter: largest internal RK4 step [s] of
        corrected time.

    Returns
    -------
    BuildResult

    Raises
    ------
    ModelFileError
        If the file is invalid.
    FMUBuildError
        If the model is not in corrected variables, or packing or validation fails.
    """
    from ..data.flight import FLIGHT_COLUMNS
    from ..eme.family import EMEFamily, load_model_or_family
    from ..engine.ambient import ENVELOPE

    model_path = pathlib.Path(model_path)
    loaded = load_model_or_family(model_path)
    template = loaded.template if isinstance(loaded, EMEFamily) else loaded
    if template.correction is None:
        raise FMUBuildError(f"{model_path}: model {template.name} is not in corrected "
                            f"variables; expected a corrected model (identify --corrected) "
                            f"or an envelope family (the plain EME FMU: build_eme_fmu)")
    limits = dict(zip(FLIGHT_COLUMNS, (ENVELOPE["H_m"], ENVELOPE["Ma"], ENVELOPE["dT_ISA_K"])))
    if isinstance(loaded, EMEFamily):
        # Ma: the envelope box cut to the family's grid (the static temperature range of
        # the grid is not a box in H, dT_ISA: the slave checks it, condition_problem)
        lo, hi = loaded.ma_range()
        limits["Ma"] = (max(lo, limits["Ma"][0]), min(hi, limits["Ma"][1]))
    files = vendor.package_files("eme")
    script = vendor.fmu_source("flight_slave.py")
    options = json.dumps({"layout": BUILD_LAYOUT, "dt_max_s": dt_max_s}, sort_keys=True)
    shim = vendor.fmu_source(SHIM_SOURCE)
    content = vendor.digest([*files, ("model.json", model_path), *_script_entries(script),
                             ("shim.c", shim)], options)
    tag = content[:10]
    kind = "family" if isinstance(loaded, EMEFamily) else "corrected"
    interface = eme_interface(
        template.inputs, template.outputs, template.alpha, template.units, template.scaling,
        {}, f"EME_{kind}_{vendor.c_identifier(loaded.name, 20)}_{tag}",
        model_name=f"EME {kind} {loaded.name} (alpha = {', '.join(template.alpha)}; flight "
        f"condition inputs)", linear_outputs=False, dt_max_s=dt_max_s,
        description=f"Equilibrium manifold expansion (EME) turbofan model in corrected "
        f"variables ({'envelope family interpolated in T_s, Ma' if kind == 'family' else 'one model'}), "
        f"flight condition H, Ma, dT_ISA as inputs", flight_limits=limits,
        input_limits=flight_input_limits(template))
    return _build(script, f"flight_slave_{tag}", files, {"model.json": model_path},
                  interface, content, out_path, {"model_file": "model.json"},
                  needs_scipy=False)


def build_ncl_fmu(out_path, dt_s=0.01, models_dir=None, flight_inputs=False):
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
    flight_inputs : bool
        Flight condition ``H``, ``Ma``, ``dT_ISA`` as inputs that may change during a run
        (default: fixed parameters set before initialisation, SLS by default).

    Returns
    -------
    BuildResult
    """
    from ..data.locations import models_dir as default_models_dir
    from ..engine import load_turbofan
    from ..engine.ambient import ENVELOPE
    from ..engine.turbofan import input_limits_bounds

    models_dir = pathlib.Path(models_dir) if models_dir is not None else default_models_dir()
    engine = load_turbofan(models_dir=models_dir)
    data = [(f"models/{sub}/{rel}", path) for sub in ("engine", "maps")
            for rel, path in vendor.data_files(models_dir / sub)]
    if not data:
        raise FMUBuildError(f"{models_dir}: no engine or map data files found; expected "
                            f"engine/*.json and maps/*.json")
    files = vendor.package_files("engine")
    script = vendor.fmu_source("ncl_slave.py")
    options = {"layout": BUILD_LAYOUT, "dt_s": dt_s}
    if flight_inputs:
        options["flight_inputs"] = True     # only then: the default export keeps its digest
    options = json.dumps(options, sort_keys=True)
    shim = vendor.fmu_source(SHIM_SOURCE)
    content = vendor.digest([*files, *data, *_script_entries(script), ("shim.c", shim)], options)
    tag = content[:10]
    flight_limits = {"H": ENVELOPE["H_m"], "Ma": ENVELOPE["Ma"], "dT_ISA": ENVELOPE["dT_ISA_K"]}
    interface = ncl_interface(engine.OUTPUTS, engine.UNITS, engine.scaling, dt_s,
                              f"NCL_turbofan_{tag}", input_limits=input_limits_bounds(),
                              flight_limits=flight_limits, flight_inputs=flight_inputs)
    return _build(script, f"ncl_slave_{tag}", files, dict(data),
                  interface, content, out_path, {"models_dir": "models"}, needs_scipy=False)


def runtime_package(module_name):
    """Name of the vendored package of the slave module *module_name*.

    ``eme_slave_<tag>`` -> ``emecosim_eme_<tag>`` (unique per FMU: two FMUs in one process
    keep separate modules); :func:`slave_script` writes it into the script's head.

    Parameters
    ----------
    module_name : str
        The slave script's module name in the FMU.
    """
    return "emecosim_" + module_name.replace("_slave_", "_", 1)


def _script_entries(script):
    """Digest entries of a slave *script* as built: the script and the head written into it."""
    return [("slave.py", script), ("slave_head", vendor.fmu_source(SLAVE_HEAD))]


def slave_script(script, package_name):
    """The text of slave *script* as the FMU carries it: its ``# {{SLAVE_HEAD}}`` line
    replaced by ``fmu_src/slave_head.py.in`` (the bootstrap every slave needs: import the
    FMU's vendored runtime *package_name*, bind ``Fmi2Slave``), written once for all slaves.

    pythonfmu 0.7 takes the script as it is: its builder imports it to find the class and its
    loader runs it again at every fmi2Instantiate (with the ``__file__`` of the first load), so
    the bootstrap cannot be imported from a shared module beside it (docs/pythonfmu_defects.md
    item 9); it is written into each script at build time instead.

    Parameters
    ----------
    script : path-like
        A slave script of ``fmu_src/`` holding exactly one ``# {{SLAVE_HEAD}}`` line.
    package_name : str
        The vendored package (:func:`runtime_package`).

    Returns
    -------
    str

    Raises
    ------
    FMUBuildError
        If the script has no or several head lines, or the head an unknown placeholder.
    """
    text = pathlib.Path(script).read_text(encoding="utf-8")
    marks = SLAVE_HEAD_MARK.findall(text)
    if len(marks) != 1:
        raise FMUBuildError(f"{script}: {len(marks)} '# {{{{SLAVE_HEAD}}}}' lines; expected one "
                            f"where the slave head goes")
    head_path = vendor.fmu_source(SLAVE_HEAD)
    head = pathlib.Path(head_path).read_text(encoding="utf-8")
    fill = {"PACKAGE": package_name}
    unknown = sorted(set(_HEAD_PLACEHOLDER.findall(head)) - set(fill))
    if unknown:
        raise FMUBuildError(f"slave head {head_path} has unknown placeholder(s) {unknown}")
    head = _HEAD_PLACEHOLDER.sub(lambda m: fill[m.group(1)], head)
    return SLAVE_HEAD_MARK.sub(lambda m: head, text)


def _build(script, module_name, package_entries, data_entries, interface,
           content, out_path, slave_config, needs_scipy):
    package_name = runtime_package(module_name)
    _check_default_step(interface)
    out_path = pathlib.Path(out_path)
    interface = dataclasses.replace(interface, description=interface.description + (
        f". Runs in the importer's process on its Python 3 (pythonfmu), which needs numpy"
        f"{' and scipy' if needs_scipy else ''} installed; Linux binary guarded "
        f"(eme-cosim docs/fmu.md \"FMU error policy\")"))
    with atomic_path(out_path) as partial, \
            tempfile.TemporaryDirectory(prefix="emecosim_fmu_") as tmp:
        tmp = pathlib.Path(tmp)
        stage = tmp / "stage"
        vendor.copy_entries(package_entries, stage / package_name)
        vendor.copy_entries(data_entries.items(), stage)
        (stage / "interface.json").write_text(interface.to_json())
        (stage / "slave.json").write_text(json.dumps({"package": package_name,
                                                      **slave_config}, indent=1))
        project = sorted(stage.iterdir())
        # the script beside the package, as in the FMU's resources: it imports the
        # vendored fmu_runtime when pythonfmu's builder imports it to find the class
        staged = stage / f"{module_name}.py"
        staged.write_text(slave_script(script, package_name), encoding="utf-8")
        with _isolated_import(module_name, package_name):
            built = _pythonfmu_build(staged, tmp / "out", project)
        guid = replace_in_fmu(built, interface, content_digest=content)
        add_guard_layer(built, interface, guid, needs_scipy, tmp / "shim")
        shutil.move(str(built), partial)
        # validated under its temporary name: an invalid FMU never replaces out_path
        problems = validate(partial)
        if problems:
            raise FMUBuildError(f"{out_path}: fmpy validate found {len(problems)} problem(s): "
                                + "; ".join(problems) + " (nothing written)")
    LOG.info("wrote %s (GUID %s, module %s)", out_path, guid, module_name)
    return BuildResult(out_path, interface, guid, module_name, package_name)


def _check_default_step(interface):
    """Refuse a default ``dt_max`` with which the FMU could not take its own default
    communication step (the slave refuses a step needing more than ``MAX_SUBSTEPS`` internal
    steps, ``fmu_src/fmu_runtime.py``: e.g. ``--dt 1e-300``)."""
    spec = importlib.util.spec_from_file_location("_emecosim_fmu_runtime",
                                                  vendor.fmu_source("fmu_runtime.py"))
    runtime = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(runtime)
    dt_max = next(v.start for v in interface.variables if v.name == "dt_max")
    problem = runtime.step_problem(float(interface.step_size_s), float(dt_max))
    if problem:
        raise FMUBuildError(f"dt_max {dt_max!r} s: the FMU could not take its default "
                            f"communication step: {problem}")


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


#: A serialised FMU state starts with the guard layer's header (``ShimStateHeader`` in
#: ``pythonfmu_shim.c``: tag, layout version, phase, time, last step status; 32 bytes on
#: linux64), then pythonfmu's JSON.
SERIALIZED_HEADER_BYTES = 32
SERIALIZED_STATE_MAGIC = (0x454D5053).to_bytes(4, "little")

#: The platform whose pythonfmu library gets the guard layer (the one this builder compiles
#: for); pythonfmu's Windows binary stays as it is (docs/fmu.md "FMU error policy").
GUARDED_PLATFORM = "linux64"

_SHIM_KINDS = {("input", None): "SHIM_INPUT", ("parameter", "tunable"): "SHIM_TUNABLE",
               ("parameter", "fixed"): "SHIM_FIXED"}


def shim_config(interface, guid, inner_library, needs_scipy):
    """The text of ``shim_config.h``: what the guard layer knows of one FMU.

    Parameters
    ----------
    interface : FmuInterface
        The FMU's variables (value reference = position).
    guid : str
        The modelDescription GUID.
    inner_library : str
        File name of pythonfmu's library beside the guard layer.
    needs_scipy : bool
        The slave imports scipy (named in the message when the slave cannot be created).

    Returns
    -------
    str
    """
    def c_string(text):
        return json.dumps(text)  # ASCII-only JSON string is a valid C string literal

    rows = []
    for v in interface.variables:
        kind = _SHIM_KINDS.get((v.causality, None if v.causality == "input" else v.variability),
                               "SHIM_NOT_SETTABLE")
        rows.append(f"    {{{c_string(v.name)}, {kind}}}, /* {v.value_reference} */")
    return "\n".join([
        "/* GENERATED by eme_cosim.fmu.pythonfmu_build for the guard layer pythonfmu_shim.c */",
        f"#define SHIM_GUID {c_string(guid)}",
        f"#define SHIM_INNER_LIBRARY {c_string(inner_library)}",
        f"#define SHIM_NEEDS_SCIPY {int(bool(needs_scipy))}",
        "/* the modelDescription's LogCategories: what fmi2SetDebugLogging accepts */",
        "static const char *const SHIM_LOG_CATEGORIES[] = {"
        + "".join(f"{c_string(name)}, " for name in LOG_CATEGORIES) + "NULL};",
        f"#define SHIM_N_VARIABLES {len(interface.variables)}",
        "static const ShimVariable SHIM_VARIABLES[SHIM_N_VARIABLES] = {",
        *rows, "};", ""])


def add_guard_layer(fmu_path, interface, guid, needs_scipy, work_dir):
    """Compile the guard layer for *fmu_path* and put it in front of pythonfmu's library.

    pythonfmu's ``binaries/linux64/<modelIdentifier>.so`` becomes
    ``pythonfmu_<modelIdentifier>.so``; the guard layer, compiled with
    :func:`eme_cosim.fmu.native_build.run_compiler` (same flags as the native FMU), takes its
    name. The zip is rewritten with fixed timestamps (same content, same bytes).

    Parameters
    ----------
    fmu_path : path-like
        The FMU (zip) pythonfmu wrote; rewritten in place.
    interface : FmuInterface
        Its variables.
    guid : str
        Its GUID.
    needs_scipy : bool
        See :func:`shim_config`.
    work_dir : path-like
        An empty scratch folder.

    Raises
    ------
    FMUBuildError
        If the FMU holds no linux64 binary or the compiler fails (no C compiler found, or
        any compiler message; the output is in the message).
    """
    from .native_build import fmi_header_dir, run_compiler

    work_dir = pathlib.Path(work_dir)
    work_dir.mkdir(parents=True, exist_ok=True)
    identifier = interface.model_identifier
    binary = f"binaries/{GUARDED_PLATFORM}/{identifier}.so"
    inner = f"pythonfmu_{identifier}.so"
    (work_dir / "shim_config.h").write_text(shim_config(interface, guid, inner, needs_scipy))
    shim_binary = work_dir / f"{identifier}.so"
    # -pthread: the one-time load of pythonfmu's library (pthread_once) on a C library
    # without the pthread functions (glibc before 2.34)
    run_compiler([vendor.fmu_source(SHIM_SOURCE)], shim_binary,
                 include_dirs=[work_dir, fmi_header_dir()], extra_flags=("-pthread",),
                 label="pythonfmu FMU guard layer")
    fmu_path = str(fmu_path)
    with zipfile.ZipFile(fmu_path) as zf:
        entries = {info.filename: (info, zf.read(info)) for info in zf.infolist()}
    if binary not in entries:
        raise FMUBuildError(f"{fmu_path}: no {binary}; expected pythonfmu's Linux library")
    info, data = entries.pop(binary)
    entries[f"binaries/{GUARDED_PLATFORM}/{inner}"] = (info, data)
    entries[binary] = (info, shim_binary.read_bytes())
    buffer = io.BytesIO()
    with zipfile.ZipFile(buffer, "w", zipfile.ZIP_DEFLATED) as out:
        for name in sorted(entries):
            info, data = entries[name]
            fixed = zipfile.ZipInfo(name, date_time=(2021, 1, 1, 0, 0, 0))
            fixed.external_attr = info.external_attr
            fixed.compress_type = zipfile.ZIP_DEFLATED
            out.writestr(fixed, data)
    with open(fmu_path, "wb") as handle:
        handle.write(buffer.getvalue())
