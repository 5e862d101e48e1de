"""One entry point for the three kinds of route, and parsing of the user's
``x,y[,heading_deg]`` text (degrees at this edge, radians inside)."""

from __future__ import annotations

import dataclasses
import math
import threading
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from quadwalk.errors import CancelledError, InputError, Name
from quadwalk.path.graph import PathGraph, build_path
from quadwalk.route.chain import Turn, chain_to_graph, drop_empty_arcs, turns_of_graph
from quadwalk.route.dubins import WORDS, dubins_path_graph, shortest_dubins
from quadwalk.route.obstacles import (
    MAX_COORD,
    MAX_RADIUS,
    Obstacles,
    Route,
    routes_between,
    show_number,
)
from quadwalk.route.waypoints import check_points, corner_route, point_names, waypoint_route

#: Headings must lie within this many degrees of zero.
MAX_HEADING_DEG = 1e6


def _quote(text: str, limit: int = 60) -> str:
    """``text`` quoted for a message, its middle cut out when long."""
    if len(text) > limit:
        text = f"{text[: limit // 2]}...{text[-limit // 4 :]} ({len(text)} characters)"
    return repr(text)


def parse_point(text: str, name: str | Name, *, heading: bool | None) -> tuple[float, ...]:
    """Parse ``"x,y"`` or ``"x,y,heading_deg"``.

    Parameters
    ----------
    text : str
    name : str
        Option name for messages, e.g. ``"--start"``.
    heading : bool or None
        True: the heading is required; False: not allowed; None: optional.

    Returns
    -------
    values : tuple of float
        ``(x, y)`` metres within :data:`~quadwalk.route.obstacles.MAX_COORD`,
        or ``(x, y, heading)`` with the heading (given within
        :data:`MAX_HEADING_DEG` degrees) in radians.
    """
    want = {True: "x,y,heading_deg", False: "x,y", None: "x,y or x,y,heading_deg"}[heading]
    parts = [p.strip() for p in text.split(",")]
    allowed = {True: (3,), False: (2,), None: (2, 3)}[heading]
    if len(parts) not in allowed:
        raise InputError(name, f": expected {want}, got {_quote(text)}")
    try:
        values = [float(p) for p in parts]
    except ValueError:
        raise InputError(name, f": expected numbers {want}, got {_quote(text)}") from None
    if any(math.isnan(v) for v in values):
        raise InputError(name, f": numbers must be finite, got {_quote(text)}")
    # Out of range includes infinite: "1e400" and 400 digits both parse as inf.
    if not all(abs(v) <= MAX_COORD for v in values[:2]):
        raise InputError(name, f": x and y must be within {MAX_COORD:g} m, got {_quote(text)}")
    if len(values) == 3:
        if abs(values[2]) > MAX_HEADING_DEG:
            raise InputError(
                name, f": the heading must be within {MAX_HEADING_DEG:g} degrees, "
                f"got {_quote(text)}"
            )  # fmt: skip
        values[2] = math.radians(values[2])
    return tuple(values)


def _check_pose(pose: Sequence[float], name: Name) -> None:
    """InputError unless ``pose`` is 2 or 3 finite numbers, x and y within MAX_COORD."""
    ok = all(
        not isinstance(v, bool) and isinstance(v, int | float | np.floating | np.integer)
        for v in pose
    )
    # Compare before converting: float() of a 400-digit integer overflows.
    ok = ok and all(-MAX_COORD <= v <= MAX_COORD for v in pose[:2])
    ok = ok and all(-1e300 < v < 1e300 for v in pose[2:])  # False for NaN and inf
    if not ok:
        shown = ", ".join(show_number(v) for v in pose)
        raise InputError(
            name, f": x and y must be numbers within {MAX_COORD:g} m and the heading "
            f"a finite number, got ({shown})"
        )  # fmt: skip


@dataclass(frozen=True)
class RoutePlan:
    """A generated route and what it was made from.

    Attributes
    ----------
    graph : PathGraph
    length : float
        Metres, from the solver (the built path has the same length).
    mode : str
        ``"dubins"``, ``"waypoints"``, ``"corners"`` or ``"obstacles"``.
    detail : str
        One line for people (Dubins word, headings chosen, ...).
    via : array, shape (m, 2)
    inflated : tuple of arrays
        The route circles among obstacles (inflated obstacle circles and
        polygon vertex circles): centres (n, 2) and radii (n,), metres; empty
        without obstacles.
    polygons : tuple of array, shape (k_i, 2)
        The polygons avoided, metres ...
    polygon_margin : float
        ... by at least this, metres.
    """

    graph: PathGraph
    length: float
    mode: str
    detail: str
    via: NDArray[np.float64] = field(default_factory=lambda: np.zeros((0, 2)))
    inflated: tuple[NDArray[np.float64], NDArray[np.float64]] = field(
        default_factory=lambda: (np.zeros((0, 2)), np.zeros(0))
    )
    polygons: tuple[NDArray[np.float64], ...] = ()
    polygon_margin: float = 0.0


def plan_route(
    start: Sequence[float],
    goal: Sequence[float],
    radius: float,
    *,
    via: Sequence[Sequence[float]] = (),
    corners: bool = False,
    obstacles: Obstacles | None = None,
    margin: float = 0.0,
    n_headings: int = 72,
    cancel: threading.Event | None = None,
    deadline: float | None = None,
) -> RoutePlan:
    """Generate a route: pose to pose, through waypoints, or around obstacles.

    Parameters
    ----------
    start, goal : sequence of float, length 3 (length 2 allowed with ``corners``)
        ``x, y`` metres, heading radians.
    radius : float
        Minimum turning radius, metres.
    via : array-like, shape (m, 2)
        Waypoints, metres.
    corners : bool
        Keep the polyline start-via-goal and round its corners.
    obstacles : Obstacles or None
    margin : float
        Dog half-width plus clearance, metres (obstacles only).
    n_headings : int
        Heading grid of the waypoint dynamic programme.
    cancel : threading.Event or None
        Looked at between chunks of work: once set, planning stops within
        about 0.1 s with :class:`~quadwalk.errors.CancelledError`.
    deadline : float or None
        A :func:`time.monotonic` time: planning still running then stops with
        :class:`~quadwalk.errors.WorkLimitError` ("route planning took longer
        than N s").

    Raises
    ------
    InputError
        Bad input, or no route.
    WorkLimitError
        The obstacles need more work than the budget of
        :mod:`quadwalk.route.obstacles` allows (checked before the work where
        it can be), or the deadline passed.
    CancelledError
        ``cancel`` was set.

    Arcs that sweep nothing (a route running straight past a circle) are left
    out of the graph (:func:`~quadwalk.route.chain.drop_empty_arcs`).
    """
    plan = _plan(start, goal, radius, via, corners, obstacles, margin, n_headings, cancel, deadline)
    return dataclasses.replace(plan, graph=drop_empty_arcs(plan.graph))


def _plan(
    start: Sequence[float],
    goal: Sequence[float],
    radius: float,
    via: Sequence[Sequence[float]],
    corners: bool,
    obstacles: Obstacles | None,
    margin: float,
    n_headings: int,
    cancel: threading.Event | None,
    deadline: float | None,
) -> RoutePlan:
    if cancel is not None and cancel.is_set():
        raise CancelledError("route planning cancelled")
    min_radius = Name("min_radius", "--min-radius")
    if isinstance(radius, bool) or not isinstance(radius, int | float | np.floating | np.integer):
        raise InputError(min_radius, f" must be a number, got {radius!r}")
    if not 0 < radius <= MAX_RADIUS:  # False for NaN; no float() of a huge integer
        raise InputError(
            min_radius, f" must be a finite number > 0 and at most {MAX_RADIUS:g} m, "
            f"got {show_number(radius)}"
        )  # fmt: skip
    radius = float(radius)
    names = point_names(len(via), start="--start", goal="--goal", via="--via #{}")
    _check_pose(start, names[0])
    _check_pose(goal, names[-1])
    for name, v in zip(names[1:-1], via, strict=True):
        _check_pose(v, name)
    V = np.asarray(via, float).reshape(-1, 2)
    if n_headings < 4:
        raise InputError(Name("headings", "--headings"), f" must be at least 4, got {n_headings}")
    if obstacles is not None and corners:
        raise InputError(Name("obstacles", "--obstacles"), " cannot be combined with ",
                         Name("corners", "--corners"), " (yet)")  # fmt: skip
    if corners:
        h0 = start[2] if len(start) == 3 else None
        h1 = goal[2] if len(goal) == 3 else None
        graph = corner_route(np.vstack([start[:2], V, goal[:2]]), radius, h0, h1)
        n = len(graph.circles) - 2
        length = build_path(graph).total_length
        detail = f"{n} rounded corner{'' if n == 1 else 's'} of radius {radius:g} m"
        return RoutePlan(graph, length, "corners", detail, V)
    for name, pose in ((names[0], start), (names[-1], goal)):
        if len(pose) != 3:
            raise InputError(name, ": a heading is needed (x,y,heading_deg) unless ",
                             Name("corners", "--corners"), field=name)  # fmt: skip
    if obstacles is not None and len(V):
        return _via_around_obstacles(start, goal, radius, V, obstacles, margin, cancel, deadline)
    if obstacles is not None:
        (r,) = routes_between(
            [start, goal], radius, obstacles, margin=margin, names=point_names(0),
            cancel=cancel, deadline=deadline,
        )  # fmt: skip
        n = len(r.graph.circles) - 2
        return RoutePlan(
            r.graph,
            r.length,
            "obstacles",
            f"around {_around(obstacles, r)}, along {n} of them",
            V,
            (r.centers, r.radii),
            r.polygons,
            r.polygon_margin,
        )
    if len(V):
        graph, length, headings = waypoint_route(start, goal, V, radius, n_headings=n_headings)
        hd = ", ".join(f"{math.degrees(h) % 360:.2f}" for h in headings[1:-1])
        return RoutePlan(graph, length, "waypoints", f"headings at waypoints (deg): {hd}", V)
    if math.dist(start[:2], goal[:2]) == 0 and (start[2] - goal[2]) % (2 * math.pi) == 0:
        raise InputError(names[0], " and ", names[-1], " are the same pose: nothing to route")
    sol = shortest_dubins(start, goal, radius)
    graph = dubins_path_graph(start, goal, radius)
    word = WORDS[int(sol.word)]
    segs = ", ".join(f"{v:.3f}" for v in sol.segments)
    return RoutePlan(graph, float(sol.length), "dubins", f"Dubins {word} ({segs} m)", V)


def via_headings(points: NDArray[np.float64]) -> NDArray[np.float64]:
    """Headings at the inner points of a polyline: along the bisector of its legs.

    Parameters
    ----------
    points : array, shape (m + 2, 2)
        Start, m waypoints, goal; metres.

    Returns
    -------
    headings : array, shape (m,)
        Radians; where the polyline turns back on itself, along the incoming leg.
    """
    d = np.diff(points, axis=0)
    d = d / np.linalg.norm(d, axis=1, keepdims=True)
    b = d[:-1] + d[1:]
    back = np.linalg.norm(b, axis=1) < 1e-9
    b[back] = d[:-1][back]
    return np.arctan2(b[:, 1], b[:, 0])


def _around(obstacles: Obstacles, route: Route) -> str:
    """What a route went around, for the plan's detail line."""
    if not obstacles.polygons:
        return f"{len(route.radii)} inflated circles"
    n, k = len(obstacles.radii), len(obstacles.polygons)
    circles = f"{n} circle{'' if n == 1 else 's'} and " if n else ""
    return f"{circles}{k} polygon{'' if k == 1 else 's'} ({len(route.radii)} route circles)"


def _via_around_obstacles(
    start: Sequence[float],
    goal: Sequence[float],
    radius: float,
    V: NDArray[np.float64],
    obstacles: Obstacles,
    margin: float,
    cancel: threading.Event | None,
    deadline: float | None,
) -> RoutePlan:
    """Legs around the obstacles from pose to pose, through each waypoint in turn.

    The heading at a waypoint is fixed along the bisector of the polyline
    (not optimised as without obstacles): each leg is then the shortest route
    among the obstacles between two poses, and the legs join on one circle or
    on two circles touching at the waypoint. The obstacles' tangent graph is
    built once for all legs.
    """
    names = point_names(len(V), start="--start", goal="--goal", via="--via #{}")
    pts = check_points(np.vstack([start[:2], V, goal[:2]]), names)
    h = via_headings(pts)
    poses = [tuple(start), *[(x, y, a) for (x, y), a in zip(V, h, strict=True)], tuple(goal)]
    legs = routes_between(
        poses, radius, obstacles, margin=margin, names=names, cancel=cancel, deadline=deadline
    )
    turns: list[Turn] = []
    length = 0.0
    a_start = a_end = 0.0
    for k, leg in enumerate(legs):
        t, a0, a_end = turns_of_graph(leg.graph)
        if k == 0:
            a_start = a0
        turns.extend(t)
        length += leg.length
    graph = chain_to_graph(turns, a_start, a_end)
    hd = ", ".join(f"{math.degrees(a) % 360:.2f}" for a in h)
    through = f"{len(V)} waypoint{'' if len(V) == 1 else 's'}"
    last = legs[-1]
    detail = f"around {_around(obstacles, last)}, through {through} (headings {hd} deg)"
    return RoutePlan(
        graph, length, "obstacles", detail, V, (last.centers, last.radii), last.polygons,
        last.polygon_margin,
    )  # fmt: skip
