"""Identify the control-design EME of the NCL engine, with T_t4 as an output (run from the root).

``python models/control/generate_control_model.py`` runs, in a temporary folder, exactly::

    eme-cosim ncl steady --out steady.csv
    eme-cosim paths path12 --out path12.in.csv
    eme-cosim ncl simulate --input path12.in.csv --out path12.csv
    eme-cosim identify --steady steady.csv --dynamic path12.csv --alpha W_f,A_n --outputs EPR,T_t4 --out ncl_wf_an_t4.json

and copies the model file here. It is the paper's method (steady 10x10 grid + path12) as
``models/identified/ncl_wf_an.json``, with the turbine inlet temperature T_t4 [K] identified
as a further output so that the controller's T_t4 limit loop is designed on the EME (the
controller knows nothing of the NCL). Scheduled on the inputs (W_f, A_n), so every point of the
operating line has its equilibrium in closed form. The provenance holds the data files' SHA-256
and these commands; ``tests/control/test_control_model.py`` checks that the committed file is
what a fresh identification gives.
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

FILE = "ncl_wf_an_t4.json"
COMMANDS = [
    ["ncl", "steady", "--out", "steady.csv", "--quiet"],
    ["paths", "path12", "--out", "path12.in.csv"],
    ["ncl", "simulate", "--input", "path12.in.csv", "--out", "path12.csv", "--quiet"],
    ["identify", "--steady", "steady.csv", "--dynamic", "path12.csv", "--alpha", "W_f,A_n",
     "--outputs", "EPR,T_t4", "--out", FILE],
]


def main():
    """Regenerate ``ncl_wf_an_t4.json`` beside this script."""
    here = pathlib.Path(__file__).resolve().parent
    cwd = os.getcwd()
    with tempfile.TemporaryDirectory() as tmp:
        os.chdir(tmp)
        try:
            for argv in COMMANDS:
                if cli(argv) != 0:
                    raise SystemExit(f"command failed: eme-cosim {' '.join(argv)}")
            model = EMEModel.load(FILE)
            model.provenance["regenerate"] = [
                "eme-cosim " + " ".join(a for a in argv if a != "--quiet") for argv in COMMANDS]
            model.provenance["generator"] = "models/control/generate_control_model.py"
            model.save(FILE)
            shutil.copy(FILE, here / FILE)
        finally:
            os.chdir(cwd)


if __name__ == "__main__":
    main()
