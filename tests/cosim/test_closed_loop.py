"""The closed-loop master on synthetic linear plants with known responses."""

import numpy as np
import pytest
from scipy.linalg import expm

from eme_cosim.control.scenarios import Scenario
from eme_cosim.cosim.closed_loop import LawController, run_closed_loop, scenario_metrics

pytest.importorskip("control")


@pytest.fixture(scope="module")
def control_model():
    from eme_cosim.data.locations import models_dir
    from eme_cosim.eme.model import EMEModel
    return EMEModel.load(models_dir() / "control" / "ncl_wf_an_t4.json")


@pytest.fixture(scope="module")
def designed(control_model):
    from eme_cosim.control.design import design
    return design(control_model)


class LinearPlant:
    """x' = A (x - x0) + B (u - u0), y = [x, y0 + C (x - x0) + D (u - u0)]; exact ZOH steps.

    In initialization mode its outputs are those of the steady state of the inputs set.
    """

    outputs = ["n_HC", "n_LC", "EPR", "T_t4"]
    inputs = ["W_f", "A_n"]

    def __init__(self, A, B, C, D, x0, u0, y0):
        self.A, self.B, self.C, self.D = (np.asarray(m, dtype=float) for m in (A, B, C, D))
        self.x0, self.u0, self.y0 = (np.asarray(v, dtype=float) for v in (x0, u0, y0))
        self.u = self.u0.copy()
        self.x = self.x0.copy()
        self.init = False

    def enter_initialization(self, start_time_s, stop_time_s):
        self.init = True

    def exit_initialization(self):
        self.init = False

    def set(self, values):
        self.u = np.array([values["W_f"], values["A_n"]])
        if self.init:   # the steady state of the inputs
            self.x = self.x0 - np.linalg.solve(self.A, self.B @ (self.u - self.u0))

    def get(self, names):
        dx, du = self.x - self.x0, self.u - self.u0
        y = np.concatenate([self.x, self.y0 + self.C @ dx + self.D @ du])
        return [float(y[self.outputs.index(n)]) for n in names]

    def step(self, time_s, step_s):
        n = len(self.x)
        if getattr(self, "_h", None) != step_s:
            M = np.zeros((n + 2, n + 2))
            M[:n, :n], M[:n, n:] = self.A, self.B
            self._h, self._E = step_s, expm(M * step_s)
        E = self._E
        self.x = self.x0 + E[:n, :n] @ (self.x - self.x0) + E[:n, n:] @ (self.u - self.u0)


class ProportionalController:
    """u_{k+1} = u0 + k (r - n_LC_k) on W_f only, held: a scripted, delay-one controller."""

    def __init__(self, gain, u0, ref):
        self.gain, self.u0, self.ref = gain, np.array(u0, dtype=float), ref
        self.u = self.u0.copy()
        self.seen = []

    def initialise(self, inputs, W_f, A_n):
        self.u = np.array([W_f, A_n])

    def step(self, inputs, time_s, step_s):
        self.seen.append((time_s, inputs["n_LC"]))
        self.u = self.u0 + np.array([self.gain * (self.ref(time_s) - inputs["n_LC"]), 0.0])

    def outputs(self):
        return {"W_f": self.u[0], "A_n": self.u[1], "W_f_loop": 0, "n_LC_ref": 0.0,
                "EPR_ref": 0.0}


class FixedLaw:
    """The initialisation helpers of ControlLaw for the scripted controller."""

    def __init__(self, u_ref):
        self.u_ref = u_ref

    def _setpoints(self, pla, offset):
        self.refs = (0.0, 0.0)
        return {"n_LC": 0.0, "EPR": 0.0, "W_f": self.u_ref[0], "A_n": self.u_ref[1]}

    def _norm(self, name, v):
        return v

    def _phys(self, name, v):
        return v

    def _span(self, name):
        return 1.0


def test_master_timing_against_the_analytic_discrete_loop():
    """First-order plant n_LC' = (W_f - n_LC)/T, P-controller with the master's one-step
    delay: x_{k+1} = phi x_k + (1 - phi) u_k, u_{k+1} = g (r - x_k): a 2-state linear
    recursion whose closed form is the matrix power of its companion matrix."""
    T, g, h, r = 0.4, 1.5, 0.01, 1.0
    plant = LinearPlant(A=[[-1.0, 0.0], [0.0, -1.0 / T]], B=[[0.0, 0.0], [1.0 / T, 0.0]],
                        C=np.zeros((2, 2)), D=np.zeros((2, 2)), x0=[0.0, 0.0], u0=[0.0, 0.0],
                        y0=[0.0, 0.0])
    ctrl = ProportionalController(g, [0.0, 0.0], lambda t: r)
    scen = Scenario("burst")
    res = run_closed_loop(plant, ctrl, scen, step_s=h, law=FixedLaw([0.0, 0.0]))
    phi = np.exp(-h / T)
    M = np.array([[phi, 1 - phi], [-g, 0.0]])
    k = np.arange(len(res["table"]["time"]))
    z0 = np.array([0.0, 0.0])
    offset = np.array([0.0, g * r])
    # z_{k+1} = M z_k + offset, z_0 = 0  ->  z_k = (I - M)^-1 (I - M^k) offset
    inv = np.linalg.inv(np.eye(2) - M)
    expected = np.array([inv @ (np.eye(2) - np.linalg.matrix_power(M, int(j))) @ offset + 0 * z0
                         for j in k])
    np.testing.assert_allclose(res["table"]["n_LC"], expected[:, 0], rtol=0, atol=1e-9)
    np.testing.assert_allclose(res["table"]["W_f"], expected[:, 1], rtol=0, atol=1e-9)
    # the controller saw y_k at t_k (read after the plant's inputs were set), the plant the
    # commands of the previous step
    assert ctrl.seen[5][0] == pytest.approx(5 * h)
    assert ctrl.seen[5][1] == pytest.approx(expected[5, 0], abs=1e-12)


@pytest.fixture(scope="module")
def eme_linear_plant(control_model, designed):
    """The completed EME linear model at the mid point, in physical units."""
    from eme_cosim.control.design import eme_linear, line_inputs

    m = control_model
    u_n = line_inputs(0.5)
    lin = eme_linear(m, u_n)
    eq = m.equilibrium(m.steady_alpha_for_inputs(u_n))
    sx = np.array([m.scaling.span(n) for n in ("n_HC", "n_LC")])
    su = np.array([m.scaling.span(n) for n in ("W_f", "A_n")])
    sy = np.array([m.scaling.span(n) for n in ("EPR", "T_t4")])
    A = lin["A"] * sx[:, None] / sx[None, :]
    B = lin["B"] * sx[:, None] / su[None, :]
    Cy = np.array([lin["C_all"][n] for n in ("EPR", "T_t4")]) * sy[:, None] / sx[None, :]
    Dy = np.array([lin["D_all"][n] for n in ("EPR", "T_t4")]) * sy[:, None] / su[None, :]
    phys = {n: float(m.to_phys(n, eq[n])) for n in ("n_HC", "n_LC", "W_f", "A_n", "EPR", "T_t4")}
    return lambda: LinearPlant(A, B, Cy, Dy, [phys["n_HC"], phys["n_LC"]],
                               [phys["W_f"], phys["A_n"]], [phys["EPR"], phys["T_t4"]])


def test_law_on_the_linear_eme_starts_in_equilibrium_and_tracks_exactly(eme_linear_plant,
                                                                         designed):
    scen = Scenario("epr-step")      # constant PLA 0.5: the plant's own operating point
    scen.duration_s = scen.window_end_s = 30.0    # slowest pole -1.5 1/s: settled to round-off
    plant = eme_linear_plant()
    res = run_closed_loop(plant, LawController(designed, 0.01), scen)
    tab = res["table"]
    before = tab["time"] < 2.0
    # equilibrium start: nothing moves before the set-point step
    for name in ("n_LC", "EPR", "W_f", "A_n"):
        assert np.ptp(tab[name][before]) <= 1e-9 * abs(tab[name][0]), name
    # integral action: zero steady error on both outputs
    for name in ("n_LC", "EPR"):
        assert tab[name][-1] == pytest.approx(tab[f"{name}_ref"][-1], rel=1e-9), name
    met = scenario_metrics(res, scen, designed)
    assert met["outputs"]["EPR"]["overshoot_percent"] < 2.0
    assert met["outputs"]["n_LC"]["coupling_percent"] < 1.0
    assert met["limits"]["T_t4"]["seconds_over"] == 0.0
