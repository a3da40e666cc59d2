"""Fixtures of the harness tests: the FMU fixtures of tests/fmu, reused, and the toy FMUs."""

import pathlib
import sys

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parents[1] / "fmu"))
sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent))

from fmu_fixtures import (fmu_dir, ncl_fmu, preset_fmus, synthetic_fmu,  # noqa: E402,F401
                          synthetic_model_path)
from toy_fmus import toy_fmus  # noqa: E402,F401
