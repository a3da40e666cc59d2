"""The envelope report: the engine's steady map over the flight envelope, as files and a plot.

``eme-cosim ncl envelope --out DIR`` writes into a fresh folder (atomically, see
:func:`eme_cosim.data.atomic.atomic_dir`):

- ``envelope.csv``: one row per converged steady point: H, Ma, dT_ISA, W_f, A_n, the
  corrected fuel flow and the outputs (physical units);
- ``envelope.json``: the envelope definition, the grid, per flight condition the number of
  converged points and the first failure, every non-converged point, the run time;
- ``envelope.png``: the envelope (box, ceiling and floor lines), the grid conditions coloured
  by the share of the scaled input rectangle that converged (the converged region), and the
  thrust span at each condition.
"""

import time

import numpy as np

from ..data.atomic import atomic_dir, write_json
from ..data.table import Table, write_table
from ..engine.ambient import ENVELOPE, mach_limits
from ..engine.envelope import ENVELOPE_COLUMNS, envelope_map, flight_grid
from ..report.plots import pyplot


def plot_envelope(table, summary, path, excluded=()):
    """Envelope plot: box and lines, conditions by converged share, thrust span.

    Parameters
    ----------
    table : Table
        :func:`~eme_cosim.engine.envelope.envelope_map` table.
    summary : list of dict
        Its per-condition summary.
    path : path-like
        PNG file to write.
    excluded : sequence of dict, optional
        Grid conditions outside the envelope (drawn as crosses).
    """
    plt = pyplot()
    fig, (ax, bx) = plt.subplots(1, 2, figsize=(10.0, 4.2))
    h = np.linspace(*ENVELOPE["H_m"], 121)
    lines = np.array([mach_limits(float(v)) for v in h])
    ax.fill_betweenx(h / 1e3, lines[:, 0], lines[:, 1], color="0.92", label="envelope")
    ax.plot(lines[:, 0], h / 1e3, "k-", lw=1, label="ceiling line (min Ma)")
    ax.plot(lines[:, 1], h / 1e3, "k--", lw=1, label="floor line (max Ma)")
    fc_h = np.array([s["flight_condition"]["H"] for s in summary])
    fc_m = np.array([s["flight_condition"]["Ma"] for s in summary])
    share = np.array([s["converged"] / s["points"] for s in summary])
    sc = ax.scatter(fc_m, fc_h / 1e3, c=share, cmap="RdYlGn", vmin=0.0, vmax=1.0, s=60,
                    edgecolors="k", zorder=3)
    if excluded:
        ax.plot([e["Ma"] for e in excluded], [e["H"] / 1e3 for e in excluded], "kx", ms=8,
                label="outside (static T < 200 K)")
    fig.colorbar(sc, ax=ax, label="converged share of the input rectangle")
    ax.set_xlabel("flight Mach number Ma")
    ax.set_ylabel("altitude H [km]")
    ax.set_title(f"converged region (dT_ISA = {summary[0]['flight_condition']['dT_ISA']:g} K)")
    ax.legend(loc="upper left", bbox_to_anchor=(0.0, 0.9), fontsize=7)  # outside the envelope
    f_n = table["F_n"] / 1e3
    for s_h in np.unique(fc_h):
        sel = table["H"] == s_h
        mas = np.unique(table["Ma"][sel])
        lo = [np.min(f_n[sel & (table["Ma"] == m)]) for m in mas]
        hi = [np.max(f_n[sel & (table["Ma"] == m)]) for m in mas]
        bx.fill_between(mas, lo, hi, alpha=0.3, label=f"H {s_h / 1e3:g} km")
    bx.set_xlabel("flight Mach number Ma")
    bx.set_ylabel("net thrust F_n [kN] (min..max over the inputs)")
    bx.set_title("thrust over the scaled input rectangle")
    bx.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def write_envelope_report(engine, out_dir, h_levels=5, ma_levels=5, wf_levels=10, an_levels=10,
                          dt_isa=0.0, progress=None, mapper=None):
    """Compute the envelope map and write the report folder *out_dir*.

    Parameters
    ----------
    engine : Turbofan
    out_dir : path-like
        Report folder (replaced atomically; only a folder this command wrote is replaced).
    h_levels, ma_levels : int
        Flight-condition grid (altitudes, Mach numbers per altitude).
    wf_levels, an_levels : int
        Input levels per condition.
    dt_isa : float
        ISA temperature offset [K].
    progress : object, optional
        Progress bar (one update per condition).
    mapper : callable, optional
        Computes the map in place of :func:`eme_cosim.engine.envelope.envelope_map`, with its
        arguments and results (``ncl envelope --scheduler``: the batch machinery).

    Returns
    -------
    dict
        The ``envelope.json`` content.
    """
    conditions, excluded = flight_grid(h_levels, ma_levels, dt_isa)
    t0 = time.perf_counter()
    table, summary = (mapper or envelope_map)(engine, conditions, wf_levels, an_levels,
                                              progress)
    seconds = time.perf_counter() - t0
    ok = table["converged"] == 1.0
    failed = [{c: float(table[c][i]) for c in ("H", "Ma", "dT_ISA", "W_f", "A_n")}
              for i in np.flatnonzero(~ok)]
    converged = Table((c, table[c][ok]) for c in ENVELOPE_COLUMNS if c != "converged")
    doc = {"description": "steady map of the reference turbofan over the flight envelope "
                          "(eme-cosim ncl envelope)",
           "envelope": ENVELOPE,
           "grid": {"h_levels": h_levels, "ma_levels": ma_levels, "wf_levels": wf_levels,
                    "an_levels": an_levels, "dT_ISA": dt_isa,
                    "inputs": "the paper's input rectangle with W_f scaled by delta sqrt(theta) "
                              "of the engine face relative to SLS (corrected fuel flow)"},
           "points": int(table.n_rows), "converged": int(np.sum(ok)),
           "conditions": summary, "excluded_conditions": excluded,
           "not_converged": failed, "seconds": seconds}
    with atomic_dir(out_dir, "envelope") as work:
        write_table(work / "envelope.csv", converged)
        write_json(work / "envelope.json", doc)
        plot_envelope(converged, summary, work / "envelope.png", excluded)
    return doc


def write_eme_envelope_report(engine, out_dir, corrected, family, h_levels=5, ma_levels=5,
                              levels=5, climb_s=300.0, progress=None, fmus=True):
    """``eme-cosim envelope --out DIR``: how corrected EME models carry over the envelope.

    Writes into a fresh folder (atomically):

    - ``envelope.png``: the envelope and the converged region of the NCL at the grid
      conditions (as ``ncl envelope``);
    - ``error_maps.png``: steady manifold max error (normalised by the SLS ranges, corrected
      units) of the corrected SLS EME and of the envelope family at every grid condition;
    - ``climb.png`` / ``climb.csv``: a climb (:func:`~eme_cosim.study.family.climb_profile`)
      run side by side as FMUs through the harness (:func:`climb_as_fmus`: the NCL FMU
      exported with flight inputs, the family FMU and the corrected SLS model's FMU), or
      in process with ``fmus=False``;
    - ``envelope_eme.json``: every number of the plots, the climb RMSEs and the run time.

    Parameters
    ----------
    engine : Turbofan
    out_dir : path-like
    corrected : EMEModel
        A corrected model (e.g. ``models/envelope/ncl_nhc_an_corrected.json``).
    family : EMEFamily
    h_levels, ma_levels : int
        The envelope grid (as ``ncl envelope``).
    levels : int
        Input levels per axis of the steady error (``levels x levels`` points).
    climb_s : float
        Climb duration [s].
    progress : object, optional
        Progress bar, one update per condition and one per 100 climb rows.
    fmus : bool
        Run the climb as FMUs through the harness (default), else in process.

    Returns
    -------
    dict
        The ``envelope_eme.json`` content.
    """
    from . import family as F

    t0 = time.perf_counter()
    conditions, excluded = flight_grid(h_levels, ma_levels)
    table, summary = envelope_map(engine, conditions, levels, levels)
    rows = []
    for fc in conditions:
        row = {"flight_condition": fc.as_dict()}
        for label, model_at in (("corrected_sls", lambda *c: corrected),
                                ("family", family.model_at)):
            row[label] = F.steady_errors(engine, fc, model_at, levels, levels)
        rows.append(row)
        if progress is not None:
            progress.update(1)
    climb_in = F.climb_profile(climb_s)
    if fmus:
        climb_in, ncl, eme, sls, fmu_doc = climb_as_fmus(climb_in, corrected, family)
    else:
        ncl = F.ncl_climb(engine, climb_in)
        eme = family.simulate(climb_in)
        sls = corrected.simulate(climb_in)
        fmu_doc = None
    climb = {"family": F.rmse_normalised(engine, climb_in, eme, ncl),
             "corrected_sls": F.rmse_normalised(engine, climb_in, sls, ncl)}
    doc = {"description": "corrected EME models over the flight envelope vs the NCL "
                          "(eme-cosim envelope)",
           "errors": "steady max |EME - NCL| over the scaled input rectangle and climb RMSE, "
                     "corrected units, normalised by the SLS output ranges",
           "grid": {"h_levels": h_levels, "ma_levels": ma_levels, "input_levels": levels},
           "conditions": rows, "excluded_conditions": excluded,
           "worst_steady": {k: max(r[k]["max"] for r in rows)
                            for k in ("corrected_sls", "family")},
           "climb": {"duration_s": climb_s, "rmse": climb, "fmus": fmu_doc},
           "models": {"corrected_sls": corrected.name, "family": family.name},
           "seconds": time.perf_counter() - t0}
    with atomic_dir(out_dir, "envelope") as work:
        plot_envelope(Table((c, table[c][table["converged"] == 1.0]) for c in ENVELOPE_COLUMNS
                            if c != "converged"), summary, work / "envelope.png", excluded)
        _plot_error_maps(rows, work / "error_maps.png")
        out = Table((c, climb_in[c]) for c in climb_in)
        for n in F.OUTPUTS:
            out[f"{n}_ncl"] = ncl[n]
            out[f"{n}_family"] = eme[n]
            out[f"{n}_corrected_sls"] = sls[n]
        write_table(work / "climb.csv", out)
        _plot_climb(out, work / "climb.png")
        write_json(work / "envelope_eme.json", doc)
    return doc


def climb_as_fmus(climb_in, corrected, family, step_s=None):
    """The climb run side by side as FMUs through the harness (:func:`eme_cosim.cosim.api.
    validate`): reference the NCL FMU with ``H``, ``Ma``, ``dT_ISA`` as inputs
    (``export-ncl --flight-inputs``), candidates the family FMU and the corrected SLS model's
    FMU (``export``, :func:`eme_cosim.fmu.pythonfmu_build.build_flight_fmu`), built in a
    scratch folder.

    Parameters
    ----------
    climb_in : Table
        ``time, W_f, A_n, H, Ma, dT_ISA`` (:func:`eme_cosim.study.family.climb_profile`).
    corrected : EMEModel
        The corrected model.
    family : EMEFamily
        The envelope family.
    step_s : float, optional
        Communication step [s] (default the climb's row interval).

    Returns
    -------
    tuple
        ``(grid inputs, ncl, family, corrected, doc)``: the inputs at the communication points
        (a Table), the three FMUs' outputs there (Tables) and a dict of the FMUs' names, wall
        times and real-time factors.
    """
    import tempfile
    import pathlib

    from ..cosim.api import validate
    from ..fmu.pythonfmu_build import build_flight_fmu, build_ncl_fmu
    from . import family as F

    t = np.asarray(climb_in["time"], dtype=float)
    step = float(t[1] - t[0]) if step_s is None else float(step_s)
    with tempfile.TemporaryDirectory(prefix="emecosim_climb_") as tmp:
        tmp = pathlib.Path(tmp)
        corrected.save(tmp / "corrected.json")
        family.save(tmp / "family.json")
        ncl_fmu = build_ncl_fmu(tmp / "NCL.fmu", dt_s=0.01, flight_inputs=True).path
        fam_fmu = build_flight_fmu(tmp / "family.json", tmp / "family.fmu").path
        sls_fmu = build_flight_fmu(tmp / "corrected.json", tmp / "corrected.fmu").path
        run = validate(ncl_fmu, [fam_fmu, sls_fmu], climb_in, step_s=step,
                       outputs=list(F.OUTPUTS)).result
    grid = Table(time=run.time_s)
    for c in climb_in:
        if c != "time":
            grid[c] = run.inputs[c]
    ncl, eme, sls = (Table((n, np.asarray(r.outputs[n], dtype=float)) for n in F.OUTPUTS)
                     for r in (run.reference, *run.candidates))
    doc = {r.name: {"wall_s": r.wall_s, "realtime_factor": r.realtime_factor}
           for r in (run.reference, *run.candidates)}
    doc = {"harness": "eme_cosim.cosim.api.validate", "step_s": step, "runs": doc,
           "reference": run.reference.name,
           "candidates": [r.name for r in run.candidates]}
    return grid, ncl, eme, sls, doc


def _plot_error_maps(rows, path):
    plt = pyplot()
    from matplotlib.colors import LogNorm
    fig, axes = plt.subplots(1, 2, figsize=(10.0, 4.2), sharey=True)
    h = np.linspace(*ENVELOPE["H_m"], 121)
    lines = np.array([mach_limits(float(v)) for v in h])
    ma = [r["flight_condition"]["Ma"] for r in rows]
    hh = [r["flight_condition"]["H"] / 1e3 for r in rows]
    for ax, key, title in ((axes[0], "corrected_sls", "corrected SLS EME"),
                           (axes[1], "family", "envelope family")):
        err = [r[key]["max"] for r in rows]
        ax.fill_betweenx(h / 1e3, lines[:, 0], lines[:, 1], color="0.92")
        sc = ax.scatter(ma, hh, c=err, cmap="viridis_r", s=80, edgecolors="k",
                        norm=LogNorm(vmin=1e-3, vmax=0.3))
        for x, y, e in zip(ma, hh, err):
            ax.annotate(f"{e:.3f}", (x, y), textcoords="offset points", xytext=(0, 7),
                        ha="center", fontsize=6)
        ax.set_title(f"{title}: worst {max(err):.3f}", fontsize=10)
        ax.set_xlabel("flight Mach number Ma")
    axes[0].set_ylabel("altitude H [km]")
    fig.subplots_adjust(left=0.07, right=0.86, bottom=0.13, top=0.9, wspace=0.08)
    fig.colorbar(sc, cax=fig.add_axes([0.88, 0.13, 0.02, 0.77]),
                 label="normalised steady max error (log)")
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _plot_climb(table, path):
    plt = pyplot()
    fig, axes = plt.subplots(4, 1, figsize=(9.0, 9.0), sharex=True)
    t = table["time"]
    axes[0].plot(t, table["H"] / 1e3, label="H [km]")
    axes[0].plot(t, table["Ma"] * 10, label="Ma x 10")
    axes[0].plot(t, table["W_f"], label="W_f [kg/s]")
    axes[0].legend(fontsize=7)
    for ax, n in zip(axes[1:], ("n_HC", "n_LC", "EPR")):
        ax.plot(t, table[f"{n}_ncl"], "k-", lw=1.2, label="NCL")
        ax.plot(t, table[f"{n}_family"], "r--", lw=1.0, label="family EME")
        ax.plot(t, table[f"{n}_corrected_sls"], "b:", lw=1.0, label="corrected SLS EME")
        ax.set_ylabel(n)
        ax.legend(fontsize=7)
    axes[-1].set_xlabel("time [s]")
    axes[0].set_title("climb 0 -> 10 km, Ma 0.2 -> 0.8: NCL vs EME")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
