"""Ground-truth check of an EME model's completed linear models against the NCL engine's.

At each steady point (given by its inputs W_f, A_n) the engine's finite-difference linear
model (``engine.linearize``) is compared with the EME model's Property-2 completion at the
engine's own equilibrium alpha. Both are expressed in the engine's normalisation (the model's
matrices are rescaled when its normalisation differs, :func:`rescaler`).

Figures per point:

- the eigenvalues of both ``A`` matrices, paired by :func:`pair_eigenvalues`, and the
  relative error of each pair ``|lambda_eme - lambda_ncl| / |lambda_ncl|``;
- for ``A``, ``B``, ``C`` and ``D`` (rows of the model's outputs that are not states: a state
  output is the state itself on both sides), the relative error
  ``|e - n| / |n|`` of every entry whose engine value is at least :data:`ENTRY_FLOOR` times the
  matrix's largest magnitude (smaller entries make relative figures meaningless; they are
  excluded and counted), with the max and median per matrix.

The summary gives, per eigenvalue rank and per matrix, the max and median over all points and
the fraction of points with every eigenvalue within :data:`EIG_WITHIN`.
"""

import itertools

import numpy as np

from ..data.scaling import PAPER_INPUT_RANGES

#: Entries below this fraction of their matrix's largest |entry| (engine side) are excluded
#: from the relative entry errors.
ENTRY_FLOOR = 0.10
#: Eigenvalue relative error counted as "within" in the summary.
EIG_WITHIN = 0.05
#: Largest state count for which eigenvalues are paired by exhaustive search.
MAX_EXHAUSTIVE = 7


def default_points(input_ranges=None, levels=10):
    """The steady grid (``levels x levels``) plus its ``(levels-1)^2`` cell midpoints.

    Parameters
    ----------
    input_ranges : mapping, optional
        ``{"W_f": (lo, hi), "A_n": (lo, hi)}``; the paper's ranges by default.
    levels : int
        Grid levels per input.

    Returns
    -------
    list of tuple
        ``(W_f, A_n, kind)`` with kind ``"grid"`` or ``"midpoint"``.
    """
    ranges = input_ranges or PAPER_INPUT_RANGES
    wf = np.linspace(*ranges["W_f"], levels)
    an = np.linspace(*ranges["A_n"], levels)
    points = [(float(w), float(a), "grid") for w in wf for a in an]
    wm, am = (wf[:-1] + wf[1:]) / 2, (an[:-1] + an[1:]) / 2
    points += [(float(w), float(a), "midpoint") for w in wm for a in am]
    return points


def pair_eigenvalues(eme, ncl):
    """Order *eme* eigenvalues to pair with *ncl*'s (sorted by real part, then imaginary).

    The pairing minimises the sum of relative distances over all permutations (exhaustive for
    up to :data:`MAX_EXHAUSTIVE` states, otherwise both sorted by real part then imaginary
    part), so a complex pair is matched with a complex pair and crossing eigenvalues are not
    swapped by a sort.

    Parameters
    ----------
    eme, ncl : array_like
        Complex eigenvalues of the same length.

    Returns
    -------
    tuple of numpy.ndarray
        ``(eme_paired, ncl_sorted)``.
    """
    ncl = np.asarray(ncl, dtype=complex)
    eme = np.asarray(eme, dtype=complex)
    order = np.lexsort((ncl.imag, ncl.real))
    ncl = ncl[order]
    if len(ncl) > MAX_EXHAUSTIVE:
        return eme[np.lexsort((eme.imag, eme.real))], ncl
    scale = np.maximum(np.abs(ncl), 1e-300)
    best = min(itertools.permutations(range(len(eme))),
               key=lambda p: float(np.sum(np.abs(eme[list(p)] - ncl) / scale)))
    return eme[list(best)], ncl


def entry_errors(eme, ncl, floor=ENTRY_FLOOR):
    """Relative errors of the entries of one matrix that are not small.

    Parameters
    ----------
    eme, ncl : array_like
        Matrices of the same shape (the engine's is the reference).
    floor : float
        Entries with ``|ncl| < floor * max |ncl|`` are excluded.

    Returns
    -------
    dict
        ``{"relative": matrix with null where excluded, "max", "median", "compared",
        "excluded"}`` (``max``/``median`` null when nothing is compared).
    """
    eme = np.asarray(eme, dtype=float)
    ncl = np.asarray(ncl, dtype=float)
    big = float(np.max(np.abs(ncl))) if ncl.size else 0.0
    mask = np.abs(ncl) >= floor * big if big > 0 else np.zeros(ncl.shape, bool)
    rel = np.where(mask, np.abs(eme - ncl) / np.where(mask, np.abs(ncl), 1.0), np.nan)
    values = rel[mask]
    return {"relative": [[None if np.isnan(v) else float(v) for v in row]
                         for row in np.atleast_2d(rel)],
            "max": float(values.max()) if values.size else None,
            "median": float(np.median(values)) if values.size else None,
            "compared": int(mask.sum()), "excluded": int(mask.size - mask.sum())}


def rescaler(model_scaling, engine_scaling):
    """Map a normalised matrix from the model's normalisation to the engine's.

    ``M_engine[i, j] = M_model[i, j] * (span_model_i / span_engine_i) *
    (span_engine_j / span_model_j)`` for rows i and columns j; the identity when both
    normalisations agree.

    Parameters
    ----------
    model_scaling, engine_scaling : Normalisation

    Returns
    -------
    callable
        ``rescale(matrix, row_names, column_names)``.
    """
    def span_ratio(name):
        return model_scaling.span(name) / engine_scaling.span(name)

    def rescale(matrix, rows, cols):
        r = np.array([span_ratio(n) for n in rows])
        c = np.array([span_ratio(n) for n in cols])
        return np.asarray(matrix) * r[:, None] / c[None, :]

    return rescale


def compare_point(model, ncl, engine_scaling):
    """EME vs NCL linear model at one engine linearization *ncl* (``engine.linearize``).

    Parameters
    ----------
    model : EMEModel
    ncl : dict
        The engine's linear model (``A_norm`` ... and ``point``).
    engine_scaling : Normalisation
        The engine's normalisation (that of ``A_norm`` ...).

    Returns
    -------
    dict
        Per-point record (see the module docstring).
    """
    op = ncl["point"]
    values = {name: op[name] if name in op else op.inputs[name]
              for name in model.states + model.inputs}
    alpha_n = np.array([model.to_norm(a, values[a]) for a in model.alpha])
    eme = model.linearize(alpha_n)
    to_engine = (rescaler(model.scaling, engine_scaling) if model.scaling is not None
                 else (lambda m, r, c: np.asarray(m)))
    # outputs that are states have exact unit rows on both sides: compared rows are the others
    outputs = [o for o in model.structure.output_only if o in ncl["outputs"]]
    rows_eme = [list(eme.outputs).index(o) for o in outputs]
    rows_ncl = [list(ncl["outputs"]).index(o) for o in outputs]
    states, inputs = model.states, model.inputs
    pairs = {"A": (to_engine(eme.A, states, states), ncl["A_norm"]),
             "B": (to_engine(eme.B, states, inputs), ncl["B_norm"]),
             "C": (to_engine(eme.C[rows_eme], outputs, states), ncl["C_norm"][rows_ncl]),
             "D": (to_engine(eme.D[rows_eme], outputs, inputs), ncl["D_norm"][rows_ncl])}
    eig_e, eig_n = pair_eigenvalues(np.linalg.eigvals(pairs["A"][0]), ncl["eigenvalues"])
    eig_rel = np.abs(eig_e - eig_n) / np.maximum(np.abs(eig_n), 1e-300)
    return {"W_f": float(op.inputs["W_f"]), "A_n": float(op.inputs["A_n"]),
            "alpha_n": alpha_n.tolist(),
            "eigenvalues_eme": [[float(e.real), float(e.imag)] for e in eig_e],
            "eigenvalues_ncl": [[float(e.real), float(e.imag)] for e in eig_n],
            "eigenvalue_relative_error": eig_rel.tolist(),
            "eme": {k: np.asarray(e).tolist() for k, (e, _) in pairs.items()},
            "ncl": {k: np.asarray(n).tolist() for k, (_, n) in pairs.items()},
            "entries": {k: entry_errors(e, n) for k, (e, n) in pairs.items()},
            "compared_outputs": outputs}


def summarise(points):
    """Max/median summaries over the per-point records of :func:`compare_point`.

    Parameters
    ----------
    points : list of dict

    Returns
    -------
    dict
        ``{"eigenvalues": [{"max", "median"} per rank], "eigenvalues_within_5pct": fraction,
        "entries": {matrix: {"max", "median", "compared"}}}``.
    """
    eig = np.array([p["eigenvalue_relative_error"] for p in points])
    out = {"points": len(points),
           "eigenvalues": [{"rank": k + 1, "max": float(eig[:, k].max()),
                            "median": float(np.median(eig[:, k])),
                            "within_5pct": float(np.mean(eig[:, k] <= EIG_WITHIN))}
                           for k in range(eig.shape[1])],
           "all_eigenvalues_within_5pct": float(np.mean(np.all(eig <= EIG_WITHIN, axis=1))),
           "entries": {}}
    for name in ("A", "B", "C", "D"):
        values = [v for p in points for row in p["entries"][name]["relative"] for v in row
                  if v is not None]
        out["entries"][name] = {"max": float(np.max(values)) if values else None,
                                "median": float(np.median(values)) if values else None,
                                "compared": len(values)}
    return out


def jacobian_check(model, engine, points=None, progress=None):
    """Compare *model*'s completed linear models with *engine*'s at *points*.

    Parameters
    ----------
    model : EMEModel
    engine : Turbofan
    points : sequence of (W_f, A_n) or (W_f, A_n, kind), optional
        Steady points by their physical inputs; :func:`default_points` by default.
    progress : object with ``update(k)``, optional

    Returns
    -------
    dict
        ``{"model", "alpha", "entry_floor", "note", "points": [...], "summary": {...}}``.
    """
    pts = default_points() if points is None else points
    records = []
    for p in pts:
        w_f, a_n = float(p[0]), float(p[1])
        rec = compare_point(model, engine.linearize(w_f, a_n), engine.scaling)
        rec["kind"] = p[2] if len(p) > 2 else "given"
        records.append(rec)
        if progress is not None:
            progress.update(1)
    return {"model": model.name, "alpha": list(model.alpha), "units": "engine-normalised",
            "entry_floor": ENTRY_FLOOR,
            "note": (f"relative entry errors exclude entries whose engine value is below "
                     f"{ENTRY_FLOOR:g} x the matrix's largest |entry|; C and D rows are the outputs "
                     f"that are not states; eigenvalues paired by least total relative "
                     f"distance"),
            "points": records, "summary": summarise(records)}
