"""Study file texts of the batch tests."""

SMALL = """
[study]
name = "small"
reference = "ref"
timeout = {timeout}

[fmus.ref]
fmu = "{ref}"

[fmus.cand]
fmu = "{cand}"

[scenarios.p3]
kind = "path"
path = "path3"
stop = {stop}

[scenarios.p12]
kind = "path"
path = "path12"
stop = {stop}

[axes.dt]
target = "cand.dt_max"
values = [0.005, 0.01]

[axes.scale]
target = "input.scale.W_f"
values = {scales}

[axes.noise]
target = "input.noise"
values = [0.0, 0.01]

[metrics]
outputs = ["n_HC", "n_LC", "EPR"]
compare = ["rmse", "r2", "max_abs"]
final = ["n_HC"]
peak = ["EPR"]

[outputs]
series = ["n_HC"]
"""
