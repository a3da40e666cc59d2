"""Fixtures of the control tests: the control-design EME and a controller designed on it."""

import copy

import pytest

from eme_cosim.data.locations import models_dir
from eme_cosim.eme.model import EMEModel

pytest.importorskip("control")


@pytest.fixture(scope="session")
def control_model():
    return EMEModel.load(models_dir() / "control" / "ncl_wf_an_t4.json")


@pytest.fixture(scope="session")
def designed(control_model):
    from eme_cosim.control.design import design
    return design(control_model)


@pytest.fixture
def controller_dict(designed):
    return copy.deepcopy(designed.to_dict())
