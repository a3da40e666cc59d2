"""Settings of the EME steady-state search (:meth:`.model.EMEModel.steady_alpha_for_inputs`).

When alpha holds p states, the equilibrium for given inputs solves the p manifold equations
``u_j = u_je(alpha)`` of the free inputs by Newton's method from a grid of starts over the
margin-extended domain. These numbers are the one copy of that search's settings: the Python
model uses them, the Python FMU slave through the vendored copy of the model, and the native
FMU's C (``fmu_src/native/eme_model.c.in``) has them filled in by ``fmu/native_codegen.py``.

Runtime module: standard library only (vendored into FMUs).
"""

#: Newton tolerance on the largest manifold residual (normalised): an iteration stops below it.
STEADY_TOL = 1e-12
#: A converged point is a root when its residual is below ``STEADY_TOL * STEADY_ACCEPT``.
STEADY_ACCEPT = 100
#: Newton iterations from one start before the start is given up.
STEADY_MAX_ITER = 50
#: Starts per scheduling state: this many with one unknown, ...
STEADY_STARTS_1D = 11
#: ... and this many per axis (a full grid) with two or more.
STEADY_STARTS_PER_DIM = 5
#: Slack on the margin-extended domain when a root is checked to lie inside it (normalised).
STEADY_INSIDE_SLACK = 1e-12
#: Two roots are the same when ``|a - b| <= ROOT_ATOL + ROOT_RTOL |b|`` in every component
#: (``numpy.allclose``).
ROOT_ATOL = 1e-9
ROOT_RTOL = 1e-5
#: Floor on a Newton step component's size in the damping ratio (avoids a division by zero).
STEP_FLOOR = 1e-300


def starts_per_dim(n_unknown):
    """Number of grid starts per axis for *n_unknown* scheduling states (``n_unknown >= 1``)."""
    return STEADY_STARTS_1D if n_unknown == 1 else STEADY_STARTS_PER_DIM


def n_starts(n_unknown):
    """Number of Newton starts (grid points) for *n_unknown* scheduling states (1 for none)."""
    return starts_per_dim(n_unknown) ** n_unknown if n_unknown else 1
