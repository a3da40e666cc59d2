"""Write FMI 2.0 modelDescription.xml from an :class:`~eme_cosim.fmu.interface.FmuInterface`.

One writer serves both FMU kinds: the pythonfmu builds (pythonfmu's own XML has no units, no
InitialUnknowns and a fresh GUID per build, so :func:`replace_in_fmu` swaps it for ours after
checking that the variables agree) and the native C generator, which calls
:func:`model_description_xml` directly. The GUID is derived from the XML content (and an
optional digest of the FMU's resources), so rebuilding the same model gives the same GUID
and any change gives a new one. No generation date is written, for the same reason.
"""

import io
import uuid
import zipfile
from xml.etree import ElementTree as ET

from .. import __version__
from ..data.variables import UNIT_DEFINITIONS
from ..errors import FMUBuildError

# UNIT_DEFINITIONS (unit name -> BaseUnit attributes) is the variable registry's
# (eme_cosim.data.variables), shared with the SSP writer.

#: pythonfmu's log categories (its slave logs with these names).
LOG_CATEGORIES = {
    "logStatusWarning": "Log messages with fmi2Warning status.",
    "logStatusDiscard": "Log messages with fmi2Discard status.",
    "logStatusError": "Log messages with fmi2Error status.",
    "logStatusFatal": "Log messages with fmi2Fatal status.",
    "logAll": "Log all messages.",
}

#: CoSimulation capabilities of the pythonfmu FMUs (the native builder passes its own).
PYTHONFMU_CAPABILITIES = {
    "needsExecutionTool": "true",
    "canHandleVariableCommunicationStepSize": "true",
    "canInterpolateInputs": "false",
    "maxOutputDerivativeOrder": "0",
    "canRunAsynchronuously": "false",
    "canBeInstantiatedOnlyOncePerProcess": "false",
    "canNotUseMemoryManagementFunctions": "true",
    "canGetAndSetFMUstate": "true",
    "canSerializeFMUstate": "true",
    "providesDirectionalDerivative": "false",
}

_GUID_NAMESPACE = uuid.UUID("6f1d3c52-5b8e-4f0e-9a57-0e3c2b7d1a11")
_GUID_PLACEHOLDER = "{00000000-0000-0000-0000-000000000000}"


def model_description_xml(interface, capabilities=None, source_files=(), content_digest="",
                          generation_tool=None, log_categories=None):
    """The modelDescription.xml text of an FMU with *interface*.

    Parameters
    ----------
    interface : FmuInterface
        Variables and model facts.
    capabilities : mapping of str to str, optional
        ``CoSimulation`` attributes other than ``modelIdentifier`` (default
        :data:`PYTHONFMU_CAPABILITIES`).
    source_files : sequence of str
        C files listed under ``CoSimulation/SourceFiles`` (native FMUs), relative to
        ``sources/``.
    content_digest : str
        Digest of everything else in the FMU that defines its behaviour (resources); it
        enters the GUID.
    generation_tool : str, optional
        Default ``eme-cosim <version>``.
    log_categories : mapping of str to str, optional
        Default :data:`LOG_CATEGORIES`.

    Returns
    -------
    str
        UTF-8 XML text with a content-derived GUID.
    """
    root = _build_tree(interface, dict(capabilities or PYTHONFMU_CAPABILITIES), source_files,
                       generation_tool or f"eme-cosim {__version__}",
                       log_categories if log_categories is not None else LOG_CATEGORIES)
    ET.indent(root, space="  ")
    text = ET.tostring(root, encoding="unicode")
    guid = guid_for(text, content_digest)
    return '<?xml version="1.0" encoding="UTF-8"?>\n' + text.replace(_GUID_PLACEHOLDER,
                                                                        guid) + "\n"


def guid_for(xml_text, content_digest=""):
    """Deterministic GUID ``{...}`` of a modelDescription text and a resources digest.

    Parameters
    ----------
    xml_text : str
        The modelDescription text (its GUID placeholder is ignored).
    content_digest : str, optional
        Digest of the FMU's other content (resources, sources).
    """
    material = xml_text.replace(_GUID_PLACEHOLDER, "") + "\n" + content_digest
    return "{" + str(uuid.uuid5(_GUID_NAMESPACE, material)) + "}"


def _build_tree(interface, capabilities, source_files, generation_tool, log_categories):
    root = ET.Element("fmiModelDescription", {
        "fmiVersion": "2.0",
        "modelName": interface.model_name,
        "guid": _GUID_PLACEHOLDER,
        "description": interface.description,
        "generationTool": generation_tool,
        "variableNamingConvention": "structured",
        "numberOfEventIndicators": "0",
    })
    cosim = ET.SubElement(root, "CoSimulation",
                          {"modelIdentifier": interface.model_identifier, **capabilities})
    if source_files:
        files = ET.SubElement(cosim, "SourceFiles")
        for name in source_files:
            ET.SubElement(files, "File", {"name": name})
    _add_units(root, interface)
    if log_categories:
        cats = ET.SubElement(root, "LogCategories")
        for name, text in log_categories.items():
            ET.SubElement(cats, "Category", {"name": name, "description": text})
    ET.SubElement(root, "DefaultExperiment", {
        "startTime": repr(float(interface.start_time_s)),
        "stopTime": repr(float(interface.stop_time_s)),
        "stepSize": repr(float(interface.step_size_s)),
    })
    variables = ET.SubElement(root, "ModelVariables")
    for v in interface.variables:
        _add_variable(variables, v)
    _add_structure(root, interface)
    return root


def _add_units(root, interface):
    used = []
    for v in interface.variables:
        if v.unit not in used:
            used.append(v.unit)
    unknown = [u for u in used if u not in UNIT_DEFINITIONS]
    if unknown:
        raise FMUBuildError(f"units {unknown} have no definition; expected one of "
                            f"{sorted(UNIT_DEFINITIONS)}")
    defs = ET.SubElement(root, "UnitDefinitions")
    for name in used:
        unit = ET.SubElement(defs, "Unit", {"name": name})
        ET.SubElement(unit, "BaseUnit", UNIT_DEFINITIONS[name])


def _add_variable(parent, v):
    attrs = {"name": v.name, "valueReference": str(v.value_reference),
             "description": v.description, "causality": v.causality,
             "variability": v.variability}
    if v.initial is not None:
        attrs["initial"] = v.initial
    node = ET.SubElement(parent, "ScalarVariable", attrs)
    real = {"unit": v.unit}
    if v.start is not None:
        real["start"] = repr(float(v.start))
    # inputs: the accepted range and a typical magnitude (getattr: interfaces read from
    # files written before these fields existed have none)
    for key in ("min", "max", "nominal"):
        value = getattr(v, key, None)
        if value is not None:
            real[key] = repr(float(value))
    ET.SubElement(node, "Real", real)


def _add_structure(root, interface):
    structure = ET.SubElement(root, "ModelStructure")
    outputs = [i + 1 for i, v in enumerate(interface.variables) if v.causality == "output"]
    # FMI 2.0 CS: every output, and every calculatedParameter, with initial approx/calculated
    # is an initial unknown (fmpy validate checks the list is exactly this).
    initial = [i + 1 for i, v in enumerate(interface.variables)
               if (v.causality == "output" and v.initial in (None, "calculated", "approx"))
               or v.causality == "calculatedParameter"]
    if outputs:
        node = ET.SubElement(structure, "Outputs")
        for index in outputs:
            ET.SubElement(node, "Unknown", {"index": str(index)})
    if initial:
        node = ET.SubElement(structure, "InitialUnknowns")
        for index in initial:
            ET.SubElement(node, "Unknown", {"index": str(index)})


def replace_in_fmu(fmu_path, interface, capabilities=None, content_digest=""):
    """Replace a pythonfmu FMU's modelDescription.xml by ours, after checking they agree.

    Parameters
    ----------
    fmu_path : path-like
        The FMU (zip) written by pythonfmu; rewritten in place.
    interface : FmuInterface
        What the slave registered.
    capabilities : mapping, optional
        As in :func:`model_description_xml`.
    content_digest : str
        As in :func:`model_description_xml`.

    Returns
    -------
    str
        The GUID written.

    Raises
    ------
    FMUBuildError
        If pythonfmu's variables (name, value reference, causality) differ from *interface*
        (the slave registered something else than the interface says).
    """
    fmu_path = str(fmu_path)
    with zipfile.ZipFile(fmu_path) as zf:
        entries = [(info, zf.read(info)) for info in zf.infolist()]
    original = dict((info.filename, data) for info, data in entries).get("modelDescription.xml")
    if original is None:
        raise FMUBuildError(f"{fmu_path}: no modelDescription.xml; expected a pythonfmu FMU")
    _check_agrees(ET.fromstring(original), interface, fmu_path)
    text = model_description_xml(interface, capabilities, content_digest=content_digest)
    buffer = io.BytesIO()
    with zipfile.ZipFile(buffer, "w", zipfile.ZIP_DEFLATED) as out:
        for info, data in sorted(entries, key=lambda e: e[0].filename):
            if info.filename == "modelDescription.xml":
                data = text.encode("utf-8")
            # fixed timestamps so the same content gives the same bytes
            fixed = zipfile.ZipInfo(info.filename, date_time=(2021, 1, 1, 0, 0, 0))
            fixed.external_attr = info.external_attr
            fixed.compress_type = zipfile.ZIP_DEFLATED
            out.writestr(fixed, data)
    with open(fmu_path, "wb") as handle:
        handle.write(buffer.getvalue())
    return ET.fromstring(text.split("\n", 1)[1]).get("guid")


def _check_agrees(original_root, interface, fmu_path):
    found = [(sv.get("name"), int(sv.get("valueReference")), sv.get("causality") or "local")
             for sv in original_root.iter("ScalarVariable")]
    expected = [(v.name, v.value_reference, v.causality) for v in interface.variables]
    if found != expected:
        diffs = [f"{f} != {e}" for f, e in zip(found, expected) if f != e]
        if len(found) != len(expected):
            diffs.append(f"{len(found)} variables registered, {len(expected)} expected")
        raise FMUBuildError(f"{fmu_path}: slave variables differ from the interface "
                            f"(name, valueReference, causality): {'; '.join(diffs[:5])}")
    model_identifier = original_root.find("CoSimulation").get("modelIdentifier")
    if model_identifier != interface.model_identifier:
        raise FMUBuildError(f"{fmu_path}: modelIdentifier {model_identifier!r}; expected "
                            f"{interface.model_identifier!r}")
