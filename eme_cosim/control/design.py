"""Controller design on the EME's completed linear models (python-control), and baselines.

The operating line (the set-point schedule) is a straight line through the paper's input
rectangle, in normalised inputs ``W_f = 0.1 + 0.8 PLA``, ``A_n = 0.6 - 0.2 PLA`` (the nozzle
closes with power, raising EPR), keeping 10 % of each input range free for control authority;
the references ``n_LC_ref``, ``EPR_ref`` (and ``n_HC_ref``) are the EME's own equilibrium at
those inputs, so the controller knows nothing of the NCL.

At each design point of the line (an alpha grid: alpha = the equilibrium's scheduling point)
the completed EME linear model (A, B and the n_LC, EPR rows of C, D) is augmented with the
actuator lags and two integrators of the tracking errors, and:

- ``lqi``: ``control.lqr`` with ``Q = diag(Q_STATES)``, ``R = diag(R_INPUTS)`` (normalised);
- ``pi``: a decoupled 2x2 PI: the inverse DC gain G0^-1 decouples, each channel gets
  ``kp``, ``ki`` (:data:`PI_GAINS`), written in the same gain layout (proportional action on
  the linearised outputs).

Schedules: ``eme`` (the above at every point), ``fixed`` (the mid-point gains everywhere),
``oracle`` (the same design on the NCL's finite-difference linear models ``engine.linearize``
at the same inputs). The limit regulators' integral gains are ``1 / (tau_lim |G|)`` with |G|
the larger of the DC and direct-feedthrough gain of W_f on the limited output.

The report has, per point, the local closed-loop poles, their minimum damping, and the
loop-at-a-time gain and phase margins at each plant input (the other loop closed).
"""

import math

import numpy as np

from ..data.provenance import file_sha256
from ..data.variables import ENGINE_INPUTS
from ..errors import ControllerFileError, InputDataError
from .controller_file import FORMAT_VERSION, SCALED, Controller, augmented
from .law import GAIN_STATES

#: Design points along PLA (gain schedule) and set-point schedule resolution.
N_GAIN_POINTS = 11
N_SETPOINTS = 21
#: The operating line in normalised inputs: W_f = W0 + W1 PLA, A_n = A0 + A1 PLA.
LINE = {"W_f": (0.1, 0.8), "A_n": (0.6, -0.2)}
#: Named operating lines (``control design --line``): ``default`` (:data:`LINE`) and
#: ``open-nozzle`` (the nozzle opens with power, W_f 0.1 -> 0.75, A_n 0.1 -> 0.9): it crosses
#: the rectangle where the engine's local models change most (NCL slow eigenvalue -3.4 1/s
#: at (0, 0), -1.9 at (1, 1); DC gain n_LC/W_f 0.65 -> 0.93), where along ``default`` they
#: change by about 10 % (slow -2.98 .. -3.29 1/s, fast -8.9 .. -10.8, DC gain 0.53 .. 0.66).
LINES = {"default": LINE, "open-nozzle": {"W_f": (0.1, 0.65), "A_n": (0.1, 0.8)}}
#: LQI weights on (n_HC, n_LC, act_W_f, act_A_n, int_n_LC, int_EPR) and on the commands.
Q_STATES = (0.0, 10.0, 0.0, 0.0, 30.0, 30.0)
R_INPUTS = (1.0, 1.0)
#: Decoupled PI gains (per decoupled channel: kp [-], ki [1/s]).
PI_GAINS = {"kp": 1.0, "ki": 3.0}
#: Actuators (document: fuel metering valve and nozzle actuator).
ACTUATORS = {"W_f": {"tau_s": 0.05, "rate_per_s": 1.0},     # kg/s per s
             "A_n": {"tau_s": 0.15, "rate_per_s": 0.1}}     # m2 per s (slew limit)
ANTI_WINDUP_TAU_S = 0.1
#: Reference model of the integrators [s] (see :mod:`.law`).
REFERENCE_TAU_S = 0.2
#: Limit-loop time constants [s] (T_t4 responds through fuel directly, n_HC through the spool).
TAU_LIMIT = {"T_t4": 0.1, "n_HC": 0.3}
#: Limits in normalised units of the model's ranges: T_t4 max and n_HC max above the highest
#: point of the operating line; W_f and A_n ranges: the paper's rectangle.
LIMITS_N = {"T_t4_max": 0.80, "n_HC_max": 0.82, "W_f": (0.0, 1.0), "A_n": (0.0, 1.0)}
#: How close (normalised) to its limit a limit regulator competes in the min selector: half
#: the margin between the top of the operating line (PLA 1: T_t4 0.70, n_HC 0.725) and the
#: limits, so the loops stay out of a burst to PLA 0.9 and take over in the ``limit``
#: scenario (T_t4 5 % = 13.7 K, n_HC 5 % = 36 rpm of the NCL's ranges).
LIMIT_BANDS_N = {"T_t4": 0.05, "n_HC": 0.05}
#: Sensor time constants [s] by default: none (0). Typical values, for ``--sensor-tau``:
#: speed pick-ups 0.01-0.02 s, EPR (pressure transducers) 0.02 s, a shielded T_t4
#: thermocouple 0.1-0.5 s (slower than the T_t4 limit loop's 0.1 s design).
SENSOR_TAU_S = {"n_HC": 0.0, "n_LC": 0.0, "EPR": 0.0, "T_t4": 0.0}


def line_inputs(pla, line="default"):
    """Normalised (W_f, A_n) of the operating line at *pla*.

    Parameters
    ----------
    pla : float or array_like
    line : str
        A key of :data:`LINES`.
    """
    pla = np.asarray(pla, dtype=float)
    w, a = LINES[line]["W_f"], LINES[line]["A_n"]
    return np.stack([w[0] + w[1] * pla, a[0] + a[1] * pla], axis=-1)


def eme_linear(model, u_n):
    """Completed EME linear model at the equilibrium of inputs *u_n* (normalised).

    Parameters
    ----------
    model : EMEModel
    u_n : array_like

    Returns
    -------
    dict
        ``A, B`` (2 x 2), ``C, D`` rows n_LC, EPR; ``C_all, D_all`` by output name.
    """
    alpha = model.steady_alpha_for_inputs(u_n)
    lin = model.linearize(alpha)
    rows = {name: k for k, name in enumerate(model.outputs)}
    return _split(lin.A, lin.B, lin.C, lin.D, rows)


def ncl_linear(engine, model, u_n):
    """The NCL's finite-difference linear model at inputs *u_n* (normalised by *model*).

    Parameters
    ----------
    engine : Turbofan
    model : EMEModel
        Gives the normalisation (the same ranges as the engine's, to 1e-9).
    u_n : array_like
    """
    lin = engine.linearize(float(model.to_phys("W_f", u_n[0])),
                           float(model.to_phys("A_n", u_n[1])))
    rows = {name: k for k, name in enumerate(lin["outputs"])}
    return _split(lin["A_norm"], lin["B_norm"], lin["C_norm"], lin["D_norm"], rows)


def _split(A, B, C, D, rows):
    A, B, C, D = (np.asarray(m, dtype=float) for m in (A, B, C, D))
    pick = [rows["n_LC"], rows["EPR"]]
    return {"A": A, "B": B, "C": C[pick], "D": D[pick],
            "C_all": {n: C[k] for n, k in rows.items()},
            "D_all": {n: D[k] for n, k in rows.items()}}


def python_control():
    """The python-control package, or :class:`ControllerFileError` saying how to install it.

    A folder named ``control`` on ``sys.path`` without python-control installed (the
    repository's ``models/control/`` when run from the clone) imports as an empty namespace
    package, so the module is checked for the functions this design uses, not just imported.
    """
    try:
        import control
    except ImportError:
        control = None
    if control is None or not hasattr(control, "lqr"):
        raise ControllerFileError("controller design needs the python-control package "
                                  "(not installed); pip install 'eme-cosim[control]'")
    return control


def lqi_gains(lin, tau_s):
    """LQI gains (2 x 6) of one local model (``control.lqr`` on :func:`augmented`).

    Parameters
    ----------
    lin : mapping
        ``A, B, C, D`` (tracked rows).
    tau_s : sequence of float
    """
    control = python_control()
    Aa, Ba = augmented(lin["A"], lin["B"], lin["C"], lin["D"], tau_s)
    K, _, _ = control.lqr(Aa, Ba, np.diag(Q_STATES), np.diag(R_INPUTS))
    return np.asarray(K, dtype=float)


def pi_gains(lin, tau_s):
    """Decoupled 2x2 PI in the LQI gain layout (see the module docstring).

    Parameters
    ----------
    lin : mapping
    tau_s : sequence of float
    """
    A, B, C, D = lin["A"], lin["B"], lin["C"], lin["D"]
    g0 = C @ np.linalg.solve(-A, B) + D
    m = np.linalg.inv(g0)
    kp, ki = PI_GAINS["kp"], PI_GAINS["ki"]
    K = np.zeros((2, 6))
    K[:, 0:2] = kp * m @ C
    K[:, 2:4] = kp * m @ D
    K[:, 4:6] = -ki * m
    return K


def limit_gain(lin, output, tau_limit_s):
    """Integral gain [1/s] of the W_f limit regulator on *output*.

    Parameters
    ----------
    lin : mapping
    output : str
    tau_limit_s : float
    """
    c, d = lin["C_all"][output], lin["D_all"][output]
    dc = float(c @ np.linalg.solve(-lin["A"], lin["B"][:, 0]) + d[0])
    gain = max(abs(dc), abs(float(d[0])))
    return 1.0 / (tau_limit_s * gain)


def local_report(lin, K, tau_s):
    """Closed-loop poles, minimum damping and loop-at-a-time margins at one point.

    Parameters
    ----------
    lin : mapping
    K : array_like
    tau_s : sequence of float
    """
    control = python_control()
    Aa, Ba = augmented(lin["A"], lin["B"], lin["C"], lin["D"], tau_s)
    eig = np.linalg.eigvals(Aa - Ba @ K)
    damping = [(-e.real / abs(e)) if abs(e) > 0 else 1.0 for e in eig]
    margins = {}
    for i, name in enumerate(ENGINE_INPUTS):
        j = 1 - i
        Aj = Aa - np.outer(Ba[:, j], K[j])
        loop = control.ss(Aj, Ba[:, [i]], K[[i]], np.zeros((1, 1)))
        gm, pm, _, _ = control.stability_margins(loop)[:4]
        # python-control gives inf (or a meaningless tiny number) when the phase never
        # crosses -180 deg: an unbounded gain margin, reported as null
        finite_gm = np.isfinite(gm) and 1e-6 < gm < 1e6
        margins[name] = {"gain_margin_db": float(20 * math.log10(gm)) if finite_gm else None,
                         "phase_margin_deg": None if not np.isfinite(pm) else float(pm)}
    return {"poles": [[float(e.real), float(e.imag)] for e in eig],
            "max_real": float(max(e.real for e in eig)), "min_damping": float(min(damping)),
            "margins": margins}


def design(model, method="lqi", schedule="eme", model_path=None, engine=None,
           sensor_tau_s=None, line="default", linear_models=None):
    """Design a controller on *model* (see the module docstring).

    Parameters
    ----------
    model : EMEModel
        Needs states n_HC, n_LC, inputs W_f, A_n and outputs EPR and T_t4, with a scaling.
    method : {"lqi", "pi"}
    schedule : {"eme", "fixed", "oracle"}
    model_path : str or path-like, optional
        Recorded (with its SHA-256) in the provenance.
    engine : Turbofan, optional
        The NCL for ``oracle`` (loaded when not given).
    sensor_tau_s : mapping, optional
        Sensor time constants [s] by measurement (n_HC, n_LC, EPR, T_t4; missing: 0, none),
        stored in the controller file; the gains are designed without them.
    line : str
        The operating line, a key of :data:`LINES`.
    linear_models : callable, optional
        ``u_n -> {"A", "B", "C", "D", "C_all", "D_all"}`` (as :func:`eme_linear`): the local
        models to design on at the design points instead of the EME's (``eme``, ``fixed``)
        or the NCL's (``oracle``), for attribution studies (which model error moves which
        closed-loop metric: ``benchmarks/control_compare.py``); recorded in the provenance.

    Returns
    -------
    Controller
    """
    if list(model.states) != ["n_HC", "n_LC"] or list(model.inputs) != list(ENGINE_INPUTS):
        raise InputDataError(f"model {model.name}: states {list(model.states)}, inputs "
                             f"{list(model.inputs)}; expected states n_HC, n_LC and inputs "
                             f"W_f, A_n")
    missing = [o for o in ("n_LC", "EPR", "T_t4", "n_HC") if o not in model.outputs]
    if missing or model.scaling is None:
        raise InputDataError(f"model {model.name}: outputs {list(model.outputs)}, scaling "
                             f"{'none' if model.scaling is None else 'min-max'}; expected the "
                             f"outputs n_LC, EPR, T_t4 (missing {', '.join(missing) or '-'}) "
                             f"and a physical scaling (identify --outputs EPR,T_t4)")
    if method not in ("lqi", "pi") or schedule not in ("eme", "fixed", "oracle"):
        raise InputDataError(f"method {method!r}, schedule {schedule!r}; expected lqi|pi and "
                             f"eme|fixed|oracle")
    if line not in LINES:
        raise InputDataError(f"operating line {line!r}; expected one of {', '.join(LINES)}")
    tau = [ACTUATORS["W_f"]["tau_s"], ACTUATORS["A_n"]["tau_s"]]
    pla_sp = np.linspace(0.0, 1.0, N_SETPOINTS)
    setpoints = {"PLA": [float(p) for p in pla_sp]}
    eq = [model.equilibrium(model.steady_alpha_for_inputs(u)) for u in line_inputs(pla_sp, line)]
    for name in ("W_f", "A_n", "n_HC", "n_LC", "EPR"):
        setpoints[name] = [float(e[name]) for e in eq]
    pla_k = np.linspace(0.0, 1.0, N_GAIN_POINTS)
    points = line_inputs(pla_k, line)
    eme_lins = [eme_linear(model, u) for u in points]
    if linear_models is not None:
        lins = [linear_models(u) for u in points]
    elif schedule == "oracle":
        if engine is None:
            from ..engine import load_turbofan
            engine = load_turbofan()
        lins = [ncl_linear(engine, model, u) for u in points]
    else:
        lins = eme_lins
    gain_fn = lqi_gains if method == "lqi" else pi_gains
    K = [gain_fn(lin, tau) for lin in lins]
    g_t4 = [limit_gain(lin, "T_t4", TAU_LIMIT["T_t4"]) for lin in lins]
    g_nhc = [limit_gain(lin, "n_HC", TAU_LIMIT["n_HC"]) for lin in lins]
    if schedule == "fixed":
        mid = N_GAIN_POINTS // 2
        K = [K[mid]] * N_GAIN_POINTS
        g_t4 = [g_t4[mid]] * N_GAIN_POINTS
        g_nhc = [g_nhc[mid]] * N_GAIN_POINTS
    sigma = [float(model.equilibrium(model.steady_alpha_for_inputs(u))["n_LC"]) for u in points]
    # the report: each point's gains on the EME's local model (what the design claims) and,
    # for the oracle, on the model it was designed on
    report_points = []
    for k, (p, lin) in enumerate(zip(pla_k, eme_lins)):
        entry = {"PLA": float(p), "n_LC": sigma[k],
                 "alpha": [float(a) for a in model.steady_alpha_for_inputs(points[k])],
                 "on_eme": local_report(lin, K[k], tau)}
        if lins is not eme_lins:
            entry["on_design_model"] = local_report(lins[k], K[k], tau)
        report_points.append(entry)
    min_damping = min(r["on_eme"]["min_damping"] for r in report_points)
    pm = [r["on_eme"]["margins"][c]["phase_margin_deg"] for r in report_points
          for c in ENGINE_INPUTS]
    pm = [x for x in pm if x is not None]
    report = {"points": report_points,
              "all_stable_on_eme": all(r["on_eme"]["max_real"] < 0 for r in report_points),
              "min_damping": min_damping,
              "min_phase_margin_deg": min(pm) if pm else None,
              "weights": {"Q": list(Q_STATES), "R": list(R_INPUTS)} if method == "lqi"
              else dict(PI_GAINS)}
    span = {n: model.scaling.span(n) for n in SCALED}
    lo = {n: model.scaling.ranges[n][0] for n in SCALED}
    limits = {"T_t4_max": float(lo["T_t4"] + LIMITS_N["T_t4_max"] * span["T_t4"]),
              "n_HC_max": float(lo["n_HC"] + LIMITS_N["n_HC_max"] * span["n_HC"]),
              "W_f": [float(lo["W_f"] + x * span["W_f"]) for x in LIMITS_N["W_f"]],
              "A_n": [float(lo["A_n"] + x * span["A_n"]) for x in LIMITS_N["A_n"]]}
    provenance = {"model": model.name, "method": method, "schedule": schedule,
                  "operating_line": {k: list(v) for k, v in LINES[line].items()},
                  "line": line,
                  "tau_limit_s": dict(TAU_LIMIT)}
    if linear_models is not None:
        provenance["design_models"] = "given (linear_models), not the schedule's own"
    if model_path is not None:
        provenance["model_file"] = str(model_path)
        provenance["model_sha256"] = file_sha256(model_path)
    sensors = dict(SENSOR_TAU_S)
    unknown = sorted(set(sensor_tau_s or {}) - set(sensors))
    if unknown:
        raise InputDataError(f"sensor time constant(s) for {', '.join(unknown)}; expected "
                             f"names among {', '.join(sensors)}")
    sensors.update({k: float(v) for k, v in (sensor_tau_s or {}).items()})
    data = {"format": "eme-cosim-controller", "format_version": FORMAT_VERSION,
            "name": f"{model.name}_{method}_{schedule}", "method": method,
            "schedule": schedule,
            "scaling": {n: [float(v) for v in model.scaling.ranges[n]] for n in SCALED},
            "units": {n: model.units.get(n, "1") for n in SCALED},
            "setpoints": setpoints,
            "gains": {"n_LC": sigma, "K": [k.tolist() for k in K], "g_T_t4": g_t4,
                      "g_n_HC": g_nhc, "states": list(GAIN_STATES)},
            "design_models": [{k: lin[k].tolist() for k in "ABCD"} for lin in lins],
            "limits": limits, "actuators": ACTUATORS, "anti_windup_tau_s": ANTI_WINDUP_TAU_S,
            "reference_tau_s": REFERENCE_TAU_S, "limit_bands": dict(LIMIT_BANDS_N),
            "sensor_tau_s": sensors,
            "report": report, "provenance": provenance}
    try:
        return Controller(data, source=f"designed controller {data['name']}")
    except ControllerFileError as exc:
        raise ControllerFileError([f"the design on model {model.name} is not usable: "
                                   + p for p in exc.problems]) from None
