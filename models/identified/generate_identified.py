"""Identify the EME models of the NCL engine (run from the repository root).

``python models/identified/generate_identified.py`` runs, in a temporary folder, exactly::

    eme-cosim ncl steady --out steady.csv
    eme-cosim paths path12 --out path12.in.csv
    eme-cosim ncl simulate --input path12.in.csv --out path12.csv
    eme-cosim identify --steady steady.csv --dynamic path12.csv --alpha n_HC,A_n --out ncl_nhc_an.json
    eme-cosim identify --steady steady.csv --dynamic path12.csv --alpha W_f,A_n --out ncl_wf_an.json
    eme-cosim paths local-steps --out local.in.csv
    eme-cosim ncl simulate --input local.in.csv --out local.csv
    eme-cosim identify --steady steady.csv --dynamic local.csv --alpha n_HC,A_n --method local --dynamic-degree 3 --out ncl_local_nhc_an.json
    eme-cosim identify --steady steady.csv --dynamic local.csv --alpha W_f,A_n --method local --dynamic-degree 3 --out ncl_local_wf_an.json

and copies the four model files here: the paper's two-step method on path12 (``ncl_*``) and
the local-model method (issue 9) on the local-steps design (``ncl_local_*``, dynamic degree 3,
the control-oriented ones: their completed Jacobians match the engine's). Their provenance holds the data files' SHA-256 and these
commands (the CSVs themselves are not committed: they are regenerated in ~1 min).
"""

import os
import pathlib
import shutil
import sys
import tempfile

ROOT = pathlib.Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT))

from eme_cosim.cli import main as cli  # noqa: E402
from eme_cosim.eme.model import EMEModel  # noqa: E402

COMMANDS = [
    ["ncl", "steady", "--out", "steady.csv", "--quiet"],
    ["paths", "path12", "--out", "path12.in.csv"],
    ["ncl", "simulate", "--input", "path12.in.csv", "--out", "path12.csv", "--quiet"],
    ["identify", "--steady", "steady.csv", "--dynamic", "path12.csv", "--alpha", "n_HC,A_n",
     "--out", "ncl_nhc_an.json"],
    ["identify", "--steady", "steady.csv", "--dynamic", "path12.csv", "--alpha", "W_f,A_n",
     "--out", "ncl_wf_an.json"],
    ["paths", "local-steps", "--out", "local.in.csv"],
    ["ncl", "simulate", "--input", "local.in.csv", "--out", "local.csv", "--quiet"],
    ["identify", "--steady", "steady.csv", "--dynamic", "local.csv", "--alpha", "n_HC,A_n",
     "--method", "local", "--dynamic-degree", "3", "--out", "ncl_local_nhc_an.json"],
    ["identify", "--steady", "steady.csv", "--dynamic", "local.csv", "--alpha", "W_f,A_n",
     "--method", "local", "--dynamic-degree", "3", "--out", "ncl_local_wf_an.json"],
]

#: The model files written (and copied beside this script).
MODEL_FILES = ("ncl_nhc_an.json", "ncl_wf_an.json", "ncl_local_nhc_an.json",
               "ncl_local_wf_an.json")


def main():
    """Regenerate :data:`MODEL_FILES` beside this script."""
    here = pathlib.Path(__file__).resolve().parent
    cwd = os.getcwd()
    with tempfile.TemporaryDirectory() as tmp:
        os.chdir(tmp)
        try:
            for argv in COMMANDS:
                if cli(argv) != 0:
                    raise SystemExit(f"command failed: eme-cosim {' '.join(argv)}")
            for name in MODEL_FILES:
                model = EMEModel.load(name)
                model.provenance["regenerate"] = [
                    "eme-cosim " + " ".join(a for a in argv if a != "--quiet")
                    for argv in COMMANDS]
                model.provenance["generator"] = "models/identified/generate_identified.py"
                model.save(name)
                shutil.copy(name, here / name)
        finally:
            os.chdir(cwd)


if __name__ == "__main__":
    main()
