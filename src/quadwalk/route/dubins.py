"""Shortest forward paths with a minimum turning radius (Dubins), on arrays.

Between two poses ``(x, y, heading)`` the shortest forward path whose turning
radius is at least ``rho`` is one of six words (Dubins 1957): arc-line-arc
``LSL, LSR, RSL, RSR`` and arc-arc-arc ``LRL, RLR``, every arc of radius
exactly ``rho`` (L turns left, ccw; R right, cw). :func:`dubins_words`
evaluates all six for whole arrays of pose pairs in closed form (Shkel and
Lumelsky 2001), :func:`shortest_dubins` picks the shortest, and
:func:`dubins_path_graph` turns one solution into a path graph: two circles
and their tangent for arc-line-arc, three touching circles joined by
zero-length tangents for arc-arc-arc.

The formulas work in the frame of the chord from start to goal, scaled by
``rho``: ``d = |goal - start| / rho``, ``alpha = heading0 - phi``,
``beta = heading1 - phi`` with ``phi`` the chord's direction.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from quadwalk.errors import InputError
from quadwalk.path.graph import PathGraph
from quadwalk.route.chain import TWO_PI, Turn, chain_to_graph

WORDS = ("LSL", "LSR", "RSL", "RSR", "LRL", "RLR")
#: Sense of the three segments of each word: +1 left, -1 right, 0 straight.
WORD_SENSES = np.array(
    [[1, 0, 1], [1, 0, -1], [-1, 0, 1], [-1, 0, -1], [1, -1, 1], [-1, 1, -1]], dtype=int
)
#: Arc parameters this close below a full turn are rounding around zero.
_SNAP = 1e-9


class DubinsPaths(NamedTuple):
    """Shortest Dubins paths for an array of pose pairs, shape ``(...)``.

    Attributes
    ----------
    length : array, shape (...)
        Total length, metres.
    word : array of int, shape (...)
        Index into :data:`WORDS`.
    segments : array, shape (..., 3)
        Length of each of the three segments, metres (an arc's sweep in
        radians is its length divided by the radius).
    """

    length: NDArray[np.float64]
    word: NDArray[np.intp]
    segments: NDArray[np.float64]


def _mod2pi(x: NDArray[np.float64]) -> NDArray[np.float64]:
    y = x - TWO_PI * np.floor(x * (1.0 / TWO_PI))
    return np.where(y > TWO_PI - _SNAP, 0.0, y)


def _check_poses(start: ArrayLike, goal: ArrayLike, radius: ArrayLike) -> tuple[NDArray, ...]:
    p0 = np.asarray(start, dtype=float)
    p1 = np.asarray(goal, dtype=float)
    rho = np.asarray(radius, dtype=float)
    if p0.shape[-1:] != (3,) or p1.shape[-1:] != (3,):
        raise InputError(
            f"poses must have shape (..., 3) as x, y, heading; got {p0.shape} and {p1.shape}"
        )
    if not (np.all(rho > 0) and np.all(np.isfinite(rho))):
        raise InputError(f"turning radius must be a finite number > 0, got {radius}")
    return p0, p1, rho


def dubins_words(start: ArrayLike, goal: ArrayLike, radius: ArrayLike) -> NDArray[np.float64]:
    """Segment lengths of all six Dubins words for arrays of pose pairs.

    Parameters
    ----------
    start, goal : array-like, shape (..., 3)
        Poses ``x, y`` (metres), ``heading`` (radians ccw from +x).
    radius : float or array-like, shape (...)
        Minimum turning radius, metres, > 0.

    Returns
    -------
    segments : array, shape (..., 6, 3)
        Metres, words in the order of :data:`WORDS`; NaN where a word does not
        exist for a pair.
    """
    p0, p1, rho = _check_poses(start, goal, radius)
    dx = p1[..., 0] - p0[..., 0]
    dy = p1[..., 1] - p0[..., 1]
    d = np.hypot(dx, dy) / rho
    phi = np.arctan2(dy, dx)
    a = p0[..., 2] - phi
    b = p1[..., 2] - phi
    sa, ca = np.sin(a), np.cos(a)
    sb, cb = np.sin(b), np.cos(b)
    c_ab = ca * cb + sa * sb
    d2 = d * d
    base = 2.0 + d2 - 2.0 * c_ab  # shared by LSL and RSR
    d_sa_sb = 2.0 * d * (sa - sb)
    cross = d2 - 2.0 + 2.0 * c_ab  # shared by LSR and RSL
    d_sum = 2.0 * d * (sa + sb)
    ca_cb = ca - cb
    cacb = ca + cb

    shape = (*d.shape, 6, 3)
    out = np.empty(shape)
    with np.errstate(invalid="ignore"):
        # LSL
        p2 = base + d_sa_sb
        th = np.arctan2(-ca_cb, d + sa - sb)
        out[..., 0, 0] = _mod2pi(th - a)
        out[..., 0, 1] = np.sqrt(p2)
        out[..., 0, 2] = _mod2pi(b - th)
        # RSR
        p2 = base - d_sa_sb
        th = np.arctan2(ca_cb, d - sa + sb)
        out[..., 3, 0] = _mod2pi(a - th)
        out[..., 3, 1] = np.sqrt(p2)
        out[..., 3, 2] = _mod2pi(th - b)
        # LSR
        p = np.sqrt(cross + d_sum)
        th = np.arctan2(-cacb, d + sa + sb) - np.arctan2(-2.0, p)
        out[..., 1, 0] = _mod2pi(th - a)
        out[..., 1, 1] = p
        out[..., 1, 2] = _mod2pi(th - b)
        # RSL
        p = np.sqrt(cross - d_sum)
        th = np.arctan2(cacb, d - sa - sb) - np.arctan2(2.0, p)
        out[..., 2, 0] = _mod2pi(a - th)
        out[..., 2, 1] = p
        out[..., 2, 2] = _mod2pi(b - th)
        # LRL and RLR: the middle arc is more than half a turn.
        p = TWO_PI - np.arccos((6.0 - d2 + 2.0 * c_ab - d_sa_sb) * 0.125)  # NaN if none
        t = _mod2pi(0.5 * p - a - np.arctan2(ca_cb, d + sa - sb))
        out[..., 4, 0] = t
        out[..., 4, 1] = p
        out[..., 4, 2] = _mod2pi(b - a - t + p)
        p = TWO_PI - np.arccos((6.0 - d2 + 2.0 * c_ab + d_sa_sb) * 0.125)
        t = _mod2pi(0.5 * p + a - np.arctan2(ca_cb, d - sa + sb))
        out[..., 5, 0] = t
        out[..., 5, 1] = p
        out[..., 5, 2] = _mod2pi(a - b - t + p)
    out *= rho[..., None, None]
    return out


def shortest_dubins(start: ArrayLike, goal: ArrayLike, radius: ArrayLike) -> DubinsPaths:
    """The shortest Dubins path for every pose pair.

    Parameters
    ----------
    start, goal : array-like, shape (..., 3)
        Poses ``x, y`` (metres), ``heading`` (radians ccw from +x).
    radius : float or array-like, shape (...)
        Minimum turning radius, metres, > 0.

    Returns
    -------
    DubinsPaths
        Length, word and segment lengths, shapes ``(...)`` and ``(..., 3)``.
    """
    seg = dubins_words(start, goal, radius)
    total = seg.sum(axis=-1)
    total = np.where(np.isnan(total), np.inf, total)
    word = np.argmin(total, axis=-1)
    length = np.take_along_axis(total, word[..., None], axis=-1)[..., 0]
    segments = np.take_along_axis(seg, word[..., None, None], axis=-2)[..., 0, :]
    return DubinsPaths(length, word, segments)


def dubins_turns(
    start: ArrayLike, goal: ArrayLike, radius: float, word: int, segments: ArrayLike
) -> tuple[list[Turn], float, float]:
    """The turns of one Dubins solution, with its start and end angles.

    Parameters
    ----------
    start, goal : array-like, shape (3,)
        Poses, metres and radians.
    radius : float
        Metres.
    word : int
        Index into :data:`WORDS`.
    segments : array-like, shape (3,)
        Segment lengths, metres.

    Returns
    -------
    turns : list of Turn
        Two (arc-line-arc) or three (arc-arc-arc) turns.
    start_angle, end_angle : float
        Radians: where the start and goal poses lie on the first and last circle.
    """
    x0, y0, h0 = (float(v) for v in start)
    x1, y1, h1 = (float(v) for v in goal)
    s1, s2, s3 = (int(v) for v in WORD_SENSES[word])
    t, p, q = (float(v) / radius for v in segments)
    c1 = (x0 - s1 * radius * math.sin(h0), y0 + s1 * radius * math.cos(h0))
    c3 = (x1 - s3 * radius * math.sin(h1), y1 + s3 * radius * math.cos(h1))
    start_angle = h0 - s1 * math.pi / 2
    end_angle = h1 - s3 * math.pi / 2
    if s2 == 0:
        turns = [Turn(c1, radius, s1, t), Turn(c3, radius, s3, q)]
    else:
        a = start_angle + s1 * t
        c2 = (c1[0] + 2 * radius * math.cos(a), c1[1] + 2 * radius * math.sin(a))
        turns = [Turn(c1, radius, s1, t), Turn(c2, radius, s2, p), Turn(c3, radius, s3, q)]
    return turns, start_angle, end_angle


def dubins_path_graph(start: ArrayLike, goal: ArrayLike, radius: float) -> PathGraph:
    """The shortest Dubins path between two poses as a path graph.

    Parameters
    ----------
    start, goal : array-like, shape (3,)
        Poses ``x, y`` (metres), ``heading`` (radians ccw from +x).
    radius : float
        Minimum turning radius, metres, > 0.

    Returns
    -------
    graph : PathGraph
        Open, starting at the start pose on C1 and ending at the goal pose.
    """
    sol = shortest_dubins(start, goal, radius)
    turns, a0, a1 = dubins_turns(start, goal, radius, int(sol.word), sol.segments)
    return chain_to_graph(turns, a0, a1)
