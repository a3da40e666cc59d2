"""The example study of ``eme-cosim batch --example FILE``: documented, runs as written.

It compares the native FMU of the identified EME model shipped with eme-cosim
(``models/identified/ncl_wf_an.json``, exported on the fly) with the NCL turbofan FMU
(built on the fly) on 24 cases: two scenarios x input noise x fuel-flow scaling x the EME
FMU's internal step.
"""

from ..data.locations import models_dir

EXAMPLE = '''\
# eme-cosim batch study (TOML). Run:  eme-cosim batch {name} --out results/
# Relative paths start at this file's folder. Every key is documented in eme-cosim's
# docs/batch.md ("The study file"); an unknown key, a missing file or an empty axis is refused with the
# full list of problems before anything runs.

[study]
name = "EME vs NCL: noise, fuel-flow scaling and step"
step = 0.01          # communication step [s]
timeout = 300        # wall-time limit of one case [s]; a slower case is recorded as failed
reference = "ncl"    # metrics compare every other FMU with this one

# FMUs: `fmu = "file.fmu"` (ready FMU), `model = "model.json"` (an EME model exported on
# the fly: native = true for the C FMU, false for pythonfmu; dt = default dt_max), or
# `builtin = "ncl"` (the NCL turbofan FMU, built on the fly).
[fmus.ncl]
builtin = "ncl"

[fmus.eme]
model = "{model}"
native = true

# Scenarios: kind = "path" (a standard path: path1, path2, path12, pathnew, path3,
# path12-noise; dt = sample interval) or kind = "csv" (file = "inputs.csv" with columns
# time, W_f, A_n). `stop` cuts the scenario at that time [s].
[scenarios.staircase]
kind = "path"
path = "path12"
stop = 20.0

[scenarios.offdesign]
kind = "path"
path = "path3"
stop = 20.0

# Axes: the cases are every combination of the scenarios and the axes' values.
# target: "input.noise" (Gaussian noise, normalised units), "input.seed" (its seed),
# "input.scale.W_f" / "input.scale.A_n" (input factors), or "FMU.PARAMETER" (a Real
# parameter of an FMU: dt_max, an EME coefficient k_...).
# values = [...], range = {{start, stop, num}} or {{start, stop, step}}, or
# random = {{distribution = "uniform", low, high, draws, seed}} / {{"normal", mean, std, ...}}.
[axes.noise]
target = "input.noise"
values = [0.0, 0.01]

[axes.wf_scale]
target = "input.scale.W_f"
range = {{start = 0.98, stop = 1.02, num = 3}}

[axes.eme_dt]
target = "eme.dt_max"
values = [0.005, 0.01]

# Metrics per case: compare (vs the reference: sse, rmse, r2, max_abs, fit_percent, in
# normalised units) over `outputs`; final and peak values of the named outputs.
# map: the parameter map of index.html (axes x, y and a metric column).
[metrics]
outputs = ["n_HC", "n_LC", "EPR"]
compare = ["rmse", "r2", "max_abs"]
final = ["n_HC"]
peak = ["T_t4"]
map = {{x = "wf_scale", y = "noise", metric = "eme.n_HC.rmse"}}

# Outputs kept per case as time series (series/<case>.parquet): true for all, or a list.
[outputs]
series = ["n_HC"]
'''


def example_text(name="study.toml"):
    """The example study file's text (model path: the packaged identified model).

    Parameters
    ----------
    name : str
        The file name shown in its run instruction.

    Returns
    -------
    str
    """
    model = (models_dir() / "identified" / "ncl_wf_an.json").resolve()
    return EXAMPLE.format(name=name, model=str(model).replace("\\", "/"))
