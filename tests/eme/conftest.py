"""Fixtures of the EME tests: the paper presets and a synthetic model with alpha = n_LC, A_n."""

import pathlib

import numpy as np
import pytest

from eme_cosim.eme.model import EMEModel
from eme_cosim.eme.polynomial import coefficient_names

PRESETS = pathlib.Path(__file__).resolve().parents[2] / "models" / "presets"


def load_preset(name):
    """Load ``models/presets/<name>.json``."""
    return EMEModel.load(PRESETS / f"{name}.json")


def nlc_an_model():
    """A synthetic stable EME model scheduled on (n_LC, A_n), order 2 (a third kind of alpha).

    W_fe rises monotonically with n_LC so the steady state of any input is unique.
    """
    names = lambda v: coefficient_names(v, 2, 2)  # noqa: E731  # k_00 k_01 k_02 k_10 k_11 k_20
    em = {
        "n_HC": dict(zip(names("n_HC"), [0.05, 0.02, 0.0, 0.8, 0.05, 0.1])),
        "W_f": dict(zip(names("W_f"), [0.02, -0.1, 0.03, 0.9, 0.04, 0.1])),
        "EPR": dict(zip(names("EPR"), [0.2, -0.3, 0.05, 0.6, 0.1, -0.05])),
    }
    dyn = {  # free variables n_HC (state 1) and W_f (input 1)
        "k_a11": -0.3, "k_a12": 0.1, "k_a13": -2.5,   # a11
        "k_b11": 0.2, "k_b12": 0.0, "k_b13": 1.6,     # b11
        "k_a31": 0.2, "k_a32": 0.05, "k_a33": 0.6,    # a21
        "k_b31": -0.1, "k_b32": 0.0, "k_b33": 0.3,    # b21
        "k_c11": 0.1, "k_c12": 0.0, "k_c13": 0.4,     # c11
        "k_d11": 0.05, "k_d12": 0.02, "k_d13": 0.2,   # d11
    }
    return EMEModel(states=["n_HC", "n_LC"], inputs=["W_f", "A_n"],
                    outputs=["n_HC", "n_LC", "EPR"], alpha=["n_LC", "A_n"], em_order=2,
                    em_coefficients=em, dynamic_coefficients=dyn,
                    domain={"n_LC": [0.0, 1.0], "A_n": [0.0, 1.0]},
                    steady_alpha=[[i / 4, j / 4] for i in range(5) for j in range(5)],
                    name="synthetic_nlc_an")


@pytest.fixture(scope="session")
def preset_nhc():
    return load_preset("paper_nhc_an")


@pytest.fixture(scope="session")
def preset_wf():
    return load_preset("paper_wf_an")


@pytest.fixture(params=["paper_nhc_an", "paper_wf_an", "synthetic_nlc_an"])
def any_model(request):
    """Each scheduling kind: state+input, inputs only, the other state+input."""
    if request.param == "synthetic_nlc_an":
        return nlc_an_model()
    return load_preset(request.param)


def grid(n=11):
    """``n x n`` points over the unit square, shape (n*n, 2)."""
    a, b = np.meshgrid(np.linspace(0, 1, n), np.linspace(0, 1, n), indexing="ij")
    return np.column_stack([a.ravel(), b.ravel()])
