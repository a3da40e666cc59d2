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

import pathlib
import sys

ROOT = pathlib.Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT))

from eme_cosim.cli.regenerate import regenerate_models  # noqa: E402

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
    regenerate_models(COMMANDS, MODEL_FILES, pathlib.Path(__file__).resolve().parent,
                      "models/identified/generate_identified.py")


if __name__ == "__main__":
    main()
