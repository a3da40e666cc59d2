"""Regenerate committed model files by running eme-cosim commands in a temporary folder.

The generator scripts under ``models/`` (``models/identified/generate_identified.py``,
``models/control/generate_control_model.py``) list their commands and call
:func:`regenerate_models`; the model files record those commands in their provenance.
"""

import os
import pathlib
import shutil
import tempfile

from ..eme.model import EMEModel
from . import main as cli


def regenerate_models(commands, model_files, dest_dir, generator):
    """Run *commands* in a temporary folder and copy the *model_files* they wrote to *dest_dir*.

    Each model file gets ``provenance["regenerate"]`` (the commands, without ``--quiet``) and
    ``provenance["generator"]`` before it is saved and copied. The working directory is
    restored afterwards, also on failure.

    Parameters
    ----------
    commands : sequence of list of str
        eme-cosim argument lists, run in order.
    model_files : sequence of str
        Names of the EME model files the commands write (in the temporary folder).
    dest_dir : path-like
        Folder the model files are copied to.
    generator : str
        The generator script's path (recorded in the provenance).

    Raises
    ------
    SystemExit
        If a command does not exit with 0 (naming it).
    """
    dest_dir = pathlib.Path(dest_dir)
    cwd = os.getcwd()
    with tempfile.TemporaryDirectory() as tmp:
        os.chdir(tmp)
        try:
            for argv in commands:
                if cli(argv) != 0:
                    raise SystemExit(f"command failed: eme-cosim {' '.join(argv)}")
            for name in model_files:
                model = EMEModel.load(name)
                model.provenance["regenerate"] = [
                    "eme-cosim " + " ".join(a for a in argv if a != "--quiet")
                    for argv in commands]
                model.provenance["generator"] = generator
                model.save(name)
                shutil.copy(name, dest_dir / name)
        finally:
            os.chdir(cwd)
