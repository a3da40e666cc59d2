"""SSP 1.0 archives of the closed loop: a controller FMU wired to a plant FMU.

``write_ssp(plant_fmu, controller_fmu, out_path, step_s)`` writes a ZIP with
``SystemStructure.ssd`` and ``resources/plant.fmu``, ``resources/controller.fmu``:

- one system ``closed_loop``; the controller's inputs ``PLA`` and ``EPR_offset`` (the
  scenario's signals) stay unconnected, driven by the importer (libcosim refuses connections
  from system-level connectors: "No such node (<xmlattr>.startElement)");
- connections controller ``W_f``, ``A_n`` -> plant ``W_f``, ``A_n`` and plant ``n_HC``,
  ``n_LC``, ``EPR``, ``T_t4`` -> controller inputs of the same names;
- every connector typed ``ssc:Real`` with its unit, the units defined under ``ssd:Units``
  (SI base-unit exponents; rpm as rad/s with factor 2 pi / 60);
- ``ssd:DefaultExperiment`` with the communication step, as the Open Simulation Platform
  annotation ``com.opensimulationplatform`` (``osp:FixedStepAlgorithm baseStepSize``) that
  libcosim reads, and the same number as an ``org.eme-cosim`` annotation.

:func:`validate_ssd` checks the text against the SSP 1.0 XSDs fmpy ships
(``fmpy/ssp/schema``); the writer refuses to write an archive that fails it.
"""

import io
import pathlib
import zipfile
from xml.etree import ElementTree as ET

from ..data.atomic import atomic_path
from ..data.variables import ENGINE_INPUTS, UNIT_DEFINITIONS
from ..errors import FMUBuildError, InputDataError

SSD = "http://ssp-standard.org/SSP1/SystemStructureDescription"
SSC = "http://ssp-standard.org/SSP1/SystemStructureCommon"
OSP = "http://opensimulationplatform.com/SSP/OSPAnnotations"
EME = "https://github.com/eme-cosim/ssp"
#: (plant output, controller input) and (controller output, plant input) pairs.
MEASURED = ("n_HC", "n_LC", "EPR", "T_t4")
COMMANDS = ENGINE_INPUTS
SIGNALS = ("PLA", "EPR_offset")


def _interface(path):
    from fmpy import read_model_description

    try:
        md = read_model_description(str(path))
    except Exception as exc:  # noqa: BLE001 - fmpy raises many kinds for a bad file
        raise InputDataError(f"{path}: not an FMU fmpy can read ({exc})") from None
    return {v.name: (v.causality, v.unit or "1") for v in md.modelVariables}


def _connector(parent, name, kind, unit):
    c = ET.SubElement(parent, f"{{{SSD}}}Connector", name=name, kind=kind)
    ET.SubElement(c, f"{{{SSC}}}Real", unit=unit)


def ssd_text(plant_vars, controller_vars, step_s, stop_time_s=10.0):
    """The SystemStructure.ssd text.

    Parameters
    ----------
    plant_vars, controller_vars : mapping
        ``{name: (causality, unit)}`` of the two FMUs.
    step_s : float
        Communication step [s].
    stop_time_s : float
        DefaultExperiment stop time [s].
    """
    ET.register_namespace("ssd", SSD)
    ET.register_namespace("ssc", SSC)
    ET.register_namespace("osp", OSP)
    ET.register_namespace("eme", EME)
    root = ET.Element(f"{{{SSD}}}SystemStructureDescription", version="1.0",
                      name="eme_cosim_closed_loop")
    system = ET.SubElement(root, f"{{{SSD}}}System", name="closed_loop")
    elements = ET.SubElement(system, f"{{{SSD}}}Elements")
    for comp, source, inputs, outputs, vars_ in (
            ("controller", "resources/controller.fmu", SIGNALS + MEASURED, COMMANDS,
             controller_vars),
            ("plant", "resources/plant.fmu", COMMANDS, MEASURED, plant_vars)):
        el = ET.SubElement(elements, f"{{{SSD}}}Component", name=comp, source=source,
                           type="application/x-fmu-sharedlibrary")
        cc = ET.SubElement(el, f"{{{SSD}}}Connectors")
        for name in inputs:
            _connector(cc, name, "input", vars_[name][1])
        for name in outputs:
            _connector(cc, name, "output", vars_[name][1])
    connections = ET.SubElement(system, f"{{{SSD}}}Connections")
    for name in COMMANDS:
        ET.SubElement(connections, f"{{{SSD}}}Connection", startElement="controller",
                      startConnector=name, endElement="plant", endConnector=name)
    for name in MEASURED:
        ET.SubElement(connections, f"{{{SSD}}}Connection", startElement="plant",
                      startConnector=name, endElement="controller", endConnector=name)
    units = ET.SubElement(root, f"{{{SSD}}}Units")
    used = sorted({u for v in (plant_vars, controller_vars) for n, (_, u) in v.items()
                   if n in SIGNALS + MEASURED + COMMANDS})
    for unit in used:
        u = ET.SubElement(units, f"{{{SSC}}}Unit", name=unit)
        ET.SubElement(u, f"{{{SSC}}}BaseUnit", **UNIT_DEFINITIONS.get(unit, {}))
    exp = ET.SubElement(root, f"{{{SSD}}}DefaultExperiment", startTime="0.0",
                        stopTime=repr(float(stop_time_s)))
    ann = ET.SubElement(ET.SubElement(exp, f"{{{SSD}}}Annotations"), f"{{{SSC}}}Annotation",
                        type="com.opensimulationplatform")
    alg = ET.SubElement(ann, f"{{{OSP}}}Algorithm")
    ET.SubElement(alg, f"{{{OSP}}}FixedStepAlgorithm", baseStepSize=repr(float(step_s)))
    ann2 = ET.SubElement(exp.find(f"{{{SSD}}}Annotations"), f"{{{SSC}}}Annotation",
                         type="org.eme-cosim")
    ET.SubElement(ann2, f"{{{EME}}}CommunicationStep", seconds=repr(float(step_s)))
    ET.indent(root, space="  ")
    return '<?xml version="1.0" encoding="UTF-8"?>\n' + ET.tostring(root, encoding="unicode")


def validate_ssd(text):
    """Problems of an SSD text against the SSP 1.0 schema fmpy ships (empty when valid).

    Parameters
    ----------
    text : str
    """
    import fmpy
    from lxml import etree

    schema_dir = pathlib.Path(fmpy.__file__).resolve().parent / "ssp" / "schema"
    schema = etree.XMLSchema(etree.parse(str(schema_dir / "SystemStructureDescription.xsd")))
    doc = etree.fromstring(text.encode("utf-8"))
    if schema.validate(doc):
        return []
    return [f"line {e.line}: {e.message}" for e in schema.error_log]


def write_ssp(plant_fmu, controller_fmu, out_path, step_s=0.01, stop_time_s=10.0):
    """Write the SSP archive of the closed loop (see the module docstring).

    Parameters
    ----------
    plant_fmu, controller_fmu : path-like
    out_path : path-like
    step_s : float
        Communication step [s].
    stop_time_s : float
    """
    plant_vars, controller_vars = _interface(plant_fmu), _interface(controller_fmu)
    missing = [f"plant {n}" for n, kind in [(n, "input") for n in COMMANDS]
               + [(n, "output") for n in MEASURED]
               if plant_vars.get(n, ("",))[0] != kind]
    missing += [f"controller {n}" for n, kind in [(n, "input") for n in SIGNALS + MEASURED]
                + [(n, "output") for n in COMMANDS]
                if controller_vars.get(n, ("",))[0] != kind]
    if missing:
        raise InputDataError(f"SSP: variable(s) {', '.join(missing)} missing or of the wrong "
                             f"causality; expected a plant with inputs W_f, A_n and outputs "
                             f"{', '.join(MEASURED)}, and a controller of control export")
    text = ssd_text(plant_vars, controller_vars, step_s, stop_time_s)
    problems = validate_ssd(text)
    if problems:
        raise FMUBuildError("SSP: SystemStructure.ssd fails the SSP 1.0 schema: "
                            + "; ".join(problems))
    buffer = io.BytesIO()
    with zipfile.ZipFile(buffer, "w", zipfile.ZIP_DEFLATED) as zf:
        zf.writestr("SystemStructure.ssd", text)
        zf.write(str(plant_fmu), "resources/plant.fmu")
        zf.write(str(controller_fmu), "resources/controller.fmu")
    with atomic_path(out_path) as partial:
        pathlib.Path(partial).write_bytes(buffer.getvalue())
    return pathlib.Path(out_path)


def read_ssp(path, folder):
    """Extract an archive of :func:`write_ssp` into *folder*; check its wiring.

    Parameters
    ----------
    path : path-like
    folder : path-like

    Returns
    -------
    dict
        ``{"plant": path, "controller": path, "step_s": float or None}``.
    """
    folder = pathlib.Path(folder)
    try:
        with zipfile.ZipFile(path) as zf:
            zf.extractall(folder)
        root = ET.parse(folder / "SystemStructure.ssd").getroot()
    except (OSError, zipfile.BadZipFile, ET.ParseError, KeyError) as exc:
        raise InputDataError(f"--ssp {path}: not an SSP archive with a SystemStructure.ssd "
                             f"({exc})") from None
    comps = {c.get("name"): c.get("source") for c in root.iter(f"{{{SSD}}}Component")}
    if set(comps) != {"plant", "controller"}:
        raise InputDataError(f"--ssp {path}: components {sorted(comps)}; expected plant and "
                             f"controller (eme-cosim ssp)")
    wiring = {(c.get("startElement"), c.get("startConnector"), c.get("endElement"),
               c.get("endConnector")) for c in root.iter(f"{{{SSD}}}Connection")}
    expected = ({("controller", n, "plant", n) for n in COMMANDS}
                | {("plant", n, "controller", n) for n in MEASURED})
    if wiring != expected:
        raise InputDataError(f"--ssp {path}: connections differ from the closed loop of "
                             f"eme-cosim ssp (missing {sorted(map(str, expected - wiring))}, "
                             f"extra {sorted(map(str, wiring - expected))})")
    step = root.find(f".//{{{EME}}}CommunicationStep")
    resolved = {}
    for name, source in comps.items():
        target = (folder / source).resolve()
        if folder.resolve() not in target.parents or not target.is_file():
            raise InputDataError(f"--ssp {path}: component {name} source {source!r} is not "
                                 f"a file inside the archive")
        resolved[name] = target
    return {"plant": resolved["plant"], "controller": resolved["controller"],
            "step_s": None if step is None else float(step.get("seconds"))}
