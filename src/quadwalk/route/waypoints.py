"""Routes through waypoints: free headings chosen for the shortest route, or
the drawn polyline with rounded corners.

:func:`waypoint_route` passes through every waypoint with its heading free.
The route is a chain of Dubins legs, so its length is a sum of leg lengths that
each depend on the headings at their two ends only: dynamic programming over
``n_headings`` discretised headings per waypoint finds the exact optimum on that
grid in ``O(m K^2)`` Dubins evaluations (all vectorised), and a local search
then refines the best grid routes of several basins continuously (coordinate
descent on shrinking heading windows, sampled densely so the kinks of the
Dubins length do not trap it). The result is never longer than the grid
optimum. How close it is to the continuous optimum cannot be bounded in general
(the Dubins length is not continuous in the headings, and a narrow basin can
fall between grid headings). Measured on 40 random scenes of 2-5 waypoints
against a 720-heading grid with 20 refined starts: 38 agree to 3e-11 m, one is
3e-4 m longer, one 0.035 m (0.1 %) longer (see ``docs/route.md``).

:func:`corner_route` keeps the polyline: each interior corner is rounded by a
circle of radius ``R`` tangent to both of its edges, so the route runs along
every drawn edge and the tangents between corner circles are the edges
themselves.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from quadwalk.errors import InputError, Name, Ref
from quadwalk.path.graph import Circle, PathGraph, build_path
from quadwalk.route.chain import TWO_PI, Turn, chain_to_graph
from quadwalk.route.dubins import dubins_turns, shortest_dubins

#: Turns sharper than this (radians short of a U-turn) cannot be rounded.
_UTURN_ATOL = 1e-6


def _leg_lengths(p0: NDArray, h0: NDArray, p1: NDArray, h1: NDArray, rho: float) -> NDArray:
    """Dubins lengths from (p0, h0[i]) to (p1, h1[j]), shape (len(h0), len(h1))."""
    h0, h1 = np.broadcast_arrays(h0[:, None], h1[None, :])
    start = np.stack([np.full(h0.shape, p0[0]), np.full(h0.shape, p0[1]), h0], axis=-1)
    goal = np.stack([np.full(h1.shape, p1[0]), np.full(h1.shape, p1[1]), h1], axis=-1)
    return shortest_dubins(start, goal, rho).length


def optimal_headings(
    points: ArrayLike,
    heading0: float,
    heading1: float,
    radius: float,
    *,
    n_headings: int = 72,
    refine: bool = True,
    n_starts: int = 6,
) -> tuple[NDArray[np.float64], float]:
    """Headings at interior points that make the chain of Dubins legs shortest.

    Parameters
    ----------
    points : array-like, shape (m + 2, 2)
        Start, m waypoints, goal; metres.
    heading0, heading1 : float
        Fixed headings at start and goal, radians.
    radius : float
        Minimum turning radius, metres.
    n_headings : int
        Grid size K of the dynamic programme (2 pi / K between headings).
    refine : bool
        Refine the grid optimum by local search.
    n_starts : int
        Refine this many grid routes (the best through each of the best local
        minima of the last waypoint's heading) and keep the shortest.

    Returns
    -------
    headings : array, shape (m + 2,)
        Radians, start and goal included.
    length : float
        Total route length, metres.
    """
    P = np.asarray(points, dtype=float)
    m = len(P) - 2
    if m == 0:
        sol = shortest_dubins([*P[0], heading0], [*P[1], heading1], radius)
        return np.array([heading0, heading1]), float(sol.length)
    grid = np.arange(n_headings) * (TWO_PI / n_headings)
    fixed0, fixed1 = np.array([heading0]), np.array([heading1])
    # Forward pass: cost[k] = shortest route to waypoint i arriving with grid[k].
    cost = _leg_lengths(P[0], fixed0, P[1], grid, radius)[0]
    back = []
    for i in range(1, m):
        total = cost[:, None] + _leg_lengths(P[i], grid, P[i + 1], grid, radius)
        back.append(np.argmin(total, axis=0))
        cost = total[back[-1], np.arange(n_headings)]
    total = cost + _leg_lengths(P[m], grid, P[m + 1], fixed1, radius)[:, 0]
    # Several starts for the refinement: the best grid route through each of the
    # best local minima of the heading at the last waypoint (distinct basins).
    is_min = (total <= np.roll(total, 1)) & (total <= np.roll(total, -1))
    ks = np.flatnonzero(is_min)
    ks = ks[np.argsort(total[ks])][: n_starts if refine else 1]
    best_h, best = None, math.inf
    for k in ks:
        idx = [int(k)]
        for b in reversed(back):
            idx.append(int(b[idx[-1]]))
        headings = np.concatenate([[heading0], grid[idx[::-1]], [heading1]])
        length = float(total[k])
        if refine:
            headings, length = _refine(P, headings, radius, TWO_PI / n_headings, length)
        if length < best:
            best_h, best = headings, length
    return best_h, best


def _refine(
    P: NDArray, headings: NDArray, rho: float, window: float, best: float
) -> tuple[NDArray, float]:
    """Coordinate descent on the interior headings over shrinking windows.

    A heading only affects the two legs at its waypoint, so all odd and then
    all even waypoints are updated at once (two-colour Gauss-Seidel), each by
    the best of 33 samples across its window.
    """
    headings = headings.copy()
    samples = np.linspace(-1.0, 1.0, 33)
    m = len(P) - 2
    while window > 1e-10:
        for _ in range(30):
            moved = False
            for first in (1, 2):
                i = np.arange(first, m + 1, 2)
                if len(i) == 0:
                    continue
                cand = headings[i][:, None] + window * samples[None, :]  # (k, 33)
                shape = cand.shape
                prev = np.broadcast_to(np.c_[P[i - 1], headings[i - 1]][:, None], (*shape, 3))
                here = np.stack(
                    [np.broadcast_to(P[i, :1], shape), np.broadcast_to(P[i, 1:], shape), cand],
                    axis=-1,
                )
                nxt = np.broadcast_to(np.c_[P[i + 1], headings[i + 1]][:, None], (*shape, 3))
                cost = (
                    shortest_dubins(prev, here, rho).length + shortest_dubins(here, nxt, rho).length
                )
                j = np.argmin(cost, axis=1)
                centre = cost[:, 16]
                better = cost[np.arange(len(i)), j] < centre - 1e-13
                if better.any():
                    headings[i[better]] = cand[np.arange(len(i)), j][better]
                    moved = True
            if not moved:
                break
        window /= 8.0
    return headings, _route_length(P, headings, rho)


def _route_length(P: NDArray, headings: NDArray, rho: float) -> float:
    start = np.c_[P[:-1], headings[:-1]]
    goal = np.c_[P[1:], headings[1:]]
    return float(shortest_dubins(start, goal, rho).length.sum())


def check_points(points: Sequence[Sequence[float]], names: Sequence[str | Name]) -> NDArray:
    """``points`` as an array, shape (n, 2); InputError naming a non-finite or repeated point."""
    P = np.asarray(points, dtype=float)
    for k, (name, p) in enumerate(zip(names, P, strict=True)):
        if not np.all(np.isfinite(p)):
            raise InputError(name, f": coordinates must be finite numbers, got {list(p)}",
                             objects=(Ref("point", k),))  # fmt: skip
    for i in range(len(P) - 1):
        if math.dist(P[i], P[i + 1]) == 0.0:
            raise InputError(
                names[i], " and ", names[i + 1], " coincide: nothing to route between",
                objects=(Ref("point", i), Ref("point", i + 1)),
            )  # fmt: skip
    return P


def point_names(
    m: int, *, start: str = "start", goal: str = "goal", via: str = "via {}"
) -> list[Name]:
    """The route's points for messages: start, ``m`` waypoints (``("via", i)``, from 1), goal."""
    vias = [Name(("via", i), via.format(i)) for i in range(1, m + 1)]
    return [Name("start", start), *vias, Name("goal", goal)]


def _check_radius(radius: float) -> None:
    if not (math.isfinite(radius) and radius > 0):
        raise InputError(f"minimum turning radius must be a finite number > 0, got {radius}",
                         field="min_radius")  # fmt: skip


def waypoint_route(
    start: ArrayLike,
    goal: ArrayLike,
    via: ArrayLike,
    radius: float,
    *,
    n_headings: int = 72,
) -> tuple[PathGraph, float, NDArray[np.float64]]:
    """The shortest route through waypoints with free headings, as a path graph.

    Parameters
    ----------
    start, goal : array-like, shape (3,)
        Poses ``x, y`` (metres), ``heading`` (radians).
    via : array-like, shape (m, 2)
        Waypoints in order, metres; headings free.
    radius : float
        Minimum turning radius, metres.
    n_headings : int
        Headings per waypoint in the dynamic programme.

    Returns
    -------
    graph : PathGraph
    length : float
        Route length, metres.
    headings : array, shape (m + 2,)
        Heading at start, every waypoint and goal, radians.
    """
    _check_radius(radius)
    start = np.asarray(start, float)
    goal = np.asarray(goal, float)
    V = np.asarray(via, float).reshape(-1, 2)
    for name, pose in ((Name("start"), start), (Name("goal"), goal)):
        if not np.all(np.isfinite(pose)):
            raise InputError(name, f": pose must be finite numbers, got {list(pose)}")
    P = check_points(np.vstack([start[:2], V, goal[:2]]), point_names(len(V)))
    headings, length = optimal_headings(P, start[2], goal[2], radius, n_headings=n_headings)
    turns: list[Turn] = []
    a0 = a1 = 0.0
    for i in range(len(P) - 1):
        s = [*P[i], headings[i]]
        g = [*P[i + 1], headings[i + 1]]
        sol = shortest_dubins(s, g, radius)
        leg, b0, b1 = dubins_turns(s, g, radius, int(sol.word), sol.segments)
        if i == 0:
            a0 = b0
        a1 = b1
        turns.extend(leg)
    return chain_to_graph(turns, a0, a1), length, headings


def _corner_circles(
    P: NDArray, radius: float, names: Sequence[Name]
) -> list[tuple[int, Circle, float]]:
    """Corner circles at interior points with their tangent length along each edge."""
    out = []
    for i in range(1, len(P) - 1):
        u_in = (P[i] - P[i - 1]) / np.linalg.norm(P[i] - P[i - 1])
        u_out = (P[i + 1] - P[i]) / np.linalg.norm(P[i + 1] - P[i])
        turn = math.atan2(u_in[0] * u_out[1] - u_in[1] * u_out[0], float(u_in @ u_out))
        if abs(turn) < 1e-12:
            continue  # straight through: no corner to round
        if abs(turn) > math.pi - _UTURN_ATOL:
            raise InputError(names[i], ": the polyline doubles back; a U-turn cannot be rounded",
                             objects=(Ref("point", i),))  # fmt: skip
        sense = 1 if turn > 0 else -1
        cut = radius * math.tan(abs(turn) / 2)
        centre = P[i] - cut * u_in + sense * radius * np.array([-u_in[1], u_in[0]])
        out.append((i, Circle((float(centre[0]), float(centre[1])), radius, sense), cut))
    # Neighbouring roundings must fit on their shared edge.
    for (i, _, c0), (j, _, c1) in itertools.pairwise(out):
        if j == i + 1:
            have = float(np.linalg.norm(P[j] - P[i]))
            if c0 + c1 > have * (1 + 1e-12):
                raise InputError(
                    "corners at ", names[i], " and ", names[j], f" need {c0 + c1:.3f} m of the "
                    f"{have:.3f} m edge between them for radius {radius:g} m: move them apart "
                    "or lower ", Name("min_radius", "--min-radius"),
                    objects=(Ref("point", i), Ref("point", j)),
                )  # fmt: skip
    return out


def corner_route(
    points: ArrayLike,
    radius: float,
    heading0: float | None = None,
    heading1: float | None = None,
) -> PathGraph:
    """The polyline through ``points`` with each corner rounded by radius ``radius``.

    Parameters
    ----------
    points : array-like, shape (n, 2)
        Start, waypoints, goal; metres; n >= 2.
    radius : float
        Corner radius, metres.
    heading0, heading1 : float or None
        Headings at start and goal, radians; ``None`` follows the first and
        last edge. A heading off the edge is met by a turn on a circle of
        radius ``radius`` at the start (end).

    Returns
    -------
    graph : PathGraph
        Start circle, one circle per corner, goal circle.
    """
    _check_radius(radius)
    P = np.asarray(points, dtype=float).reshape(-1, 2)
    names = point_names(len(P) - 2)
    P = check_points(P, names)
    corners = _corner_circles(P, radius, names)
    first = P[1] - P[0]
    last = P[-1] - P[-2]
    first_cut = corners[0][2] if corners and corners[0][0] == 1 else 0.0
    last_cut = corners[-1][2] if corners and corners[-1][0] == len(P) - 2 else 0.0
    if first_cut > np.linalg.norm(first) * (1 + 1e-12):
        raise InputError("the corner at ", names[1], f" needs {first_cut:.3f} m of the first edge",
                         objects=(Ref("point", 1),))  # fmt: skip
    if last_cut > np.linalg.norm(last) * (1 + 1e-12):
        raise InputError("the corner at ", names[-2], f" needs {last_cut:.3f} m of the last edge",
                         objects=(Ref("point", len(names) - 2),))  # fmt: skip
    h0 = math.atan2(first[1], first[0]) if heading0 is None else heading0
    h1 = math.atan2(last[1], last[0]) if heading1 is None else heading1
    middle = [c for _, c, _ in corners]
    best: tuple[float, PathGraph] | None = None
    for s0 in (1, -1):
        for s1 in (1, -1):
            c0 = (P[0, 0] - s0 * radius * math.sin(h0), P[0, 1] + s0 * radius * math.cos(h0))
            c1 = (P[-1, 0] - s1 * radius * math.sin(h1), P[-1, 1] + s1 * radius * math.cos(h1))
            circles = (Circle(c0, radius, s0), *middle, Circle(c1, radius, s1))
            try:
                graph = PathGraph(circles, False, h0 - s0 * math.pi / 2, h1 - s1 * math.pi / 2)
                length = build_path(graph).total_length
            except InputError:
                continue
            if best is None or length < best[0] - 1e-12:
                best = (length, graph)
    if best is None:
        raise InputError(
            "no rounded route: the start or goal turn overlaps the first or last corner"
        )
    return best[1]
