"""A route as a chain of turns on directed circles, turned into a path graph.

Every route this package generates is a sequence of arcs on directed circles
joined by their common tangents, starting at a pose on the first circle and
ending at a pose on the last. A :class:`Turn` is one arc: its circle and how
far it sweeps. :func:`chain_to_graph` makes the :class:`PathGraph` of a chain,
merging consecutive turns on the same circle (a waypoint in the middle of an
arc) and keeping the graph representable: a path graph sweeps each arc by less
than a full turn and needs at least two circles.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from quadwalk.path.geometry import directed_tangents
from quadwalk.path.graph import Circle, PathGraph, build_path

TWO_PI = 2.0 * math.pi
#: Sweeps within this of a full turn cannot be one path graph arc.
FULL_TURN_ATOL = 1e-9
#: Circles whose centres are closer than this times their radius are one circle.
SAME_CIRCLE_RTOL = 1e-9
#: Arcs sweeping less than this (radians) are dropped from a finished route: the
#: tangents either side are then collinear to within R * 1e-6 m, and the one line
#: replacing them passes inside the circle by at most R * 1e-13 m.
EMPTY_SWEEP = 1e-6


@dataclass(frozen=True)
class Turn:
    """One arc of a route.

    Parameters
    ----------
    center : tuple of float, shape (2,)
        Metres.
    radius : float
        Metres, > 0.
    sense : int
        +1 counter-clockwise (left), -1 clockwise (right).
    sweep : float
        Radians turned along the circle, in ``[0, 2 pi)``.
    """

    center: tuple[float, float]
    radius: float
    sense: int
    sweep: float

    def same_circle(self, other: Turn) -> bool:
        """Whether both turns lie on the same directed circle."""
        return (
            self.sense == other.sense
            and abs(self.radius - other.radius) <= SAME_CIRCLE_RTOL * self.radius
            and math.dist(self.center, other.center) <= SAME_CIRCLE_RTOL * self.radius
        )


def _touching(center: Sequence[float], radius: float, sense: int, angle: float) -> Circle:
    """The circle of equal radius and opposite sense touching at ``angle``."""
    c = (
        center[0] + 2.0 * radius * math.cos(angle),
        center[1] + 2.0 * radius * math.sin(angle),
    )
    return Circle(c, radius, -sense)


def _entry_angle(prev: Circle, cur: Circle) -> float:
    _, p_b, _, _ = directed_tangents(
        prev.center, prev.radius, prev.sense, cur.center, cur.radius, cur.sense
    )
    return math.atan2(p_b[1] - cur.center[1], p_b[0] - cur.center[0])


def chain_to_graph(turns: Sequence[Turn], start_angle: float, end_angle: float) -> PathGraph:
    """The open path graph walking a chain of turns.

    Parameters
    ----------
    turns : sequence of Turn
        In travel order; consecutive turns on different circles are joined by
        their directed common tangent.
    start_angle : float
        Where the route starts on the first circle, radians ccw from +x.
    end_angle : float
        Where it ends on the last circle, radians.

    Returns
    -------
    graph : PathGraph
        Consecutive turns on one circle become one circle whose sweeps add; if
        they add up to a full turn or more, an opposite circle touching at the
        junction splits the arc (a zero-length arc, zero-length tangents). A
        chain on a single circle gets an opposite circle touching at the end.
    """
    circles: list[Circle] = []
    sweeps: list[float] = []
    entry = start_angle
    for turn in turns:
        circle = Circle((float(turn.center[0]), float(turn.center[1])), turn.radius, turn.sense)
        if circles and turns_match(circles[-1], circle):
            total = sweeps[-1] + turn.sweep
            if total < TWO_PI - FULL_TURN_ATOL:
                sweeps[-1] = total
                continue
            last = circles[-1]
            junction = entry + last.sense * sweeps[-1]
            circles.append(_touching(last.center, last.radius, last.sense, junction))
            sweeps.append(0.0)
            circles.append(last)
            sweeps.append(turn.sweep)
            entry = junction
            continue
        if circles:
            entry = _entry_angle(circles[-1], circle)
        circles.append(circle)
        sweeps.append(turn.sweep)
    if len(circles) == 1:
        last = circles[0]
        circles.append(_touching(last.center, last.radius, last.sense, end_angle))
        end_angle = end_angle + math.pi
    return PathGraph(tuple(circles), False, float(start_angle), float(end_angle))


def drop_empty_arcs(graph: PathGraph) -> PathGraph:
    """``graph`` without the arcs that sweep (almost) nothing: same path, no 0° arcs.

    A shortest route that runs straight past a circle (two collinear tangents
    touching it at one point, as along a polygon's edge between its corner
    circles) turns on it by zero. An inner such circle is left out (the tangent
    between its neighbours is the same line); on the first or last circle the
    open path starts or ends at the tangent point instead (``start_angle`` /
    ``end_angle`` None). Closed graphs are returned unchanged.
    """
    if graph.closed:
        return graph
    path = build_path(graph)
    arcs = np.flatnonzero(path.is_arc)
    empty = set(path.circle[arcs[np.abs(path.sweep[arcs]) < EMPTY_SWEEP]].tolist())
    if not empty:
        return graph
    n = len(graph.circles)
    keep = tuple(c for i, c in enumerate(graph.circles) if i in (0, n - 1) or i not in empty)
    start = None if 0 in empty else graph.start_angle
    end = None if n - 1 in empty else graph.end_angle
    return PathGraph(keep, False, start, end)


def turns_match(a: Circle, b: Circle) -> bool:
    """Whether two path graph circles are the same directed circle."""
    ta = Turn(a.center, a.radius, a.sense, 0.0)
    return ta.same_circle(Turn(b.center, b.radius, b.sense, 0.0))


def turns_of_graph(graph: PathGraph) -> tuple[list[Turn], float, float]:
    """The chain of turns an open path graph walks, and its start and end angles.

    The inverse of :func:`chain_to_graph` (up to merging): legs routed
    separately become one route by concatenating their turns, when each leg
    ends at the pose where the next begins.

    Returns
    -------
    turns : list of Turn
        One per circle, in travel order (zero sweeps included).
    start_angle, end_angle : float
        Radians ccw from +x on the first and the last circle.
    """
    if graph.closed:
        raise ValueError("turns_of_graph takes an open path graph")
    path = build_path(graph)
    sweeps = np.zeros(len(graph.circles))
    arcs = np.flatnonzero(path.is_arc)
    sweeps[path.circle[arcs]] = np.abs(path.sweep[arcs])
    turns = [
        Turn(c.center, c.radius, c.sense, float(w))
        for c, w in zip(graph.circles, sweeps, strict=True)
    ]
    first, last = graph.circles[0], graph.circles[-1]
    p0, p1 = path.start[0], path.end[-1]
    a0 = math.atan2(p0[1] - first.center[1], p0[0] - first.center[0])
    a1 = math.atan2(p1[1] - last.center[1], p1[0] - last.center[0])
    return turns, a0, a1
