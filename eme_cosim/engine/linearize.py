"""Finite-difference linearisation of the NCL engine at a steady point.

``x' = A dx + B du``, ``y = y0 + C dx + D du`` with states (n_HC, n_LC), inputs (W_f, A_n)
and outputs :data:`LIN_OUTPUTS`. Derivatives are central differences of the state
derivative (from the per-step match at perturbed speeds/inputs) and of the outputs, each
computed with step h and h/2; the two must agree (Richardson check) or the result is
rejected. Matches use a tighter tolerance (1e-12) than the transient so that the solver
error is negligible against the perturbation.
"""

import numpy as np

from ..errors import ConvergenceError
from .solver import BroydenNewton
from .turbofan import _MAX_STEP, INPUTS, MATCH_UNKNOWNS, STATES

LIN_OUTPUTS = ("EPR", "n_HC", "n_LC", "PR_C", "T_t4", "F_n", "SM_fan", "SM_HPC")

#: Largest allowed relative disagreement between the h and h/2 derivatives.
STEP_CHECK_TOL = 1e-3


class NclJacobian(dict):
    """The NCL's finite-difference linear model: a dict with keys ``A, B, C, D`` (physical
    units), ``A_norm`` ..., ``eigenvalues``, ``states``, ``inputs``, ``outputs`` (in
    :data:`LIN_OUTPUTS` order, EPR first), ``point`` and ``step_check``.

    Not the EME's :class:`eme_cosim.eme.model.LinearModel` (an object in normalised units
    whose outputs are the model's, states first); named apart so that the two are not
    confused."""


def _match(engine, solver, x_state, u):
    n_hc, n_lc = x_state
    w_f, a_n = u
    net = [0.0, 0.0]

    def fun(x):
        res, net_hp, net_lp, _ = engine.evaluate(x, w_f, a_n, n_hc, n_lc)
        net[0], net[1] = net_hp, net_lp
        return res

    x4, _, _ = solver.solve(fun, None, {"W_f": w_f, "A_n": a_n, "n_HC": n_hc, "n_LC": n_lc})
    xdot = [engine.hp_shaft.speed_derivative_net(n_hc, net[0]),
            engine.lp_shaft.speed_derivative_net(n_lc, net[1])]
    _, _, _, info = engine.evaluate(x4, w_f, a_n, n_hc, n_lc, full=True)
    values = engine.output_values(info, n_hc, n_lc)
    return np.array(xdot), np.array([values[k] for k in LIN_OUTPUTS])


def _jacobians(engine, x0, u0, steps_x, steps_u, x4_start):
    solver = BroydenNewton(4, tol=1e-12, max_step=_MAX_STEP[:4], names=MATCH_UNKNOWNS)
    cols_f, cols_g = [], []
    for j in range(4):
        solver.x = list(x4_start)
        dx = np.zeros(2)
        du = np.zeros(2)
        if j < 2:
            dx[j] = steps_x[j]
            h = steps_x[j]
        else:
            du[j - 2] = steps_u[j - 2]
            h = steps_u[j - 2]
        fp, gp = _match(engine, solver, x0 + dx, u0 + du)
        fm, gm = _match(engine, solver, x0 - dx, u0 - du)
        cols_f.append((fp - fm) / (2 * h))
        cols_g.append((gp - gm) / (2 * h))
    jf = np.column_stack(cols_f)
    jg = np.column_stack(cols_g)
    return jf[:, :2], jf[:, 2:], jg[:, :2], jg[:, 2:]


def linearize(engine, W_f, A_n, rel_step=1e-4):
    """Linear model of *engine* at the steady state of (W_f, A_n).

    Parameters
    ----------
    engine : Turbofan
    W_f, A_n : float
        Inputs of the steady point [kg/s, m²].
    rel_step : float
        Perturbation as a fraction of each variable's normalisation span (speeds: of the
        design speed).

    Returns
    -------
    NclJacobian

    Raises
    ------
    ConvergenceError
        When the derivatives with steps h and h/2 disagree by more than
        :data:`STEP_CHECK_TOL` (relative to the largest entry of each matrix).
    """
    op = engine.steady_state(W_f, A_n)
    x0 = np.array([op["n_HC"], op["n_LC"]])
    u0 = np.array([op.inputs["W_f"], op.inputs["A_n"]])
    sc = engine.scaling
    steps_x = rel_step * np.array([engine.hp_shaft.n_design, engine.lp_shaft.n_design])
    steps_u = rel_step * np.array([sc.span("W_f"), sc.span("A_n")])
    full = _jacobians(engine, x0, u0, steps_x, steps_u, op.unknowns[:4])
    half = _jacobians(engine, x0, u0, steps_x / 2, steps_u / 2, op.unknowns[:4])
    check = {}
    for name, m1, m2 in zip("ABCD", full, half):
        scale = max(np.max(np.abs(m1)), 1e-300)
        check[name] = float(np.max(np.abs(m1 - m2)) / scale)
    bad = {k: v for k, v in check.items() if v > STEP_CHECK_TOL}
    if bad:
        raise ConvergenceError(f"linearisation at W_f={W_f!r}, A_n={A_n!r}: derivatives with "
                               f"steps h and h/2 disagree by {bad} (relative); expected < "
                               f"{STEP_CHECK_TOL}", inputs={"W_f": W_f, "A_n": A_n})
    # Richardson extrapolation of the two central differences (error O(h^4))
    a, b, c, d = ((4.0 * m2 - m1) / 3.0 for m1, m2 in zip(full, half))
    sx = np.array([sc.span(s) if s in sc else 1.0 for s in STATES])
    su = np.array([sc.span(s) for s in INPUTS])
    sy = np.array([sc.span(y) if y in sc else 1.0 for y in LIN_OUTPUTS])
    a_n = a * sx[None, :] / sx[:, None]
    b_n = b * su[None, :] / sx[:, None]
    c_n = c * sx[None, :] / sy[:, None]
    d_n = d * su[None, :] / sy[:, None]
    eig = np.linalg.eigvals(a)
    return NclJacobian(A=a, B=b, C=c, D=d, A_norm=a_n, B_norm=b_n, C_norm=c_n, D_norm=d_n,
                       eigenvalues=eig, states=STATES, inputs=INPUTS, outputs=LIN_OUTPUTS,
                       point=op, step_check=check)
