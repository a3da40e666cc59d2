"""Build the native C FMI 2.0 Co-Simulation FMU of a controller file (no Python at run time).

``build_controller_fmu(controller_path, out_path)`` generates ``controller.c`` from
``fmu_src/native/controller.c.in`` (the control law of :mod:`eme_cosim.control.law`, which is
its specification), compiles it with the EME FMU's FMI layer ``fmi2_cosim.c`` (the model
interface ``eme_model.h``), and packs it with ``sources/`` (for ``fmpy compile``) and the
controller file in ``resources/``, validated by fmpy. Every text that reaches the C goes
through :func:`.native_codegen.c_string` or :func:`.native_codegen._comment`.

Variables (value references in this order): inputs ``PLA``, ``EPR_offset``, ``n_HC``,
``n_LC``, ``EPR``, ``T_t4``; outputs ``W_f``, ``A_n`` (actuator positions), ``W_f_loop``,
``n_LC_ref``, ``EPR_ref``; then the controller file's numbers as tunable parameters (scaling,
set-point schedule, gain schedule, limits, actuators, anti-windup and reference-model time
constants) and ``W_f_start``, ``A_n_start``: the plant's inputs at the start, where the
controller starts bumpless (they act at fmi2ExitInitializationMode only).
"""

import pathlib

from ..control.controller_file import SCALED, Controller
from ..control.law import EXP_INVERSES, EXP_TERMS, LAW_INPUTS, LIMITED, MEASURED, SETPOINT_COLUMNS
from ..data.variables import DESCRIPTIONS as VARIABLE_DESCRIPTIONS
from ..data.variables import ENGINE_INPUTS, units_of
from ..eme.domain import DOMAIN_MARGIN
from ..errors import FMUBuildError
from . import native_codegen
from .interface import FmuInterface, _Builder
from .model_description import model_description_xml
from .native_build import (NATIVE_CAPABILITIES, NATIVE_LOG_CATEGORIES, c_identifier, guid_of,
                           package_native_fmu, platform_dir, run_compiler, source_digest)

TEMPLATE_NAME = "controller.c.in"
SOURCE_FILES = ("controller.c", "fmi2_cosim.c")
BUILD_LAYOUT = "controller-2"
UNITS = units_of(("W_f", "A_n", "n_HC", "n_LC", "EPR", "T_t4", "PLA", "EPR_offset"))
DESCRIPTIONS = {"PLA": VARIABLE_DESCRIPTIONS["PLA"],
                "EPR_offset": VARIABLE_DESCRIPTIONS["EPR_offset"],
                "n_HC": "measured high-pressure spool speed", "n_LC": "measured fan speed",
                "EPR": "measured engine pressure ratio", "T_t4": "measured turbine inlet "
                "temperature"}


def parameters(controller):
    """The parameter vector of the C controller: ``[(name, value, unit, description)]`` and
    the offsets of its blocks.

    Parameters
    ----------
    controller : Controller
    """
    params, offsets = [], {}

    def block(key):
        offsets[key] = len(params)

    block("P_SCALE")
    for name in SCALED:
        for k, end in enumerate(("low", "high")):
            params.append((f"scale_{name}_{end}", controller.scaling[name][k], UNITS[name],
                           f"normalisation range of {name}: {end} end"))
    sp = controller.setpoints
    block("P_SP")
    for col in ("PLA",) + SETPOINT_COLUMNS:
        for i, value in enumerate(sp[col]):
            params.append((f"sp_{col}_{i}", value, "1",
                           f"set-point schedule: {col} (normalised) at point {i}"))
    g = controller.gains
    block("P_SIGMA")
    for i, value in enumerate(g["n_LC"]):
        params.append((f"gain_n_LC_{i}", value, "1", f"gain schedule point {i}: measured n_LC "
                       f"(normalised)"))
    block("P_K")
    for p, mat in enumerate(g["K"]):
        for i in range(2):
            for j in range(6):
                params.append((f"K_{p}_{i}_{j}", mat[i][j], "1",
                               f"LQI gain at point {p}, command {i}, state {j}"))
    block("P_GT4")
    for i, value in enumerate(g["g_T_t4"]):
        params.append((f"g_T_t4_{i}", value, "1/s", f"T_t4 limit regulator gain at point {i}"))
    block("P_GNHC")
    for i, value in enumerate(g["g_n_HC"]):
        params.append((f"g_n_HC_{i}", value, "1/s", f"n_HC limit regulator gain at point {i}"))
    lim = controller.limits
    block("P_LIM")
    params += [("T_t4_max", lim["T_t4_max"], "K", "T_t4 limit"),
               ("n_HC_max", lim["n_HC_max"], "rpm", "n_HC limit"),
               ("W_f_min", lim["W_f"][0], "kg/s", "W_f command and position minimum"),
               ("W_f_max", lim["W_f"][1], "kg/s", "W_f command and position maximum"),
               ("A_n_min", lim["A_n"][0], "m2", "A_n command and position minimum"),
               ("A_n_max", lim["A_n"][1], "m2", "A_n command and position maximum")]
    act = controller.actuators
    block("P_ACT")
    for name in ENGINE_INPUTS:
        params += [(f"tau_{name}", act[name]["tau_s"], "s", f"{name} actuator time constant"),
                   (f"rate_{name}", act[name]["rate_per_s"], "1",
                    f"{name} actuator rate limit ({UNITS[name]} per s)")]
    block("P_TAU_AW")
    params.append(("tau_anti_windup", controller.anti_windup_tau_s, "s",
                   "back-calculation anti-windup time constant"))
    block("P_TAU_REF")
    params.append(("tau_reference", controller.reference_tau_s, "s",
                   "reference model time constant of the integrators"))
    block("P_BAND")
    for name in LIMITED:                  # the C reads them in this order
        params.append((f"band_{name}", controller.limit_bands[name], "1",
                       f"{name} limit loop competes within this distance of its limit "
                       f"(normalised)"))
    block("P_SENSOR")
    for name in MEASURED:                 # the C reads them in this order
        params.append((f"tau_sensor_{name}", controller.sensor_tau_s[name], "s",
                       f"{name} sensor time constant (0: no lag)"))
    block("P_START")
    sp0 = {n: controller.phys(n, sp[n][0]) for n in ENGINE_INPUTS}
    params += [("W_f_start", sp0["W_f"], "kg/s", "plant fuel flow at the start (bumpless "
                "start); set in initialization mode"),
               ("A_n_start", sp0["A_n"], "m2", "plant nozzle area at the start (bumpless "
                "start); set in initialization mode")]
    return params, offsets


def input_limits(controller):
    """Declared ``(min, max)`` of the controller FMU's inputs (the modelDescription).

    ``PLA``: [0, 1] (the law clamps it); the measurements: the controller's normalisation
    range widened by :data:`..eme.domain.DOMAIN_MARGIN` of its span on each side (the domain
    its limits are checked against, where the scheduled gains are valid); ``EPR_offset``:
    +- the EPR range.

    Parameters
    ----------
    controller : Controller
    """
    out = {"PLA": (0.0, 1.0)}
    for name in MEASURED:
        low, high = controller.scaling[name]
        pad = DOMAIN_MARGIN * (high - low)
        out[name] = (low - pad, high + pad)
    span = controller.scaling["EPR"][1] - controller.scaling["EPR"][0]
    out["EPR_offset"] = (-span, span)
    return out


def controller_interface(controller, identifier):
    """The FMU interface of *controller*.

    Parameters
    ----------
    controller : Controller
    identifier : str
    """
    b = _Builder()
    sp = controller.setpoints
    starts = {"PLA": 0.0, "EPR_offset": 0.0,
              "n_HC": controller.phys("n_HC", sp["n_HC"][0]),
              "n_LC": controller.phys("n_LC", sp["n_LC"][0]),
              "EPR": controller.phys("EPR", sp["EPR"][0]),
              "T_t4": controller.scaling["T_t4"][0]}
    limits = input_limits(controller)
    for name in LAW_INPUTS:
        b.add_input(name, UNITS[name], DESCRIPTIONS[name], starts[name], name,
                    limits=limits[name])
    b.add_output("W_f", "kg/s", "fuel flow: fuel metering actuator position", "output", "W_f")
    b.add_output("A_n", "m2", "nozzle throat area: nozzle actuator position", "output", "A_n")
    b.add_output("W_f_loop", "1", "selected W_f loop: 0 main, 1 T_t4 limit, 2 n_HC limit",
                 "output", "W_f_loop")
    b.add_output("n_LC_ref", "rpm", "fan speed reference of the last inputs", "output",
                 "n_LC_ref")
    b.add_output("EPR_ref", "1", "EPR reference of the last inputs", "output", "EPR_ref")
    params, _ = parameters(controller)
    for name, value, unit, text in params:
        b.add(name, "parameter", "tunable", "exact", unit, text, value, "coefficient", name)
    return FmuInterface(kind="controller", model_name="EME-designed turbofan controller",
                        model_identifier=identifier,
                        description=f"Gain-scheduled {controller.method.upper()} turbofan "
                        f"controller ({controller.schedule} schedule) with T_t4/n_HC limit "
                        f"protection and actuator models (eme-cosim)",
                        variables=tuple(b.variables), stop_time_s=10.0, step_size_s=0.01)


def generate_controller_source(controller, interface, guid):
    """C source of ``controller.c``.

    Parameters
    ----------
    controller : Controller
    interface : FmuInterface
    guid : str
    """
    params, offsets = parameters(controller)
    path = native_codegen.NATIVE_SOURCE_DIR / TEMPLATE_NAME
    try:
        template = path.read_text()
    except OSError as exc:
        raise FMUBuildError(f"cannot read the C template {path}: {exc}") from None
    sizes = [f"#define N_PARAMS {len(params)}", f"#define N_SP {len(controller.setpoints['PLA'])}",
             f"#define N_G {len(controller.gains['n_LC'])}"]
    sizes += [f"#define {key} {value}" for key, value in offsets.items()]
    header = (f" * Controller {native_codegen._comment(controller.name)}: method "
              f"{native_codegen._comment(controller.method)}, schedule "
              f"{native_codegen._comment(controller.schedule)}.")
    fill = {
        "MODEL_IDENTIFIER_COMMENT": native_codegen._comment(interface.model_identifier),
        "MODEL_IDENTIFIER_STRING": native_codegen.c_string(interface.model_identifier),
        "GUID_STRING": native_codegen.c_string(guid),
        "HEADER_COMMENT": header,
        "SIZES": "\n".join(sizes),
        "PARAMETERS": ",\n".join(f"    {native_codegen.c_double(v)} "
                                 f"/* {native_codegen._comment(n)} */"
                                 for n, v, _, _ in params),
        "PARAM_NAMES": ",\n".join(f"    {native_codegen.c_string(n)}" for n, _, _, _ in params),
        "PLA_START": native_codegen.c_double(0.0),
        "TEMPERATURE_START": native_codegen.c_double(controller.scaling["T_t4"][0]),
        "EXP_TERMS": str(EXP_TERMS),
        "EXP_INVERSES": ",\n".join(f"        {native_codegen.c_double(v)}" for v in EXP_INVERSES),
    }
    used = set(native_codegen._PLACEHOLDER.findall(template))
    unknown = sorted(used - set(fill))
    if unknown:
        raise FMUBuildError(f"C template {path} has unknown placeholder(s) {unknown}")
    return native_codegen._PLACEHOLDER.sub(lambda mt: fill[mt.group(1)], template)


def build_controller_fmu(controller_path, out_path, cc=None, validate=True):
    """Export a controller file as a native C FMI 2.0 Co-Simulation FMU.

    Parameters
    ----------
    controller_path : path-like
        Controller file (validated on load).
    out_path : path-like
        The ``.fmu`` (written atomically after fmpy's validator accepted it).
    cc : str, optional
        C compiler.
    validate : bool
        Run fmpy's validator.

    Returns
    -------
    tuple
        ``(path, interface, guid)``.
    """
    controller_path = pathlib.Path(controller_path)
    out_path = pathlib.Path(out_path)
    controller = Controller.load(controller_path)
    data = controller_path.read_bytes()
    content = source_digest(BUILD_LAYOUT, TEMPLATE_NAME, data)
    identifier = f"CTRL_native_{c_identifier(controller.name, 24)}_{content[:10]}"
    interface = controller_interface(controller, identifier)
    xml = model_description_xml(interface, capabilities=NATIVE_CAPABILITIES,
                                source_files=SOURCE_FILES, content_digest=content,
                                log_categories=NATIVE_LOG_CATEGORIES)
    guid = guid_of(xml)
    c_source = generate_controller_source(controller, interface, guid)
    platform, suffix = platform_dir()
    # exp() is the law's own (exp_libc): the library needs libc only, as fmpy compile links it
    package_native_fmu(
        out_path, xml, "controller.c", c_source,
        {"controller.json": data, "interface.json": interface.to_json()},
        lambda sources, binary: run_compiler([*(sources / n for n in SOURCE_FILES)],
                                             binary, include_dirs=[sources], cc=cc,
                                             label="controller FMU"),
        binary_name=identifier + suffix, platform=platform, validate=validate,
        prefix="emecosim_ctrl_")
    return out_path, interface, guid
