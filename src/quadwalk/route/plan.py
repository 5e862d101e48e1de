"""One entry point for the three kinds of route, and parsing of the user's
``x,y[,heading_deg]`` text (degrees at this edge, radians inside)."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from quadwalk.errors import InputError
from quadwalk.path.graph import PathGraph, build_path
from quadwalk.route.chain import Turn, chain_to_graph, turns_of_graph
from quadwalk.route.dubins import WORDS, dubins_path_graph, shortest_dubins
from quadwalk.route.obstacles import Obstacles, route_around_obstacles
from quadwalk.route.waypoints import check_points, corner_route, waypoint_route


def parse_point(text: str, name: str, *, heading: bool | None) -> tuple[float, ...]:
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
        ``(x, y)`` metres, or ``(x, y, heading)`` with heading in radians.
    """
    want = {True: "x,y,heading_deg", False: "x,y", None: "x,y or x,y,heading_deg"}[heading]
    parts = [p.strip() for p in text.split(",")]
    allowed = {True: (3,), False: (2,), None: (2, 3)}[heading]
    if len(parts) not in allowed:
        raise InputError(f"{name}: expected {want}, got {text!r}")
    try:
        values = [float(p) for p in parts]
    except ValueError:
        raise InputError(f"{name}: expected numbers {want}, got {text!r}") from None
    if not all(math.isfinite(v) for v in values):
        raise InputError(f"{name}: numbers must be finite, got {text!r}")
    if len(values) == 3:
        values[2] = math.radians(values[2])
    return tuple(values)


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
        Inflated obstacle centres (n, 2) and radii (n,), empty without obstacles.
    """

    graph: PathGraph
    length: float
    mode: str
    detail: str
    via: NDArray[np.float64] = field(default_factory=lambda: np.zeros((0, 2)))
    inflated: tuple[NDArray[np.float64], NDArray[np.float64]] = field(
        default_factory=lambda: (np.zeros((0, 2)), np.zeros(0))
    )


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
    """
    if not (math.isfinite(radius) and radius > 0):
        raise InputError(f"--min-radius must be a finite number > 0, got {radius:g}")
    V = np.asarray(via, float).reshape(-1, 2)
    if n_headings < 4:
        raise InputError(f"--headings must be at least 4, got {n_headings}")
    if obstacles is not None and corners:
        raise InputError("--obstacles cannot be combined with --corners (yet)")
    if corners:
        h0 = start[2] if len(start) == 3 else None
        h1 = goal[2] if len(goal) == 3 else None
        graph = corner_route(np.vstack([start[:2], V, goal[:2]]), radius, h0, h1)
        n = len(graph.circles) - 2
        length = build_path(graph).total_length
        detail = f"{n} rounded corner{'' if n == 1 else 's'} of radius {radius:g} m"
        return RoutePlan(graph, length, "corners", detail, V)
    for name, pose in (("--start", start), ("--goal", goal)):
        if len(pose) != 3:
            raise InputError(f"{name}: a heading is needed (x,y,heading_deg) unless --corners")
    if obstacles is not None and len(V):
        return _via_around_obstacles(start, goal, radius, V, obstacles, margin)
    if obstacles is not None:
        r = route_around_obstacles(start, goal, radius, obstacles, margin=margin)
        n = len(r.graph.circles) - 2
        return RoutePlan(
            r.graph,
            r.length,
            "obstacles",
            f"around {len(r.radii)} inflated circles, along {n} of them",
            V,
            (r.centers, r.radii),
        )
    if len(V):
        graph, length, headings = waypoint_route(start, goal, V, radius, n_headings=n_headings)
        hd = ", ".join(f"{math.degrees(h) % 360:.2f}" for h in headings[1:-1])
        return RoutePlan(graph, length, "waypoints", f"headings at waypoints (deg): {hd}", V)
    if math.dist(start[:2], goal[:2]) == 0 and (start[2] - goal[2]) % (2 * math.pi) == 0:
        raise InputError("--start and --goal are the same pose: nothing to route")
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


def _via_around_obstacles(
    start: Sequence[float],
    goal: Sequence[float],
    radius: float,
    V: NDArray[np.float64],
    obstacles: Obstacles,
    margin: float,
) -> RoutePlan:
    """Legs around the obstacles from pose to pose, through each waypoint in turn.

    The heading at a waypoint is fixed along the bisector of the polyline
    (not optimised as without obstacles): each leg is then the shortest route
    among the obstacles between two poses, and the legs join on one circle or
    on two circles touching at the waypoint.
    """
    names = ["--start", *[f"--via #{i}" for i in range(1, len(V) + 1)], "--goal"]
    pts = check_points(np.vstack([start[:2], V, goal[:2]]), names)
    h = via_headings(pts)
    poses = [tuple(start), *[(x, y, a) for (x, y), a in zip(V, h, strict=True)], tuple(goal)]
    turns: list[Turn] = []
    length = 0.0
    a_start = a_end = 0.0
    centers = radii = None
    for k in range(len(poses) - 1):
        leg = route_around_obstacles(
            poses[k], poses[k + 1], radius, obstacles, margin=margin, names=(names[k], names[k + 1])
        )
        t, a0, a_end = turns_of_graph(leg.graph)
        if k == 0:
            a_start = a0
        turns.extend(t)
        length += leg.length
        centers, radii = leg.centers, leg.radii
    graph = chain_to_graph(turns, a_start, a_end)
    hd = ", ".join(f"{math.degrees(a) % 360:.2f}" for a in h)
    through = f"{len(V)} waypoint{'' if len(V) == 1 else 's'}"
    detail = f"around {len(radii)} inflated circles, through {through} (headings {hd} deg)"
    return RoutePlan(graph, length, "obstacles", detail, V, (centers, radii))
