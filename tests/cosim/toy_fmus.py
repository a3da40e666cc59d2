"""Small third-party-like FMUs for the harness tests: other names, other units.

A "toy engine" has inputs ``Wf`` [kg/s] and ``A8`` [m2] and outputs ``N1``, ``N2`` (spool
speeds) and ``EPR``, each a first-order lag (time constant *tau*) towards a steady value
linear in the inputs, discretised exactly (so any communication step gives the same values
at the same times). Built with plain pythonfmu (no guard layer); pythonfmu writes no units,
so :func:`build_toy` adds them and their ``<UnitDefinitions>`` (with a ``<BaseUnit>`` only
where *definitions* gives one) to the modelDescription afterwards.
"""

import math
import zipfile
from xml.etree import ElementTree as ET

import pytest

#: Steady values in rad/s and 1: ``N = c0 + c1 Wf + c2 A8``.
STEADY = {"N1": (300.0, 400.0, -200.0), "N2": (800.0, 300.0, 100.0), "EPR": (1.0, 1.2, -1.5)}

SCRIPT = '''
import math
from pythonfmu import Fmi2Causality, Fmi2Slave, Real

STEADY = {steady!r}
TAU = {tau!r}
SCALE = {scale!r}
WF_SCALE = {wf_scale!r}


class {cls}(Fmi2Slave):
    description = "toy engine for the eme-cosim harness tests"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.Wf = 1.8
        self.A8 = 0.28
        self.N1 = self.N2 = self.EPR = 0.0
        self._x = None
        self.register_variable(Real("Wf", causality=Fmi2Causality.input))
        self.register_variable(Real("A8", causality=Fmi2Causality.input))
        for name in ("N1", "N2", "EPR"):
            self.register_variable(Real(name, causality=Fmi2Causality.output))

    def _steady(self):
        wf = self.Wf * WF_SCALE
        return {{k: c0 + c1 * wf + c2 * self.A8 for k, (c0, c1, c2) in STEADY.items()}}

    def _publish(self):
        self.N1 = self._x["N1"] * SCALE
        self.N2 = self._x["N2"] * SCALE
        self.EPR = self._x["EPR"]

    def exit_initialization_mode(self):
        self._x = self._steady()
        self._publish()

    def do_step(self, current_time, step_size):
        target = self._steady()
        keep = math.exp(-step_size / TAU)
        self._x = {{k: target[k] + (v - target[k]) * keep for k, v in self._x.items()}}
        self._publish()
        return True
'''


def build_toy(folder, name, tau=0.5, speed_unit="rad/s", scale=1.0, units=None,
              definitions="", wf_scale=1.0):
    """Build ``folder/<name>.fmu``; returns its path.

    Parameters
    ----------
    folder : pathlib.Path
        Where to build.
    name : str
        File stem, slave module and class name (distinct per FMU: pythonfmu issue 228).
    tau : float
        Time constant of every output [s].
    speed_unit : str
        Unit declared for N1 and N2.
    scale : float
        N1, N2 are the rad/s values times *scale* (e.g. ``60 / (2 pi)`` for rpm).
    units : dict, optional
        Units declared per variable (default Wf kg/s, A8 m2, N1/N2 *speed_unit*, EPR 1).
    definitions : str
        XML of ``<Unit>`` elements for ``<UnitDefinitions>`` (none when empty).
    wf_scale : float
        The steady values use ``Wf * wf_scale`` (e.g. 0.45359237 for an ``Wf`` in lb/s).
    """
    from pythonfmu.builder import FmuBuilder

    cls = "Toy" + "".join(part.capitalize() for part in name.split("_"))
    script = folder / f"{name}.py"
    script.write_text(SCRIPT.format(steady=STEADY, tau=tau, scale=scale, wf_scale=wf_scale, cls=cls))
    build = folder / f"build_{name}"
    build.mkdir()
    built = FmuBuilder.build_FMU(script, dest=build)
    units = units or {"Wf": "kg/s", "A8": "m2", "N1": speed_unit, "N2": speed_unit,
                      "EPR": "1"}
    target = folder / f"{name}.fmu"
    _rewrite(built, target, units, definitions)
    return target


def _rewrite(source, target, units, definitions):
    with zipfile.ZipFile(source) as zin:
        items = [(info, zin.read(info.filename)) for info in zin.infolist()]
    with zipfile.ZipFile(target, "w", zipfile.ZIP_DEFLATED) as zout:
        for info, data in items:
            if info.filename == "modelDescription.xml":
                data = _with_units(data, units, definitions)
            zout.writestr(info, data)


def _with_units(xml, units, definitions):
    root = ET.fromstring(xml)
    for sv in root.iter("ScalarVariable"):
        real = sv.find("Real")
        if real is not None and sv.get("name") in units:
            real.set("unit", units[sv.get("name")])
    # fmpy refuses a unit missing from <UnitDefinitions>: declare the others by name only
    # (no <BaseUnit>, so the harness takes them from its own table)
    block = ET.fromstring(f"<UnitDefinitions>{definitions}</UnitDefinitions>")
    declared = {u.get("name") for u in block}
    for unit in dict.fromkeys(units.values()):
        if unit not in declared:
            ET.SubElement(block, "Unit", name=unit)
    # schema order: ModelExchange, CoSimulation, UnitDefinitions, TypeDefinitions, ...
    position = max((k + 1 for k, child in enumerate(root)
                    if child.tag in ("ModelExchange", "CoSimulation")), default=0)
    root.insert(position, block)
    return ET.tostring(root, encoding="utf-8", xml_declaration=True)


def expected_outputs(time_s, wf, a8, tau):
    """The toy's outputs [rad/s, 1] at the grid times for held inputs (independent of the FMU).

    Row k is read before the step from ``time_s[k]``, i.e. after k steps from the steady start.
    """
    x = {k: c0 + c1 * wf[0] + c2 * a8[0] for k, (c0, c1, c2) in STEADY.items()}
    rows = {k: [] for k in STEADY}
    for k in range(len(time_s)):
        for name in STEADY:
            rows[name].append(x[name])
        if k + 1 < len(time_s):
            keep = math.exp(-(time_s[k + 1] - time_s[k]) / tau)
            x = {n: (STEADY[n][0] + STEADY[n][1] * wf[k] + STEADY[n][2] * a8[k])
                 + (v - (STEADY[n][0] + STEADY[n][1] * wf[k] + STEADY[n][2] * a8[k])) * keep
                 for n, v in x.items()}
    return rows


#: ``<Unit>`` of a unit no table knows, declared with its BaseUnit (1000 rpm).
KRPM = ('<Unit name="krpm"><BaseUnit rad="1" s="-1" factor="{:.17g}"/></Unit>'
        .format(1000 * 2 * math.pi / 60))
#: Name map of every toy onto the NCL/EME names.
TO_NCL = {"Wf": "W_f", "A8": "A_n", "N2": "n_HC", "N1": "n_LC"}
#: Name map of the toys' inputs onto the input table's columns.
INPUTS = {"Wf": "W_f", "A8": "A_n"}


def _toys(folder):
    return {
        "toy_a": build_toy(folder, "toy_a"),
        "toy_rpm": build_toy(folder, "toy_rpm", speed_unit="rpm", scale=60 / (2 * math.pi)),
        "toy_krpm": build_toy(folder, "toy_krpm", tau=0.8, speed_unit="krpm",
                              scale=60 / (2 * math.pi) / 1000, definitions=KRPM),
        "toy_lbs": build_toy(folder, "toy_lbs", wf_scale=0.45359237,
                             units={"Wf": "lb/s", "A8": "m2", "N1": "rad/s", "N2": "rad/s",
                                    "EPR": "1"}),
        "toy_kelvin": build_toy(folder, "toy_kelvin", units={"Wf": "kg/s", "A8": "m2",
                                                             "N1": "K", "N2": "rad/s",
                                                             "EPR": "1"}),
    }


@pytest.fixture(scope="session")
def toy_fmus(tmp_path_factory):
    """``{name: path}``: ``toy_a`` (rad/s, tau 0.5 s), ``toy_rpm`` (the same in rpm),
    ``toy_krpm`` (krpm declared with a BaseUnit, tau 0.8 s), ``toy_lbs`` (toy_a with
    its input Wf in lb/s), ``toy_kelvin`` (N1 in K)."""
    return _toys(tmp_path_factory.mktemp("toys"))
