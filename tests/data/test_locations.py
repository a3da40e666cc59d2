"""Where the built-in models and FMU sources are found: the checkout's folders here (the
editable install), ``$EME_COSIM_MODELS`` as override. The wheel's bundled copies are checked
end to end by tests/test_packaging.py."""

import pathlib

import pytest

from eme_cosim.data import locations
from eme_cosim.errors import InputDataError

REPO = pathlib.Path(__file__).resolve().parents[2]


def test_checkout_folders_without_a_bundled_copy(monkeypatch):
    monkeypatch.delenv("EME_COSIM_MODELS", raising=False)
    assert not (REPO / "eme_cosim" / locations.BUNDLED_FOLDER).exists()
    assert locations.resource_dir("models") == REPO / "models"
    assert locations.resource_dir("fmu_src") == REPO / "fmu_src"
    assert locations.models_dir() == REPO / "models"


def test_environment_variable_overrides_the_models_folder(tmp_path, monkeypatch):
    (tmp_path / "maps").mkdir()
    monkeypatch.setenv("EME_COSIM_MODELS", str(tmp_path))
    assert locations.models_dir() == tmp_path
    missing = tmp_path / "nowhere"
    monkeypatch.setenv("EME_COSIM_MODELS", str(missing))
    with pytest.raises(InputDataError, match=f"models directory {missing} does not exist; "
                                             f"set EME_COSIM_MODELS"):
        locations.models_dir()


def test_a_bundled_copy_wins_over_the_checkout(tmp_path, monkeypatch):
    """What a wheel install sees: ``<package>/_bundled/<name>`` found through importlib."""
    package = tmp_path / "locations_probe_pkg"
    (package / locations.BUNDLED_FOLDER / "models").mkdir(parents=True)
    (package / "__init__.py").write_text("")
    monkeypatch.setattr(locations, "_PACKAGE", "locations_probe_pkg")
    monkeypatch.syspath_prepend(str(tmp_path))
    assert locations.resource_dir("models") == package / locations.BUNDLED_FOLDER / "models"
    # a folder the package does not carry falls back to the checkout layout
    assert locations.resource_dir("fmu_src") == REPO / "fmu_src"
