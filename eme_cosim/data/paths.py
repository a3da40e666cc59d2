"""Standard input paths (paper Figures 8 and 15) as tables ``time [s], W_f [kg/s], A_n [m²]``.

Every path is defined in normalised inputs (0..1 over :data:`PAPER_INPUT_RANGES`) as a list of
plateaus or ramps, sampled every ``dt_s`` seconds, then mapped to physical units. Samples are
meant to be held between rows (zero-order hold); a step happens exactly at a plateau's start.

- ``path1``: 0-90 s, staircase along the diagonal (0,0) -> (1,1): nine 10-s plateaus at
  normalised levels 0, 1/8, ..., 1 of both inputs.
- ``path2``: 0-90 s, staircase along the other diagonal, W_f rising 0 -> 1 while A_n falls
  1 -> 0, nine 10-s plateaus.
- ``path12``: path1 then path2 (0-180 s); at 90 s W_f drops from 1 to 0 (a full deceleration).
- ``pathnew``: 0-180 s, eighteen 10-s plateaus at the first points of the Halton sequence
  (bases 2 and 3) over the input square, preceded by the (0, 0) corner. It moves the two inputs
  independently, up and down, with step sizes of every magnitude, so that every affine
  coefficient of Eq. 13/16 is excited away from the two diagonals.
- ``pathnew2``: 0-180 s, pathnew continued: the (0, 0) corner, then seventeen 10-s plateaus
  at the next Halton points (indices 18-34, bases 2 and 3), finer and interleaved with
  pathnew's (the envelope family's members are identified on it too).
- ``path3``: 0-100 s, off-design validation: plateaus and linear ramps through interior points
  that lie on neither diagonal nor on the Halton set, including single-input moves.
- ``path12-noise``: path12 plus seeded Gaussian noise (standard deviation ``noise`` in
  normalised units, default 0.01) on both inputs, independently at every sample.

``local-steps`` (:func:`local_steps_path`, ``eme-cosim paths local-steps``) is the design for
``identify --method local``: small steps around base x base equilibria.
"""

import numpy as np

from ..errors import InputDataError
from .scaling import PAPER_INPUT_RANGES, Normalisation
from .table import Table, read_table
from .variables import ENGINE_INPUTS

PLATEAU_S = 10.0

#: path3 as (duration [s], kind, W_f_norm, A_n_norm): "hold" jumps to the point and holds it,
#: "ramp" moves linearly from the previous point to it over the duration.
PATH3_SEGMENTS = (
    (10.0, "hold", 0.20, 0.50),
    (10.0, "hold", 0.55, 0.50),
    (10.0, "ramp", 0.55, 0.85),
    (10.0, "hold", 0.85, 0.70),
    (10.0, "hold", 0.65, 0.15),
    (10.0, "ramp", 0.30, 0.35),
    (10.0, "hold", 0.30, 0.35),
    (10.0, "hold", 0.75, 0.95),
    (10.0, "ramp", 0.95, 0.40),
    (10.0, "hold", 0.45, 0.60),
)

#: Columns of a path besides ``time``.
INPUT_NAMES = ENGINE_INPUTS

PATH_NAMES = ("path1", "path2", "path12", "pathnew", "pathnew2", "path3", "path12-noise")
#: Halton indices of pathnew's and pathnew2's plateaus (after the (0, 0) corner).
HALTON_INDICES = {"pathnew": range(1, 18), "pathnew2": range(18, 35)}


def halton(index, base):
    """Element *index* (1-based) of the van der Corput sequence in *base*.

    Parameters
    ----------
    index : int
        Position in the sequence, 1-based.
    base : int
        Base of the sequence (a prime: 2, 3, ...).
    """
    result, fraction = 0.0, 1.0
    while index > 0:
        fraction /= base
        result += fraction * (index % base)
        index //= base
    return result


def _staircase(levels_wf, levels_an, dt_s, plateau_s=PLATEAU_S):
    n_per = int(round(plateau_s / dt_s))
    wf = np.repeat(np.asarray(levels_wf, dtype=float), n_per)
    an = np.repeat(np.asarray(levels_an, dtype=float), n_per)
    # a final sample closes the last plateau at its end time
    return np.append(wf, wf[-1]), np.append(an, an[-1])


def _segments(segments, dt_s):
    wf_parts, an_parts = [], []
    prev = None
    for duration, kind, wf_end, an_end in segments:
        n = int(round(duration / dt_s))
        if kind == "hold" or prev is None:
            wf_parts.append(np.full(n, wf_end))
            an_parts.append(np.full(n, an_end))
        elif kind == "ramp":
            frac = np.arange(1, n + 1) / n
            wf_parts.append(prev[0] + (wf_end - prev[0]) * frac)
            an_parts.append(prev[1] + (an_end - prev[1]) * frac)
        else:
            raise ValueError(f"segment kind {kind!r}; expected 'hold' or 'ramp'")
        prev = (wf_end, an_end)
    wf = np.concatenate(wf_parts)
    an = np.concatenate(an_parts)
    return np.append(wf, wf[-1]), np.append(an, an[-1])


def normalised_path(name, dt_s=0.01, seed=0, noise=0.01):
    """The named path in normalised inputs.

    Parameters
    ----------
    name : str
        One of :data:`PATH_NAMES`.
    dt_s : float
        Sample interval [s]; must divide the 10-s plateau.
    seed : int
        Random seed (``path12-noise`` only).
    noise : float
        Noise standard deviation in normalised units (``path12-noise`` only), >= 0.

    Returns
    -------
    tuple of numpy.ndarray
        ``(time_s, W_f_norm, A_n_norm)``.
    """
    if not (dt_s > 0 and abs(PLATEAU_S / dt_s - round(PLATEAU_S / dt_s)) < 1e-9):
        raise InputDataError(f"dt_s is {dt_s!r}; expected a positive step that divides "
                             f"{PLATEAU_S} s")
    levels = np.arange(9) / 8.0
    if name == "path1":
        wf, an = _staircase(levels, levels, dt_s)
    elif name == "path2":
        wf, an = _staircase(levels, levels[::-1], dt_s)
    elif name in ("path12", "path12-noise"):
        wf1, an1 = _staircase(levels, levels, dt_s)
        wf2, an2 = _staircase(levels, levels[::-1], dt_s)
        wf = np.concatenate([wf1[:-1], wf2])
        an = np.concatenate([an1[:-1], an2])
        if name == "path12-noise":
            if not (noise >= 0 and np.isfinite(noise)):
                raise InputDataError(f"noise is {noise!r}; expected a finite value >= 0")
            rng = np.random.default_rng(seed)
            wf = wf + rng.normal(0.0, noise, wf.size)
            an = an + rng.normal(0.0, noise, an.size)
    elif name in HALTON_INDICES:
        wf_levels = [0.0] + [halton(i, 2) for i in HALTON_INDICES[name]]
        an_levels = [0.0] + [halton(i, 3) for i in HALTON_INDICES[name]]
        wf, an = _staircase(wf_levels, an_levels, dt_s)
    elif name == "path3":
        wf, an = _segments(PATH3_SEGMENTS, dt_s)
    else:
        raise InputDataError(f"path name is {name!r}; expected one of {', '.join(PATH_NAMES)}")
    time_s = np.arange(wf.size) * dt_s
    return time_s, wf, an


def standard_path(name, dt_s=0.01, seed=0, noise=0.01, input_ranges=None):
    """The named path in physical units, as a :class:`Table` ``time, W_f, A_n``.

    Parameters
    ----------
    name, dt_s, seed, noise
        As in :func:`normalised_path`.
    input_ranges : mapping, optional
        ``{"W_f": (low, high), "A_n": (low, high)}``; default the paper's
        :data:`PAPER_INPUT_RANGES`.

    Returns
    -------
    Table
    """
    time_s, wf_n, an_n = normalised_path(name, dt_s=dt_s, seed=seed, noise=noise)
    scaling = Normalisation(input_ranges or PAPER_INPUT_RANGES)
    return Table(time=time_s, W_f=scaling.to_phys("W_f", wf_n),
                 A_n=scaling.to_phys("A_n", an_n))


#: Offsets (in units of the amplitude) held after each base point's settling hold: each input
#: up and down, then both together, back to the base point between the pairs. Consecutive
#: values differ by at most 2 amplitudes in each input.
LOCAL_STEP_OFFSETS = ((1, 0), (-1, 0), (0, 0), (0, 1), (0, -1), (0, 0), (1, 1), (-1, -1),
                      (0, 0))
#: Smallest input jump (fraction of the input's range) that is a move to a new base point: the
#: local fit's rule (:mod:`eme_cosim.eme.local_fit` takes it from here), which every move
#: between the base points of a local-steps record must reach.
BASE_MOVE_MIN = 0.10
#: Relative margin of a segment's smallest base move over BASE_MOVE_MIN: the fit measures moves
#: after a round trip through physical units, which takes a move of exactly BASE_MOVE_MIN an
#: ulp below it (then refused as neither a local step nor a base move).
BASE_MOVE_MARGIN = 1e-6
#: Bounds of the local-steps design (``eme-cosim paths local-steps``): base points per input,
#: amplitude (fraction of each input's range; a pair's jump is twice it and must stay within
#: :data:`eme_cosim.eme.local_fit.LOCAL_MAX_STEP`; base points must stay at least
#: :data:`BASE_MOVE_MIN` apart) and hold [s].
LOCAL_BASE = (2, 10)
LOCAL_AMPLITUDE = (0.001, 0.03)
LOCAL_HOLD_S = (0.5, 60.0)
#: Bounds of the number of base points on a segment (``paths local-steps --segment``).
LOCAL_SEGMENT_POINTS = (2, 21)


def segment_base_points(segment, points):
    """Base points equally spaced on a segment, in the order a local-steps record visits them.

    Consecutive base points are ``s`` or ``points - s`` spacings apart, ``s`` the integer
    nearest ``points / 2`` that is coprime with *points*, so every move is a large jump:
    neighbours on the segment are far closer than a local fit's smallest base move (10 % of
    a range), and a move between them would be refused as neither local nor a base move.

    Parameters
    ----------
    segment : sequence of float
        ``(W_f0, A_n0, W_f1, A_n1)``: the segment's ends, normalised inputs.
    points : int
        Number of base points (:data:`LOCAL_SEGMENT_POINTS`), ends included.

    Returns
    -------
    numpy.ndarray
        ``(points, 2)`` normalised (W_f, A_n) in visiting order.
    """
    ends = np.asarray(segment, dtype=float).reshape(2, 2)
    stride = min((k for k in range(1, points) if np.gcd(k, points) == 1),
                 key=lambda k: (abs(k - points / 2), k))
    order = (np.arange(points) * stride) % points
    frac = order / (points - 1)
    return ends[0] + frac[:, None] * (ends[1] - ends[0])


def _check_segment_moves(segment, ends, n_points, points):
    """Refuse a segment whose base points are visited by moves below :data:`BASE_MOVE_MIN`.

    Parameters
    ----------
    segment : sequence of float
        As given, for the message.
    ends : numpy.ndarray
        ``(4,)`` the segment's ends.
    n_points : int
        Base points on it.
    points : numpy.ndarray
        ``(n_points, 2)`` the base points in visiting order (:func:`segment_base_points`).
    """
    smallest = float(np.min(np.max(np.abs(np.diff(points, axis=0)), axis=1)))
    needed = BASE_MOVE_MIN * (1.0 + BASE_MOVE_MARGIN)
    if smallest >= needed:
        return
    # the smallest move is a fixed fraction of the segment's larger extent
    fraction = float(np.min(np.abs(np.diff(segment_base_points([0.0, 0.0, 1.0, 0.0],
                                                                 n_points)[:, 0]))))
    extent = float(np.max(np.abs(ends[2:] - ends[:2])))
    raise InputDataError(
        f"segment is {list(np.ravel(segment))!r}: {n_points} base points on it are visited by "
        f"moves of {smallest:.3g} of an input's range; expected base moves of at least "
        f"{BASE_MOVE_MIN} (the local fit's smallest), so a segment at least "
        f"{needed / fraction:.3g} long in W_f or A_n (it is {extent:.3g})")


def local_steps_path(base=6, amplitude=0.02, hold_s=1.5, dt_s=0.01, input_ranges=None,
                     segment=None, segment_points=11):
    """Small steps around base x base equilibria of the input rectangle, as a :class:`Table`.

    Base points: levels ``amplitude .. 1 - amplitude`` of each normalised input (so every step
    stays inside the rectangle), visited W_f level by level with A_n alternately rising and
    falling. At each base point the inputs hold it for ``2 hold_s`` (settling after the move),
    then take the offsets :data:`LOCAL_STEP_OFFSETS` times *amplitude*, *hold_s* each.
    Duration ``base^2 (2 + 9) hold_s`` (594 s for the defaults: 6 x 6 base points, 1.5-s
    holds; 4 x 4 at 3 s (528 s) leaves the degree-3 fit too few points in the high-W_f corner,
    where the slow eigenvalue changes fastest: worst eigenvalue errors 11.5 % / 14.4 %).

    Parameters
    ----------
    base : int
        Base points per input (:data:`LOCAL_BASE`).
    amplitude : float
        Step size, fraction of each input's range (:data:`LOCAL_AMPLITUDE`).
    hold_s : float
        Hold of each step [s] (:data:`LOCAL_HOLD_S`).
    dt_s : float
        Sample interval [s]; must divide *hold_s*.
    input_ranges : mapping, optional
        Physical input ranges; the paper's by default.
    segment : sequence of float, optional
        ``(W_f0, A_n0, W_f1, A_n1)`` normalised: instead of the base x base rectangle,
        *segment_points* base points on this segment (:func:`segment_base_points`), e.g. a
        controller's operating line, where measured DC gains let the manifold follow the
        engine's slope (``identify --gradient-steps``). Every step must stay inside the
        rectangle: the ends within ``amplitude .. 1 - amplitude``; and every move between
        base points must be a base move (at least :data:`BASE_MOVE_MIN` in one input), so
        the segment must be long enough for its *segment_points*.
    segment_points : int
        Base points on *segment* (:data:`LOCAL_SEGMENT_POINTS`).

    Returns
    -------
    Table
        ``time, W_f, A_n`` in physical units.

    Raises
    ------
    InputDataError
        A parameter outside its bounds, or *dt_s* not dividing *hold_s*.
    """
    checks = (("base", base, LOCAL_BASE), ("amplitude", amplitude, LOCAL_AMPLITUDE),
              ("hold_s", hold_s, LOCAL_HOLD_S),
              ("segment_points", segment_points, LOCAL_SEGMENT_POINTS))
    for label, value, (low, high) in checks:
        if isinstance(value, bool) or not (low <= value <= high):
            raise InputDataError(f"{label} is {value!r}; expected {low}..{high}")
    if int(base) != base:
        raise InputDataError(f"base is {base!r}; expected an integer")
    per = hold_s / dt_s if dt_s > 0 else float("nan")
    if not (dt_s > 0 and abs(per - round(per)) < 1e-9):
        raise InputDataError(f"dt_s is {dt_s!r}; expected a positive step that divides "
                             f"hold_s = {hold_s} s")
    n_hold = int(round(per))
    if segment is None:
        levels = np.linspace(amplitude, 1.0 - amplitude, int(base))
        points = [(w, a) for i, w in enumerate(levels)
                  for a in (levels if i % 2 == 0 else levels[::-1])]
    else:
        ends = np.asarray(segment, dtype=float)
        if ends.shape != (4,) or not np.all(np.isfinite(ends)) or np.any(
                ends < amplitude - 1e-12) or np.any(ends > 1 - amplitude + 1e-12):
            raise InputDataError(f"segment is {list(np.ravel(segment))!r}; expected four "
                                 f"normalised numbers W_f0, A_n0, W_f1, A_n1 within "
                                 f"{amplitude:g} .. {1 - amplitude:g} (the amplitude from "
                                 f"each edge, so every step stays in the rectangle)")
        if int(segment_points) != segment_points:
            raise InputDataError(f"segment_points is {segment_points!r}; expected an integer")
        points = segment_base_points(ends, int(segment_points))
        _check_segment_moves(segment, ends, int(segment_points), points)
    wf_parts, an_parts = [], []
    for w, a in points:
        wf_parts.append(np.full(2 * n_hold, w))
        an_parts.append(np.full(2 * n_hold, a))
        for dw, da in LOCAL_STEP_OFFSETS:
            wf_parts.append(np.full(n_hold, w + dw * amplitude))
            an_parts.append(np.full(n_hold, a + da * amplitude))
    wf = np.concatenate(wf_parts)
    an = np.concatenate(an_parts)
    wf, an = np.append(wf, wf[-1]), np.append(an, an[-1])
    scaling = Normalisation(input_ranges or PAPER_INPUT_RANGES)
    return Table(time=np.arange(wf.size) * dt_s, W_f=scaling.to_phys("W_f", wf),
                 A_n=scaling.to_phys("A_n", an))


def read_input_path(path):
    """Read an input-path CSV (``time [s], W_f [kg/s], A_n [m²]``, the format of
    :func:`standard_path`), validated: time strictly increasing, inputs finite and >= 0.

    Returns
    -------
    Table
    """
    return read_table(path, required=("time",) + INPUT_NAMES, nonnegative=INPUT_NAMES,
                      time_column="time")


def plateau_end_indices(time_s, *inputs, min_plateau_s=1.0):
    """Indices of the last sample of every plateau where all *inputs* are constant.

    A plateau is a maximal run of identical input rows lasting at least ``min_plateau_s``.
    Used for the steady-state error at the end of every plateau of a staircase path.

    Parameters
    ----------
    time_s : array_like
        Sample times [s], strictly increasing.
    *inputs : array_like
        Input columns sampled at *time_s*.
    min_plateau_s : float, optional
        Shortest run of identical input rows that counts as a plateau [s].
    """
    time_s = np.asarray(time_s, dtype=float)
    stacked = np.column_stack([np.asarray(u, dtype=float) for u in inputs])
    change = np.any(np.diff(stacked, axis=0) != 0, axis=1)
    starts = np.concatenate([[0], np.flatnonzero(change) + 1])
    ends = np.concatenate([starts[1:] - 1, [len(time_s) - 1]])
    keep = (time_s[ends] - time_s[starts]) >= min_plateau_s
    return ends[keep]
