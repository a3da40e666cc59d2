"""State derivatives from sampled data: Savitzky-Golay fits inside each input plateau.

Why this estimator: the identification data are responses to staircase inputs held between
samples. The state is continuous but its derivative jumps at every input step (``x' = A dx +
B du`` jumps with ``du``), and the informative part of each response is right after the step.
A global smoother or a centred difference straddles the step and smears the jump over its
window, biasing exactly the rows that carry the excitation. A local polynomial (Savitzky-Golay)
fit restricted to one plateau segment never mixes the two sides of a step: windows are centred
where possible and slid inside the segment (one-sided) at its ends, so the derivative at the
first sample after a step is the right-hand derivative ``x'(t_k+)`` that belongs with the held
input ``u_k``. The sample at the next step's time still belongs to the segment's fit (the state
is continuous there, and the left-hand trajectory is smooth up to it). The least-squares fit
over a window of several samples also averages measurement and input noise, which a finite
difference amplifies by 1/dt.

Segments are cut where an input jumps by more than a threshold: by default the larger of 1 %
of the input's range in the data and six robust standard deviations (MAD) of its sample-to-
sample changes, so that input noise (every sample differs) and slow ramps (tiny equal changes)
do not cut the record into single samples, while real steps do.
"""

import numpy as np

from ..errors import IdentificationError

#: Default window (samples, odd) and polynomial degree of the local fits. A quintic over 15
#: samples (0.14 s at 0.01-s sampling) keeps the truncation error of the one-sided fits right
#: after a step (where the response is fastest) near 1e-5 of the derivative for the engine's
#: time constants (~0.2-0.5 s): on synthetic plants it recovers the dynamic coefficients ~10x
#: better than a cubic over 11 samples, and with input noise both give the same accuracy.
DEFAULT_WINDOW = 15
DEFAULT_DEGREE = 5


#: Fraction of an input's range below which a jump never starts a segment (default rule).
RANGE_FLOOR = 0.01


def default_threshold(inputs, floor=RANGE_FLOOR):
    """The default jump threshold per input: max(*floor* x range, 6 robust sigma of the
    sample-to-sample changes) (module docstring); inf for a constant input.

    Parameters
    ----------
    inputs : numpy.ndarray
        ``(N, m)`` input samples.
    floor : float
        Fraction of the range (the local mode's small steps use a lower one).

    Returns
    -------
    numpy.ndarray
        ``(m,)``.
    """
    inputs = np.asarray(inputs, dtype=float)
    inputs = inputs.reshape(len(inputs), -1)
    span = np.ptp(inputs, axis=0)
    centred = np.diff(inputs, axis=0) - np.median(np.diff(inputs, axis=0), axis=0)
    noise = 1.4826 * np.median(np.abs(centred), axis=0)
    threshold = np.maximum(floor * span, 6.0 * noise)
    return np.where(threshold > 0, threshold, np.inf)


def segment_starts(inputs, threshold=None):
    """Indices where a new input plateau segment starts (always including 0).

    Parameters
    ----------
    inputs : numpy.ndarray
        ``(N, m)`` input samples.
    threshold : float or sequence of float, optional
        Absolute jump per input that starts a segment; default as in the module docstring.

    Returns
    -------
    numpy.ndarray
        Sorted start indices.
    """
    inputs = np.asarray(inputs, dtype=float)
    inputs = inputs.reshape(len(inputs), -1)
    diffs = np.abs(np.diff(inputs, axis=0))
    if threshold is None:
        threshold = default_threshold(inputs)
    threshold = np.broadcast_to(np.asarray(threshold, dtype=float), (inputs.shape[1],))
    jumps = np.flatnonzero(np.any(diffs > threshold, axis=1)) + 1
    return np.concatenate([[0], jumps]).astype(int)


def _sg_weights(window, degree, dt):
    """Weights ``w[pos]`` giving the derivative at window position *pos* (``(window, window)``)."""
    offsets = np.arange(window) * dt
    weights = np.empty((window, window))
    for pos in range(window):
        t = offsets - offsets[pos]
        vander = np.vander(t, degree + 1, increasing=True)
        # derivative at t = 0 is the linear coefficient: row 1 of the pseudo-inverse
        weights[pos] = np.linalg.pinv(vander)[1]
    return weights


def plateau_derivatives(time_s, states, inputs, window=DEFAULT_WINDOW, degree=DEFAULT_DEGREE,
                        threshold=None):
    """Estimate ``dx/dt`` at every sample by local polynomial fits within plateau segments.

    Parameters
    ----------
    time_s : array_like
        ``(N,)`` strictly increasing sample times [s]; uniform sampling is used for speed,
        non-uniform sampling falls back to a fit per sample.
    states : array_like
        ``(N, n)`` sampled states.
    inputs : array_like
        ``(N, m)`` inputs, held from each sample to the next.
    window : int
        Samples per local fit (shrunk to the segment length in short segments).
    degree : int
        Polynomial degree (reduced to ``window - 1`` in short segments).
    threshold : optional
        See :func:`segment_starts`.

    Returns
    -------
    derivative : numpy.ndarray
        ``(N, n)``; rows of unusable samples are NaN.
    valid : numpy.ndarray
        ``(N,)`` bool: samples whose segment (with the next step's sample) has >= 3 points.
    """
    time_s = np.asarray(time_s, dtype=float)
    states = np.asarray(states, dtype=float).reshape(len(time_s), -1)
    if window < 3 or degree < 1:
        raise IdentificationError(f"derivative window {window} and degree {degree}; expected "
                                  f"window >= 3 and degree >= 1")
    starts = segment_starts(inputs, threshold)
    ends = np.append(starts[1:], len(time_s))          # exclusive end of each segment
    deriv = np.full(states.shape, np.nan)
    valid = np.zeros(len(time_s), dtype=bool)
    dt_all = np.diff(time_s)
    uniform = dt_all.size > 0 and np.ptp(dt_all) <= 1e-6 * np.median(dt_all)
    cache = {}
    for s0, s1 in zip(starts, ends):
        fit_end = min(s1 + 1, len(time_s))              # include the next step's sample
        length = fit_end - s0
        if length < 3:
            continue
        w = min(window, length)
        p = min(degree, w - 2) if w > 3 else 1
        idx = np.arange(s0, s1)
        win_start = np.clip(idx - w // 2, s0, fit_end - w)
        pos = idx - win_start
        if uniform:
            key = (w, p)
            if key not in cache:
                cache[key] = _sg_weights(w, p, float(np.median(dt_all)))
            weights = cache[key][pos]                               # (k, w)
            gathered = states[win_start[:, None] + np.arange(w)]    # (k, w, n)
            deriv[idx] = np.einsum("kw,kwn->kn", weights, gathered)
        else:
            for i, ws, ps in zip(idx, win_start, pos):
                t = time_s[ws:ws + w] - time_s[i]
                vander = np.vander(t, p + 1, increasing=True)
                deriv[i] = (np.linalg.pinv(vander)[1] @ states[ws:ws + w])
        valid[idx] = True
    return deriv, valid
