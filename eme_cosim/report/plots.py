"""Figures in the paper's style (Figures 9, 13, 16): responses overlaid, absolute error below.

Every function writes PNG files with matplotlib's Agg backend (no display needed) and returns
their paths. Values are plotted as given (the harness passes normalised units).
"""

import pathlib

import numpy as np

#: Line styles: the reference solid black as the paper's NCL curves, candidates in colour.
REFERENCE_STYLE = {"color": "black", "linewidth": 1.4}
CANDIDATE_COLOURS = ("tab:red", "tab:blue", "tab:green", "tab:orange", "tab:purple",
                     "tab:brown")

#: Axis labels of the engine outputs (normalised).
LABELS = {"n_HC": "$n_{HC}$", "n_LC": "$n_{LC}$", "EPR": "$EPR$", "PR_C": "$PR_C$",
          "T_t4": "$T_{t4}$", "F_n": "$F_n$", "SM_fan": "$SM_{fan}$", "SM_HPC": "$SM_{HPC}$"}


def _save(plt, fig, path):
    """Lay out *fig*, write it to the PNG *path*, close it; returns the path."""
    fig.tight_layout()
    path = pathlib.Path(path)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def save_time_plot(plt, fig, ax, ylabel, path):
    """Finish a single-axes time history and write it: ``time [s]`` and *ylabel* as axis
    labels, a light grid, the legend; then laid out, written and closed.

    Parameters
    ----------
    plt : module
        ``matplotlib.pyplot`` (from :func:`pyplot`).
    fig : matplotlib.figure.Figure
        The figure of *ax*.
    ax : matplotlib.axes.Axes
        The axes with the curves (each with a label).
    ylabel : str
        Label of the value axis.
    path : path-like
        PNG to write.

    Returns
    -------
    pathlib.Path
    """
    ax.set_xlabel("time [s]")
    ax.set_ylabel(ylabel)
    ax.grid(True, alpha=0.3)
    ax.legend(loc="best", fontsize=8)
    return _save(plt, fig, path)

def pyplot():
    """``matplotlib.pyplot`` on the non-interactive Agg backend (files only, no display)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt


def plot_response(time_s, output, reference_name, reference, candidates, path):
    """One output: reference and candidates overlaid (top), ``candidate - reference`` below.

    Parameters
    ----------
    time_s : array_like
        Time [s].
    output : str
        Output name (for labels).
    reference_name : str
        Legend label of the reference.
    reference : array_like
        Reference values (normalised).
    candidates : mapping of str to array_like
        Candidate name -> values (normalised).
    path : path-like
        PNG to write.

    Returns
    -------
    pathlib.Path
    """
    plt = pyplot()
    fig, (top, bottom) = plt.subplots(2, 1, figsize=(7.0, 5.0), sharex=True,
                                      gridspec_kw={"height_ratios": [2, 1]})
    label = LABELS.get(output, output)
    top.plot(time_s, reference, label=f"{reference_name} (reference)", **REFERENCE_STYLE)
    for k, (name, values) in enumerate(candidates.items()):
        colour = CANDIDATE_COLOURS[k % len(CANDIDATE_COLOURS)]
        top.plot(time_s, values, "--", color=colour, linewidth=1.1, label=name)
        bottom.plot(time_s, np.asarray(values) - np.asarray(reference), color=colour,
                    linewidth=1.0, label=name)
    top.set_ylabel(f"{label} (normalised)")
    top.legend(loc="best", fontsize=8)
    top.grid(True, alpha=0.3)
    bottom.axhline(0.0, color="black", linewidth=0.6)
    bottom.set_ylabel("absolute error")
    bottom.set_xlabel("time [s]")
    bottom.grid(True, alpha=0.3)
    return _save(plt, fig, path)


def plot_inputs(time_s, inputs, path, units=None):
    """The input histories (physical units) as stacked panels.

    Parameters
    ----------
    time_s : array_like
        Time [s].
    inputs : mapping of str to array_like
        Input histories.
    path : path-like
        PNG to write.
    units : mapping of str to str, optional
        Unit of each input (default: ``W_f`` kg/s, ``A_n`` m²).

    Returns
    -------
    pathlib.Path
    """
    plt = pyplot()
    fig, axes = plt.subplots(len(inputs), 1, figsize=(7.0, 1.2 + 1.2 * len(inputs)),
                             sharex=True)
    units = units or {"W_f": "kg/s", "A_n": "m$^2$"}
    for ax, (name, values) in zip(np.atleast_1d(axes), inputs.items()):
        ax.plot(time_s, values, color="black", linewidth=1.2)
        ax.set_ylabel(f"{name} [{units.get(name, '') or '-'}]")
        ax.grid(True, alpha=0.3)
    np.atleast_1d(axes)[-1].set_xlabel("time [s]")
    return _save(plt, fig, path)


def plot_side_by_side(time_s, inputs, reference_name, reference, candidates, out_dir,
                      input_units=None):
    """Inputs figure and one figure per output compared (``plot_<output>.png``).

    Parameters
    ----------
    time_s : array_like
    inputs : mapping
        Physical input histories.
    reference_name : str
    reference : mapping of str to array_like
        Output -> normalised reference values.
    candidates : mapping of str to mapping
        Candidate -> (output -> normalised values).
    out_dir : path-like
    input_units : mapping of str to str, optional
        Units of the inputs (for the axis labels).

    Returns
    -------
    list of (str, pathlib.Path)
        ``(caption, path)`` in display order.
    """
    out_dir = pathlib.Path(out_dir)
    images = [("Inputs", plot_inputs(time_s, inputs, out_dir / "inputs.png", input_units))]
    for output, values in reference.items():
        shown = {name: outs[output] for name, outs in candidates.items() if output in outs}
        if not shown:
            continue
        path = plot_response(time_s, output, reference_name, values, shown,
                             out_dir / f"plot_{output}.png")
        images.append((f"{output}: responses (normalised) and absolute error", path))
    return images


def plot_band(time_s, output, reference_name, reference, lower, upper, candidates, path):
    """One output's tolerance band: the band shaded, reference and candidates, and every
    candidate sample outside the band marked.

    Parameters
    ----------
    time_s : array_like
        Time [s].
    output : str
        Output name (for labels).
    reference_name : str
        Legend label of the reference.
    reference, lower, upper : array_like
        Reference values and the band's limits (normalised).
    candidates : mapping of str to (array_like, array_like)
        Candidate name -> (values, boolean mask of the samples outside the band).
    path : path-like
        PNG to write.

    Returns
    -------
    pathlib.Path
    """
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(7.0, 3.8))
    time_s = np.asarray(time_s)
    ax.fill_between(time_s, lower, upper, color="0.85", label="tolerance band", step=None)
    ax.plot(time_s, reference, label=f"{reference_name} (reference)", **REFERENCE_STYLE)
    for k, (name, (values, outside)) in enumerate(candidates.items()):
        colour = CANDIDATE_COLOURS[k % len(CANDIDATE_COLOURS)]
        values, outside = np.asarray(values), np.asarray(outside, dtype=bool)
        ax.plot(time_s, values, "--", color=colour, linewidth=1.1,
                label=f"{name}: {int(outside.sum())} samples outside")
        if outside.any():
            ax.plot(time_s[outside], values[outside], "x", color=colour, markersize=4)
    ax.set_ylabel(f"{LABELS.get(output, output)} (normalised)")
    ax.set_xlabel("time [s]")
    ax.legend(loc="best", fontsize=8)
    ax.grid(True, alpha=0.3)
    return _save(plt, fig, path)


def plot_bands(time_s, reference_name, reference, candidates, bands, out_dir):
    """One band figure per compared output (``band_<output>.png``).

    Parameters
    ----------
    time_s : array_like
        Time [s].
    reference_name : str
        Legend label of the reference.
    reference : mapping of str to array_like
        Output -> normalised reference values.
    candidates : mapping of str to mapping
        Candidate -> (output -> normalised values).
    bands : mapping
        Output -> ``(lower, upper, {candidate: outside mask})``.
    out_dir : path-like
        Folder of the PNG files.

    Returns
    -------
    list of (str, pathlib.Path)
        ``(caption, path)`` in display order.
    """
    out_dir = pathlib.Path(out_dir)
    images = []
    for output, (lower, upper, outside) in bands.items():
        shown = {name: (candidates[name][output], mask) for name, mask in outside.items()}
        path = plot_band(time_s, output, reference_name, reference[output], lower, upper,
                         shown, out_dir / f"band_{output}.png")
        images.append((f"{output}: tolerance band around the reference (normalised), "
                       f"samples outside marked", path))
    return images
