"""Demo stage 1: the NCL data — steady grid (paper Figures 1-4) and dynamic paths
(Figures 8, 15)."""

import time

import numpy as np

from ..data.paths import standard_path
from ..data.table import write_table
from ..engine.grid import steady_grid
from .context import NCL_PATHS
from .figures import plot_input_path, plot_steady_grid

GRID_FIGURE_OUTPUTS = ("n_HC", "n_LC", "EPR")


def generate_ncl_data(run, engine):
    """Steady grid and path responses of *engine*; CSVs in ``data/``, figures in ``figures/``.

    Parameters
    ----------
    run : DemoRun
        The demo run (output folder, settings, progress, timings).
    engine : Turbofan
        The NCL engine.

    Returns
    -------
    dict
        ``{"steady": Table, "inputs": {path: Table}, "responses": {path: Table},
        "realtime_factor": {path: float}}``.
    """
    levels = run.settings.grid_levels
    with run.progress(levels * levels, "steady grid") as bar:
        steady = steady_grid(engine, levels, levels, progress=bar)
    write_table(run.path("data", "steady.csv"), steady)
    scaling = engine.scaling
    for name in GRID_FIGURE_OUTPUTS:
        run.figures[f"steady_{name}"] = plot_steady_grid(
            scaling.to_norm("W_f", steady["W_f"]), scaling.to_norm("A_n", steady["A_n"]),
            scaling.to_norm(name, steady[name]), name, run.path("figures", f"steady_{name}.png"))
    inputs, responses, rtf = {}, {}, {}
    for path_name in NCL_PATHS:
        table = standard_path(path_name)
        write_table(run.path("data", f"{path_name}_inputs.csv"), table)
        run.figures[f"path_{path_name}"] = plot_input_path(
            table["time"], scaling.to_norm("W_f", table["W_f"]),
            scaling.to_norm("A_n", table["A_n"]), f"Input path {path_name}",
            run.path("figures", f"path_{path_name}.png"))
        with run.progress(len(table["time"]), f"NCL {path_name}") as bar:
            start = time.perf_counter()
            response = engine.simulate(table["time"], table["W_f"], table["A_n"],
                                       dt_max_s=run.settings.ncl_dt_s, progress=bar)
            wall = time.perf_counter() - start
        rtf[path_name] = float(table["time"][-1] / wall)
        write_table(run.path("data", f"{path_name}_ncl.csv"), response)
        inputs[path_name], responses[path_name] = table, response
    summary = {"steady_points": int(len(steady["W_f"])),
               "T_t4_max_K": float(np.max(steady["T_t4"])),
               "SM_fan_min_percent": float(np.min(steady["SM_fan"])),
               "SM_HPC_min_percent": float(np.min(steady["SM_HPC"])),
               "ncl_realtime_factor": rtf}
    run.results["ncl"] = summary
    return {"steady": steady, "inputs": inputs, "responses": responses}
