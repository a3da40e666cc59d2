"""FMU fixtures: every FMU is built once per session into a temporary folder."""

import pathlib
import sys

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent))

from fmu_fixtures import (family_fmu_session, fmu_dir, ncl_fmu, preset_fmus,  # noqa: E402,F401
                          synthetic_fmu, synthetic_model_path)
