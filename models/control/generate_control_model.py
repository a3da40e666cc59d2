"""Identify the control-design EMEs of the NCL engine, with T_t4 as an output (run from the root).

``python models/control/generate_control_model.py`` runs, in a temporary folder, exactly::

    eme-cosim ncl steady --out steady.csv
    eme-cosim paths path12 --out path12.in.csv
    eme-cosim ncl simulate --input path12.in.csv --out path12.csv
    eme-cosim identify --steady steady.csv --dynamic path12.csv --alpha W_f,A_n --outputs EPR,T_t4 --out ncl_wf_an_t4.json
    eme-cosim paths local-steps --out local.in.csv
    eme-cosim ncl simulate --input local.in.csv --out local.csv
    eme-cosim paths local-steps --segment 0.1,0.6,0.9,0.4 --out line.in.csv
    eme-cosim ncl simulate --input line.in.csv --out line.csv
    eme-cosim identify --steady steady.csv --dynamic local.csv --alpha W_f,A_n --outputs EPR,T_t4 --method local --dynamic-degree 3 --gradient-steps line.csv --out ncl_local_wf_an_t4.json

and copies the two model files here:

- ``ncl_wf_an_t4.json``: the paper's method (steady 10x10 grid + path12) as
  ``models/identified/ncl_wf_an.json``;
- ``ncl_local_wf_an_t4.json``: the local-model method (issue 9) on the local-steps design,
  dynamic degree 3, as ``models/identified/ncl_local_wf_an.json``: its completed Jacobians
  match the engine's to ~1-2 % (median), where the paper-method model puts the fast mode at
  about half the engine's rate; the controller benchmark designs on both. Its manifold is
  a Hermite fit (``--gradient-steps``): the steady values plus the local DC gains measured
  by small steps around 11 base points on the controller's default operating line
  (``--segment 0.1,0.6,0.9,0.4``, PLA 0, 0.1, .., 1: the design points; 181 s of engine
  time), order and weight chosen by held-out errors (order 8, weight 0.5): the slope
  dn_LC/dA_n at PLA 0.5 within 0.6 % of the engine's instead of 5.3 % (docs/control.md,
  "Where the epr-step coupling gap comes from").

Both have the turbine inlet temperature T_t4 [K] identified as a further output so that the
controller's T_t4 limit loop is designed on the EME (the controller knows nothing of the NCL),
and are scheduled on the inputs (W_f, A_n), so every point of the operating line has its
equilibrium in closed form. The provenance holds the data files' SHA-256 and these commands;
``tests/control/test_control_model.py`` checks that the committed files are what a fresh
identification gives.
"""

import pathlib
import sys

ROOT = pathlib.Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT))

from eme_cosim.cli.regenerate import regenerate_models  # noqa: E402

FILE = "ncl_wf_an_t4.json"
#: The controller's default operating line (control.design.LINES["default"], normalised
#: W_f = 0.1 + 0.8 PLA, A_n = 0.6 - 0.2 PLA) from PLA 0 to 1: where the local DC gains that
#: the manifold fits are measured (tests/control/test_control_model.py checks they agree).
LINE_SEGMENT = "0.1,0.6,0.9,0.4"
LOCAL_FILE = "ncl_local_wf_an_t4.json"
COMMANDS = [
    ["ncl", "steady", "--out", "steady.csv", "--quiet"],
    ["paths", "path12", "--out", "path12.in.csv"],
    ["ncl", "simulate", "--input", "path12.in.csv", "--out", "path12.csv", "--quiet"],
    ["identify", "--steady", "steady.csv", "--dynamic", "path12.csv", "--alpha", "W_f,A_n",
     "--outputs", "EPR,T_t4", "--out", FILE],
    ["paths", "local-steps", "--out", "local.in.csv"],
    ["ncl", "simulate", "--input", "local.in.csv", "--out", "local.csv", "--quiet"],
    ["paths", "local-steps", "--segment", LINE_SEGMENT, "--out", "line.in.csv"],
    ["ncl", "simulate", "--input", "line.in.csv", "--out", "line.csv", "--quiet"],
    ["identify", "--steady", "steady.csv", "--dynamic", "local.csv", "--alpha", "W_f,A_n",
     "--outputs", "EPR,T_t4", "--method", "local", "--dynamic-degree", "3",
     "--gradient-steps", "line.csv", "--out", LOCAL_FILE],
]


def main():
    """Regenerate ``ncl_wf_an_t4.json`` and ``ncl_local_wf_an_t4.json`` beside this script."""
    regenerate_models(COMMANDS, [FILE, LOCAL_FILE], pathlib.Path(__file__).resolve().parent,
                      "models/control/generate_control_model.py")


if __name__ == "__main__":
    main()
