"""Where the project's data lives (``models/``: maps, engine definition, presets, models).

The directory is ``$EME_COSIM_MODELS`` when set, else the ``models/`` folder beside the
``eme_cosim`` package (the repository layout; the Makefile installs the package editable).
FMU builders copy the files an FMU needs into its resources and pass that folder explicitly,
so nothing here is consulted inside an FMU.
"""

import os
import pathlib

from ..errors import InputDataError


def models_dir():
    """The ``models/`` directory as a :class:`pathlib.Path`.

    Raises
    ------
    InputDataError
        If the directory does not exist.
    """
    env = os.environ.get("EME_COSIM_MODELS")
    path = pathlib.Path(env) if env else pathlib.Path(__file__).resolve().parents[2] / "models"
    if not path.is_dir():
        raise InputDataError(f"models directory {path} does not exist; set EME_COSIM_MODELS "
                             f"to the folder holding maps/, engine/ and presets/")
    return path
