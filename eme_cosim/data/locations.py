"""Where the project's data and FMU sources live (``models/`` and ``fmu_src/``).

The repository keeps both as top-level folders; a wheel carries them inside the package as
``eme_cosim/_bundled/models`` and ``eme_cosim/_bundled/fmu_src`` (setup.py copies them at
build time), found here with :mod:`importlib.resources`. An editable install from a clone has
no bundled copy and reads the clone's folders in place. ``$EME_COSIM_MODELS`` (and the
``--models-dir`` options) override the models folder.

FMU builders copy the files an FMU needs into its resources and pass that folder explicitly,
so nothing here is consulted inside an FMU.
"""

import importlib.resources
import os
import pathlib

from ..errors import InputDataError

#: Folder inside the package holding the bundled copies (setup.py ``BUNDLED`` is the same).
BUNDLED_FOLDER = "_bundled"

#: The top-level package (``eme_cosim``, or a vendored copy's unique name).
_PACKAGE = __name__.rsplit(".", 2)[0]


def resource_dir(name):
    """The shipped folder *name* (``"models"`` or ``"fmu_src"``) as a :class:`pathlib.Path`.

    The wheel's bundled copy when present, else the folder of that name beside the package
    (the repository layout of an editable install). The path may not exist (callers check
    and name it in their error); no exception here, since modules compute it at import.
    Only a package installed as files on disk has a usable copy (FMU building copies the
    files), which is how pip installs wheels.

    Parameters
    ----------
    name : str
        ``"models"`` or ``"fmu_src"``.
    """
    bundled = importlib.resources.files(_PACKAGE) / BUNDLED_FOLDER / name
    if isinstance(bundled, pathlib.Path) and bundled.is_dir():
        return bundled
    return pathlib.Path(__file__).resolve().parents[2] / name


def models_dir():
    """The ``models/`` directory as a :class:`pathlib.Path`.

    ``$EME_COSIM_MODELS`` when set, else :func:`resource_dir` ``("models")``.

    Raises
    ------
    InputDataError
        If the directory does not exist.
    """
    env = os.environ.get("EME_COSIM_MODELS")
    path = pathlib.Path(env) if env else resource_dir("models")
    if not path.is_dir():
        raise InputDataError(f"models directory {path} does not exist; set EME_COSIM_MODELS "
                             f"to the folder holding maps/, engine/ and presets/, or reinstall "
                             f"eme-cosim (its wheel carries the built-in models)")
    return path
