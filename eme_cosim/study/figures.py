"""Figures of the demo study that the harness does not draw (paper Figures 1-8, 10-12, 15,
17-18). Each function writes one PNG and returns its path; matplotlib runs headless (Agg).
"""

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

DPI = 110


def _save(fig, path):
    fig.tight_layout()
    fig.savefig(path, dpi=DPI)
    plt.close(fig)
    return path


def plot_steady_grid(wf_norm, an_norm, value_norm, name, path):
    """Paper Figures 2-4: a steady output against A_n, one line per W_f level.

    Parameters
    ----------
    wf_norm, an_norm, value_norm : array_like
        Normalised W_f, A_n and the output at every steady point of the grid.
    name : str
        Output name for the axis label.
    path : path-like
        PNG file to write.
    """
    wf_norm, an_norm, value_norm = (np.asarray(v, dtype=float)
                                    for v in (wf_norm, an_norm, value_norm))
    fig, ax = plt.subplots(figsize=(6.0, 4.0))
    levels = np.unique(np.round(wf_norm, 9))
    colours = plt.cm.viridis(np.linspace(0, 1, len(levels)))
    for level, colour in zip(levels, colours):
        sel = np.isclose(wf_norm, level)
        order = np.argsort(an_norm[sel])
        ax.plot(an_norm[sel][order], value_norm[sel][order], "o-", color=colour, ms=3,
                label=f"W_f={level:.3f}")
    ax.set_xlabel("A_n (normalised)")
    ax.set_ylabel(f"{name} (normalised)")
    n_levels = len(np.unique(np.round(an_norm, 9)))
    ax.set_title(f"Steady {name} on the {len(levels)} x {n_levels} input grid")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=6, ncol=2)
    return _save(fig, path)


def plot_input_path(time_s, wf_norm, an_norm, title, path):
    """Paper Figures 8 and 15: a path in the input plane and against time.

    Parameters
    ----------
    time_s : array_like
        Sample times [s].
    wf_norm, an_norm : array_like
        Normalised fuel flow and nozzle area at those times.
    title : str
        Figure title.
    path : path-like
        PNG file to write.
    """
    fig, (ax_plane, ax_time) = plt.subplots(1, 2, figsize=(9.0, 3.6))
    ax_plane.plot(wf_norm, an_norm, "-", lw=0.8)
    ax_plane.set_xlabel("W_f (normalised)")
    ax_plane.set_ylabel("A_n (normalised)")
    ax_plane.set_xlim(-0.05, 1.05)
    ax_plane.set_ylim(-0.05, 1.05)
    ax_plane.grid(alpha=0.3)
    ax_time.plot(time_s, wf_norm, label="W_f")
    ax_time.plot(time_s, an_norm, label="A_n")
    ax_time.set_xlabel("time [s]")
    ax_time.set_ylabel("normalised input")
    ax_time.grid(alpha=0.3)
    ax_time.legend(fontsize=8)
    fig.suptitle(title)
    return _save(fig, path)


def plot_em_fit(alpha1, alpha2, data, fitted, alpha_names, name, path):
    """Paper Figures 5-7 and 10-12: EM fit over the steady points and its absolute error.

    Parameters
    ----------
    alpha1, alpha2 : array_like
        Normalised scheduling variables at every steady point.
    data, fitted : array_like
        Steady value from the data and from the EM polynomial.
    alpha_names : sequence of str
        Names of the two scheduling variables.
    name : str
        The fitted quantity.
    path : path-like
    """
    alpha1, alpha2, data, fitted = (np.asarray(v, dtype=float)
                                    for v in (alpha1, alpha2, data, fitted))
    error = fitted - data
    fig = plt.figure(figsize=(10.0, 4.0))
    ax3d = fig.add_subplot(1, 2, 1, projection="3d")
    ax3d.scatter(alpha1, alpha2, data, c="k", s=8, label="NCL steady")
    ax3d.scatter(alpha1, alpha2, fitted, c="r", marker="*", s=14, label="EM fit")
    ax3d.set_xlabel(alpha_names[0])
    ax3d.set_ylabel(alpha_names[1])
    ax3d.set_zlabel(f"{name}_e")
    ax3d.legend(fontsize=7)
    ax_err = fig.add_subplot(1, 2, 2)
    sc = ax_err.scatter(alpha1, alpha2, c=error, cmap="coolwarm", s=40,
                        vmin=-np.max(np.abs(error)), vmax=np.max(np.abs(error)))
    fig.colorbar(sc, ax=ax_err, label="absolute error (normalised)")
    ax_err.set_xlabel(alpha_names[0])
    ax_err.set_ylabel(alpha_names[1])
    ax_err.set_title(f"{name}_e error: {error.min():+.4f} .. {error.max():+.4f}")
    return _save(fig, path)


def plot_eigenvalue_real_parts(real_parts, label, path):
    """Paper Figures 17-18: real parts of the eigenvalues of A(alpha) at every steady point.

    Parameters
    ----------
    real_parts : array_like, shape (n_points, n_states)
    label : str
        Model label for the title.
    path : path-like
    """
    real_parts = np.asarray(real_parts, dtype=float)
    fig, ax = plt.subplots(figsize=(6.0, 3.6))
    index = np.arange(1, real_parts.shape[0] + 1)
    for k in range(real_parts.shape[1]):
        ax.plot(index, real_parts[:, k], "o", ms=3, label=f"Re(lambda_{k + 1})")
    ax.axhline(0.0, color="k", lw=0.8)
    ax.set_xlabel("steady point")
    ax.set_ylabel("real part [1/s]")
    ax.set_title(f"Eigenvalues of A(alpha), {label}")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    return _save(fig, path)


def plot_eigenvalue_error_maps(maps, path):
    """Maps of the worst eigenvalue error over the input rectangle, one panel per
    (alpha, method), on one colour scale (the demo's method comparison, issue 9).

    Parameters
    ----------
    maps : dict
        ``{(alpha, method): [[W_f_norm, A_n_norm, relative error], ...]}``.
    path : path-like
        PNG file to write.
    """
    rows = sorted({a for a, _ in maps})
    cols = sorted({m for _, m in maps}, reverse=True)      # paper, then local
    top = max(100.0 * max(e for pts in maps.values() for _, _, e in pts), 10.0)
    fig, axes = plt.subplots(len(rows), len(cols), figsize=(4.2 * len(cols), 3.6 * len(rows)),
                             squeeze=False)
    for i, alpha in enumerate(rows):
        for j, method in enumerate(cols):
            ax = axes[i][j]
            pts = np.asarray(maps[(alpha, method)], dtype=float)
            sc = ax.scatter(pts[:, 0], pts[:, 1], c=100.0 * pts[:, 2], cmap="magma_r", vmin=0,
                            vmax=top, s=36, marker="s", edgecolors="none")
            bad = pts[:, 2] > 0.05
            ax.scatter(pts[bad, 0], pts[bad, 1], s=60, facecolors="none", edgecolors="tab:blue",
                       linewidths=0.8)
            ax.set_title(f"{method} method, alpha=({alpha}): worst {100 * pts[:, 2].max():.1f} %",
                         fontsize=9)
            ax.set_xlabel("W_f (normalised)")
            ax.set_ylabel("A_n (normalised)")
            fig.colorbar(sc, ax=ax, label="worst eigenvalue error [%]")
    return _save(fig, path)
