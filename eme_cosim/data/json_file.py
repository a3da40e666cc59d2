"""Reading a project data file (JSON) with errors that name the file and what it is."""

import json
import pathlib

from ..errors import ModelFileError


def read_json(path, what):
    """Parse the JSON file at *path*.

    Parameters
    ----------
    path : str or path-like
    what : str
        What the file is, for messages (e.g. ``"map file"``, ``"engine definition"``).

    Raises
    ------
    ModelFileError
        If the file cannot be read or is not valid JSON; the message names *what*, the path
        and the reason.
    """
    path = pathlib.Path(path)
    try:
        return json.loads(path.read_text())
    except OSError as exc:
        raise ModelFileError(f"{what} {path}: {exc.strerror}") from None
    except json.JSONDecodeError as exc:
        raise ModelFileError(f"{what} {path}: not valid JSON ({exc})") from None
