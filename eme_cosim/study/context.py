"""Settings, output folders and bookkeeping shared by the stages of the demo study."""

import dataclasses
import pathlib
import time

from ..cosim.report import json_safe
from ..data.atomic import write_json
from ..progress import Progress, stage

#: The identification cases of the paper's Table 3: (identification path, alpha).
TABLE3_CASES = (("path12", "n_HC,A_n"), ("pathnew", "n_HC,A_n"),
                ("path12-noise", "n_HC,A_n"), ("path12", "W_f,A_n"))

#: The dynamic paths the NCL engine is run on.
NCL_PATHS = ("path12", "pathnew", "path3", "path12-noise")

#: Sub-folders of the output directory.
SUBDIRS = ("data", "models", "figures", "fmus", "cosim")


@dataclasses.dataclass
class DemoSettings:
    """What the demo computes.

    Attributes
    ----------
    out_dir : pathlib.Path
        Output folder: built in a temporary sibling folder and renamed to this path when the
        whole run succeeded (see :func:`eme_cosim.data.atomic.atomic_dir`).
    fast : bool
        Reduced run for the end-to-end test: coarser steady grid, shorter harness path,
        fewer Jacobian points.
    quiet : bool
        No progress display.
    grid_levels : int
        Levels per input of the steady grid (paper: 10).
    ncl_dt_s : float
        Largest internal step of the NCL transient [s].
    jacobian_points : int
        Steady points at which NCL and EME Jacobians are compared.
    """

    out_dir: pathlib.Path
    fast: bool = False
    quiet: bool = False
    grid_levels: int = 10
    ncl_dt_s: float = 0.01
    jacobian_points: int = 5

    @classmethod
    def create(cls, out_dir, fast=False, quiet=False):
        """Settings for a full run, or the reduced one with *fast*."""
        if fast:
            return cls(pathlib.Path(out_dir), fast=True, quiet=quiet, grid_levels=6,
                       jacobian_points=2)
        return cls(pathlib.Path(out_dir), quiet=quiet)


class DemoRun:
    """Output folders, stage timings and the results every stage adds.

    Parameters
    ----------
    settings : DemoSettings
    work_dir : path-like
        The fresh, empty folder the run writes into (the temporary sibling of
        ``settings.out_dir`` that replaces it on success); nothing stale can be reused.
    """

    def __init__(self, settings, work_dir):
        self.settings = settings
        self.out = pathlib.Path(work_dir)
        self.results = {}
        self.timings_s = {}
        self.figures = {}
        for name in SUBDIRS:
            (self.out / name).mkdir()

    def path(self, subdir, name):
        """``out/subdir/name`` as a Path.

        Parameters
        ----------
        subdir : str
            Sub-folder of the output folder (created if missing).
        name : str
            File name.
        """
        return self.out / subdir / name

    def progress(self, total, label):
        """A progress bar honouring ``--quiet``.

        Parameters
        ----------
        total : int
            Number of items.
        label : str
            Shown before the bar.
        """
        return Progress(total, label=label, quiet=self.settings.quiet)

    def run_stage(self, number, title, function, *args):
        """Run one stage, print its heading, record its wall time; return its result.

        Parameters
        ----------
        number : int
            Stage number (in the heading and the timing table).
        title : str
            Stage title.
        function : callable
            The stage; called as ``function(*args)``.
        *args
            Its arguments.
        """
        stage(f"[{number}/7] {title}", quiet=self.settings.quiet)
        start = time.perf_counter()
        result = function(self, *args)
        self.timings_s[title] = time.perf_counter() - start
        return result

    def write_json(self, name, data):
        """Write ``out/name`` as indented standard JSON (atomically, finite numbers only).

        Parameters
        ----------
        name : str
            File name inside the output folder.
        data : object
            JSON-compatible data (numpy values are converted).
        """
        path = self.out / name
        write_json(path, json_safe(data), indent=2)
        return path
