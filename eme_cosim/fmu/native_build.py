"""Build the native C FMI 2.0 Co-Simulation FMU of an EME model (no Python at run time).

``build_native_fmu(model_path, out_path)``:

1. builds the same :class:`~eme_cosim.fmu.interface.FmuInterface` as the Python EME FMU
   (:func:`eme_cosim.fmu.pythonfmu_build.build_eme_fmu`): names, value references, units,
   descriptions and start values agree;
2. writes the modelDescription with :func:`eme_cosim.fmu.model_description.model_description_xml`
   (native capabilities, ``<SourceFiles>``, a GUID derived from the model and the C sources);
3. generates ``eme_model.c`` (:mod:`.native_codegen`) and copies the hand-written FMI layer
   ``fmi2_cosim.c``, ``eme_model.h`` and the FMI 2.0 headers bundled with fmpy into
   ``sources/``, so ``fmpy compile`` (or any C99 compiler) rebuilds the binary elsewhere;
4. compiles ``binaries/<platform>/<modelIdentifier>.so`` with the system C compiler,
   ``-Wall -Wextra -Wpedantic -Werror`` (a warning is a build failure) and no library but
   libc;
5. packs the FMU (fixed timestamps: the same model gives the same bytes) with the model file
   and the interface in ``resources/``, and requires fmpy's validator to find no problem.
"""

import dataclasses
import hashlib
import json
import logging
import pathlib
import shutil
import sys
import tempfile
import zipfile

from ..data.atomic import atomic_path
from .. import cbuild
from ..errors import CompilerError, FMUBuildError
from . import native_codegen
from .interface import model_interface
from .model_description import model_description_xml

LOG = logging.getLogger(__name__)

#: Version of the native build layout; part of the content digest (and so of the GUID).
BUILD_LAYOUT = "native-1"

#: CoSimulation capabilities of the native FMU.
NATIVE_CAPABILITIES = {
    "needsExecutionTool": "false",
    "canHandleVariableCommunicationStepSize": "true",
    "canInterpolateInputs": "false",
    "maxOutputDerivativeOrder": "0",
    "canRunAsynchronuously": "false",
    "canBeInstantiatedOnlyOncePerProcess": "false",
    "canNotUseMemoryManagementFunctions": "false",
    "canGetAndSetFMUstate": "true",
    "canSerializeFMUstate": "true",
    "providesDirectionalDerivative": "false",
}

#: Log categories the C layer uses (warnings and errors are logged even with logging off).
NATIVE_LOG_CATEGORIES = {
    "logStatusWarning": "Log messages with fmi2Warning status (always logged).",
    "logStatusError": "Log messages with fmi2Error status (always logged).",
    "logAll": "Log all messages, including debug messages (fmi2SetDebugLogging).",
}

#: FMI 2.0 headers copied from fmpy into ``sources/``.
FMI_HEADERS = ("fmi2Functions.h", "fmi2FunctionTypes.h", "fmi2TypesPlatform.h")

#: Compiler and linker flags: the one rule of :mod:`eme_cosim.cbuild` (warnings are errors; no
#: FMA contraction; only FMI symbols exported).
CFLAGS = cbuild.CFLAGS
LDFLAGS = cbuild.LDFLAGS


@dataclasses.dataclass(frozen=True)
class NativeBuildResult:
    """What a native build produced.

    Attributes
    ----------
    path : pathlib.Path
        The FMU file.
    interface : FmuInterface
        Its variables (the Python EME FMU's list).
    guid : str
        The modelDescription GUID (compiled into the binary).
    model_identifier : str
        Binary name and C identifier.
    compiler_command : tuple of str
        The compile command that was run (paths inside the build folder).
    compiler_output : str
        What the compiler printed (empty for a clean build).
    """

    path: pathlib.Path
    interface: object
    guid: str
    model_identifier: str
    compiler_command: tuple
    compiler_output: str


def platform_dir():
    """FMI 2.0 platform folder name and shared-library suffix of this machine.

    Raises
    ------
    FMUBuildError
        On a platform this builder does not compile for (use ``fmpy compile`` there).
    """
    if sys.platform.startswith("linux"):
        return "linux64", ".so"
    raise FMUBuildError(f"native FMU: compiling on {sys.platform} is not supported by "
                        f"eme-cosim; build on Linux and recompile the FMU's sources/ there "
                        f"with `fmpy compile X.fmu`")


def find_compiler(cc=None, label="native FMU"):
    """Path of the C compiler (:func:`eme_cosim.cbuild.find_compiler`: *cc*, else ``$CC``,
    else ``cc``, else ``gcc``).

    Parameters
    ----------
    cc : str, optional
        Compiler name or path.
    label : str
        What needs the compiler, for the message (the FMU builder or the compiled
        simulation backend).

    Returns
    -------
    str

    Raises
    ------
    FMUBuildError
        If none is found.
    """
    try:
        return cbuild.find_compiler(cc, label=label)
    except CompilerError as exc:
        raise FMUBuildError(str(exc)) from None


def fmi_header_dir():
    """Folder of the FMI 2.0 C headers bundled with fmpy."""
    try:
        import fmpy
    except ImportError as exc:  # pragma: no cover - fmpy is a dependency
        raise FMUBuildError(f"native FMU: fmpy is needed for the FMI 2.0 headers "
                            f"({exc})") from None
    folder = pathlib.Path(fmpy.__file__).resolve().parent / "c-code"
    missing = [h for h in FMI_HEADERS if not (folder / h).is_file()]
    if missing:
        raise FMUBuildError(f"native FMU: fmpy's FMI headers {missing} not found in {folder}")
    return folder


def source_digest(layout, template_name, *parts):
    """SHA-256 (hex) of what defines a native FMU build: the C sources and the given data.

    One rule for the native EME FMU and the controller FMU: their content digests (part of
    the model identifier and the GUID) change with the build layout, the data and any C
    source, and with nothing else.

    Parameters
    ----------
    layout : str
        The builder's layout tag (bumped when the way it builds changes).
    template_name : str
        The C template in :data:`native_codegen.NATIVE_SOURCE_DIR`.
    *parts : bytes
        The data the FMU is built from (options, model or controller file).

    Returns
    -------
    str

    Raises
    ------
    FMUBuildError
        If a C source is missing.
    """
    h = hashlib.sha256(layout.encode())
    for part in parts:
        h.update(b"\0" + part)
    for name in (template_name, "fmi2_cosim.c", *native_codegen.HEADER_FILES):
        path = native_codegen.NATIVE_SOURCE_DIR / name
        try:
            h.update(b"\0" + name.encode() + b"\0" + path.read_bytes())
        except OSError as exc:
            raise FMUBuildError(f"native FMU source {path} is missing: {exc}") from None
    return h.hexdigest()


def _digest(model_bytes, options):
    return source_digest(BUILD_LAYOUT, native_codegen.TEMPLATE_NAME, options.encode(),
                         b"model.json\0" + model_bytes)


def c_identifier(text, limit):
    """A C identifier made of *text*: each character that is not ASCII alphanumeric
    becomes ``_``, cut to *limit* characters, ``_`` stripped at both ends.

    Parameters
    ----------
    text : str
        Any name (a model or controller name).
    limit : int
        Largest length kept (before the stripping).

    Returns
    -------
    str
        The identifier part, ``"model"`` if nothing is left.
    """
    # ASCII only: str.isalnum() is true for 'é' or Arabic-Indic digits, not C identifiers
    ident = "".join(ch if ch.isascii() and ch.isalnum() else "_" for ch in text)[:limit]
    ident = ident.strip("_")
    return ident or "model"


def compile_binary(sources_dir, out_file, cc=None, extra_flags=()):
    """Compile the FMU sources in *sources_dir* into the shared library *out_file*.

    Parameters
    ----------
    sources_dir : path-like
        Folder with the C files of :data:`native_codegen.SOURCE_FILES` and the headers.
    out_file : path-like
        The ``.so`` to write.
    cc : str, optional
        Compiler (see :func:`find_compiler`).
    extra_flags : sequence of str
        Appended to :data:`CFLAGS` (e.g. ``-g`` for a debug build).

    Returns
    -------
    tuple
        ``(command, output)``: the command run and what the compiler printed.

    Raises
    ------
    FMUBuildError
        If the compiler fails or prints any warning (``-Werror``); the message holds the
        command and the compiler's output.
    """
    sources_dir = pathlib.Path(sources_dir)
    return run_compiler([sources_dir / name for name in native_codegen.SOURCE_FILES],
                        out_file, include_dirs=[sources_dir], cc=cc, extra_flags=extra_flags)


def run_compiler(sources, out_file, include_dirs=(), cc=None, extra_flags=(),
                 label="native FMU"):
    """Compile C *sources* into the shared library *out_file* with :data:`CFLAGS`.

    :func:`eme_cosim.cbuild.run_compiler` (the one compiler rule) with its
    :class:`~eme_cosim.errors.CompilerError` as the FMU builders' :class:`FMUBuildError`:
    the compile step of the native EME, controller and guard-layer builds.

    Parameters
    ----------
    sources : sequence of path-like
        C files, in compile order.
    out_file : path-like
        The shared library to write (parent folders are created).
    include_dirs : sequence of path-like
        ``-I`` folders.
    cc : str, optional
        Compiler (see :func:`find_compiler`).
    extra_flags : sequence of str
        Appended to :data:`CFLAGS`.
    label : str
        What is being built, at the start of every message.

    Returns
    -------
    tuple
        ``(command, output)``: the command run and what the compiler printed (empty).

    Raises
    ------
    FMUBuildError
        If no compiler is found, the compiler fails or it prints anything (``-Werror``
        makes warnings fatal); the message holds the command and the compiler's output.
    """
    try:
        return cbuild.run_compiler(sources, out_file, include_dirs=include_dirs, cc=cc,
                                   extra_flags=extra_flags, label=label)
    except CompilerError as exc:
        raise FMUBuildError(str(exc)) from None


def _write_zip(stage, out_path):
    # out_path is the temporary file of atomic_path: it is renamed into place after validation
    with zipfile.ZipFile(out_path, "w", zipfile.ZIP_DEFLATED) as zf:
        for path in sorted(p for p in stage.rglob("*") if p.is_file()):
            rel = path.relative_to(stage).as_posix()
            info = zipfile.ZipInfo(rel, date_time=(2021, 1, 1, 0, 0, 0))
            info.compress_type = zipfile.ZIP_DEFLATED
            info.external_attr = (0o755 if rel.startswith("binaries/") else 0o644) << 16
            zf.writestr(info, path.read_bytes())


def package_native_fmu(out_path, xml, c_name, c_source, resources, compile_fn, binary_name,
                       platform, validate=True, prefix="emecosim_native_"):
    """Stage, compile, zip and (optionally) validate a native FMU, written atomically.

    The one layout of the native FMUs (EME model and controller): ``modelDescription.xml``;
    ``sources/`` with *c_name*, ``fmi2_cosim.c``, the template headers and the FMI headers;
    ``resources/`` with *resources*; the binary under ``binaries/<platform>/``. Built and
    validated under a temporary name beside *out_path* and renamed to it only then: a failed
    build leaves an existing FMU as it was and no partial file.

    Parameters
    ----------
    out_path : path-like
        The ``.fmu`` to write.
    xml : str
        The modelDescription.xml text.
    c_name : str
        File name of the generated C source in ``sources/``.
    c_source : str
        Its text.
    resources : dict
        ``{file name: bytes or str}`` written into ``resources/`` (str as text).
    compile_fn : callable
        ``compile_fn(sources_dir, binary_path)`` compiles the binary; its result is returned.
    binary_name : str
        File name of the binary (model identifier and platform suffix).
    platform : str
        The ``binaries/`` platform folder (see :func:`platform_dir`).
    validate : bool
        Run fmpy's validator; problems raise and nothing is written.
    prefix : str
        Prefix of the temporary build folder.

    Returns
    -------
    object
        What *compile_fn* returned.

    Raises
    ------
    FMUBuildError
        If the FMU fails fmpy's validator (or *compile_fn* raises it).
    """
    out_path = pathlib.Path(out_path)
    with atomic_path(out_path) as partial, tempfile.TemporaryDirectory(prefix=prefix) as tmp:
        stage = pathlib.Path(tmp) / "fmu"
        sources = stage / "sources"
        sources.mkdir(parents=True)
        (stage / "modelDescription.xml").write_text(xml, encoding="utf-8")
        (sources / c_name).write_text(c_source)
        shutil.copyfile(native_codegen.NATIVE_SOURCE_DIR / "fmi2_cosim.c",
                        sources / "fmi2_cosim.c")
        for name in native_codegen.HEADER_FILES:
            shutil.copyfile(native_codegen.NATIVE_SOURCE_DIR / name, sources / name)
        headers = fmi_header_dir()
        for name in FMI_HEADERS:
            shutil.copyfile(headers / name, sources / name)
        res_dir = stage / "resources"
        res_dir.mkdir()
        for name, content in resources.items():
            if isinstance(content, str):
                (res_dir / name).write_text(content)
            else:
                (res_dir / name).write_bytes(content)
        binary = stage / "binaries" / platform / binary_name
        result = compile_fn(sources, binary)
        _write_zip(stage, partial)
        if validate:
            problems = _validate(partial)
            if problems:
                raise FMUBuildError(f"{out_path}: fmpy validate found {len(problems)} "
                                    f"problem(s): " + "; ".join(problems) + " (nothing written)")
    return result


def build_native_fmu(model_path, out_path, dt_max_s=0.01, linear_outputs=True, cc=None,
                     validate=True):
    """Export an EME model file as a native C FMI 2.0 Co-Simulation FMU.

    Parameters
    ----------
    model_path : path-like
        EME model file (JSON, :mod:`eme_cosim.eme.model_file`).
    out_path : path-like
        The ``.fmu`` to write (parent folders are created).
    dt_max_s : float
        Default of the ``dt_max`` parameter: largest internal RK4 step [s].
    linear_outputs : bool
        Also output the completed local linear model A, B, C, D at the current alpha.
    cc : str, optional
        C compiler (default ``$CC``, ``cc``, ``gcc``).
    validate : bool
        Run fmpy's validator on the result (default True).

    Returns
    -------
    NativeBuildResult

    Raises
    ------
    ModelFileError
        If the model file is invalid.
    FMUBuildError
        If generation or compilation fails (compiler output in the message), or the FMU
        fails fmpy's validator.
    """
    from ..eme.model import EMEModel

    model_path = pathlib.Path(model_path)
    out_path = pathlib.Path(out_path)
    model = EMEModel.load(model_path)
    model_bytes = model_path.read_bytes()
    options = json.dumps({"dt_max_s": dt_max_s, "linear_outputs": bool(linear_outputs)},
                         sort_keys=True)
    content = _digest(model_bytes, options)
    identifier = f"EME_native_{c_identifier(model.name, 24)}_{content[:10]}"
    interface = model_interface(model, identifier, dt_max_s=dt_max_s,
                                 linear_outputs=linear_outputs)
    xml = model_description_xml(interface, capabilities=NATIVE_CAPABILITIES,
                                source_files=native_codegen.SOURCE_FILES,
                                content_digest=content, log_categories=NATIVE_LOG_CATEGORIES)
    guid = guid_of(xml)
    c_source = native_codegen.generate_model_source(model, interface, guid)
    platform, suffix = platform_dir()
    command, output = package_native_fmu(
        out_path, xml, "eme_model.c", c_source,
        {"model.json": model_bytes, "interface.json": interface.to_json()},
        lambda sources, binary: compile_binary(sources, binary, cc=cc),
        binary_name=identifier + suffix, platform=platform, validate=validate,
        prefix="emecosim_native_")
    LOG.info("wrote native FMU %s (GUID %s)", out_path, guid)
    return NativeBuildResult(out_path, interface, guid, identifier, command, output)


def guid_of(xml_text):
    """The ``guid`` attribute of a modelDescription.xml text.

    Parameters
    ----------
    xml_text : str
        The text :func:`model_description_xml` returned (an XML declaration line first).

    Returns
    -------
    str
        The GUID.
    """
    from xml.etree import ElementTree as ET

    root = ET.fromstring(xml_text.split("\n", 1)[1])
    return root.get("guid")


def _validate(fmu_path):
    from fmpy.validation import validate_fmu

    return list(validate_fmu(str(fmu_path)))
