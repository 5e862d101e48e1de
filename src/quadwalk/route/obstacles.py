"""Shortest routes around obstacles through the graph of common tangents.

Obstacles are circles and polygons on the ground. Each is *inflated* by the
dog's half-width plus a clearance, and every inflated circle gets at least the
minimum turning radius ``R``, so the dog can walk along its rim. Polygons are
covered by circles centred on their boundary (the interior is enclosed by the
ring of circles, so a route from outside can never enter it).

The route starts on a circle of radius ``R`` through the start pose (left or
right turn), leaves it along a common tangent, follows inflated obstacle
circles (counter-clockwise: the obstacle on the left; clockwise: on the right)
joined by common tangents, and ends on a circle of radius ``R`` through the
goal pose. These are exactly the paper's primitives, so the result is a
:class:`~quadwalk.path.PathGraph`. The graph searched has a node at every
tangent point; its edges are the collision-free tangents and the arcs between
neighbouring tangent points on each circle that enter no other obstacle.
Dijkstra's algorithm (``scipy.sparse.csgraph``) finds the shortest route in
this graph. It is the shortest route made of these pieces; with a turning
radius the free-space optimum may also use arc-arc-arc pieces near the start
and goal, which this graph leaves out.
"""

from __future__ import annotations

import itertools
import json
import math
from dataclasses import dataclass, field
from pathlib import Path as FilePath
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import dijkstra

from quadwalk.errors import InputError
from quadwalk.path.geometry import directed_tangents
from quadwalk.path.graph import Circle, PathGraph
from quadwalk.route.chain import TWO_PI
from quadwalk.util import parse_json, read_text

#: Relative tolerance for grazing contact: touching an inflated obstacle is allowed.
CONTACT_RTOL = 1e-9
#: Boundary cover circles per polygon at most (before the turning radius decides).
POLYGON_COVER_MAX = 64


@dataclass(frozen=True, eq=False)
class Obstacles:
    """Obstacles as given by the user (not inflated).

    Parameters
    ----------
    centers : array, shape (n, 2)
        Circle obstacle centres, metres.
    radii : array, shape (n,)
        Circle obstacle radii, metres, > 0.
    polygons : tuple of array, shape (k_i, 2)
        Polygon obstacles, vertices in order, metres.
    """

    centers: NDArray[np.float64] = field(default_factory=lambda: np.zeros((0, 2)))
    radii: NDArray[np.float64] = field(default_factory=lambda: np.zeros(0))
    polygons: tuple[NDArray[np.float64], ...] = ()
    numbers: tuple[int, ...] = ()

    @property
    def names(self) -> list[str]:
        """``"obstacle i"`` for the circles, then the polygons; ``i`` counts from 1
        in the order of the file (``numbers``) when read from one."""
        k = len(self.radii) + len(self.polygons)
        numbers = self.numbers if len(self.numbers) == k else range(1, k + 1)
        return [f"obstacle {i}" for i in numbers]


def _number(v: Any, where: str) -> float:
    if isinstance(v, bool) or not isinstance(v, int | float):
        raise InputError(f"{where} must be a number, got {json.dumps(v)}")
    f = float(v)
    if not math.isfinite(f):
        raise InputError(f"{where} must be a finite number, got {v}")
    return f


def _point(v: Any, where: str) -> list[float]:
    if not isinstance(v, list) or len(v) != 2:
        raise InputError(f"{where} must be a list of two numbers [x, y], got {json.dumps(v)}")
    return [_number(v[0], where), _number(v[1], where)]


def obstacles_from_json(data: Any) -> Obstacles:
    """Validate decoded obstacle JSON.

    The document is a list (or ``{"obstacles": [...]}``) whose items are
    circles ``{"center": [x, y], "radius": r}`` or polygons
    ``{"polygon": [[x, y], ...]}`` (at least three vertices), metres.
    """
    if isinstance(data, dict):
        if set(data) != {"obstacles"}:
            raise InputError("the document must be a list of obstacles or {'obstacles': [...]}")
        data = data["obstacles"]
    if not isinstance(data, list):
        raise InputError("the document must be a list of obstacles or {'obstacles': [...]}")
    centers, radii, polys = [], [], []
    circle_no, polygon_no = [], []
    for i, item in enumerate(data, 1):
        name = f"obstacle {i}"
        if not isinstance(item, dict):
            raise InputError(f"{name}: must be an object with 'center' and 'radius' or 'polygon'")
        if "polygon" in item:
            if set(item) != {"polygon"}:
                raise InputError(f"{name}: a polygon has only the field 'polygon'")
            verts = item["polygon"]
            if not isinstance(verts, list) or len(verts) < 3:
                raise InputError(f"{name}: 'polygon' must list at least three [x, y] vertices")
            P = np.array([_point(v, f"{name}: vertex {j}") for j, v in enumerate(verts, 1)])
            if _polygon_area(P) == 0.0:
                raise InputError(f"{name}: the polygon has zero area")
            polys.append(P)
            polygon_no.append(i)
        else:
            bad = sorted(set(item) - {"center", "radius"})
            if bad:
                raise InputError(f"{name}: unknown field {bad[0]!r}")
            for key in ("center", "radius"):
                if key not in item:
                    raise InputError(f"{name}: missing field {key!r}")
            c = _point(item["center"], f"{name}: center")
            r = _number(item["radius"], f"{name}: radius")
            if r <= 0:
                raise InputError(f"{name}: radius must be > 0, got {r:g}")
            centers.append(c)
            radii.append(r)
            circle_no.append(i)
    return Obstacles(
        np.array(centers, float).reshape(-1, 2),
        np.array(radii, float),
        tuple(polys),
        (*circle_no, *polygon_no),
    )


def load_obstacles(file: str | FilePath) -> Obstacles:
    """Read an obstacle JSON file; errors are prefixed with the file name."""
    text = read_text(file)
    try:
        return obstacles_from_json(parse_json(text))
    except InputError as e:
        raise InputError(f"{file}: {e}") from None


def _polygon_area(P: NDArray) -> float:
    x, y = P[:, 0], P[:, 1]
    return 0.5 * float(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1)))


def points_in_polygon(points: ArrayLike, P: NDArray) -> NDArray[np.bool_]:
    """Even-odd test: which points lie inside polygon ``P``.

    Parameters
    ----------
    points : array-like, shape (..., 2)
    P : array, shape (k, 2)

    Returns
    -------
    inside : array of bool, shape (...)
    """
    q = np.asarray(points, float)[..., None, :]
    a, b = P, np.roll(P, -1, axis=0)
    crosses = (a[:, 1] > q[..., 1]) != (b[:, 1] > q[..., 1])
    with np.errstate(divide="ignore", invalid="ignore"):
        x_at = a[:, 0] + (q[..., 1] - a[:, 1]) * (b[:, 0] - a[:, 0]) / (b[:, 1] - a[:, 1])
    return np.count_nonzero(crosses & (q[..., 0] < x_at), axis=-1) % 2 == 1


def cover_polygon(P: NDArray, radius: float) -> tuple[NDArray[np.float64], float]:
    """Circles of one radius centred on a polygon's boundary, covering it.

    Parameters
    ----------
    P : array, shape (k, 2)
        Vertices, metres.
    radius : float
        Wanted cover radius, metres; raised so that at most
        :data:`POLYGON_COVER_MAX` circles are needed.

    Returns
    -------
    centers : array, shape (m, 2)
        Spaced at most ``2 radius`` apart along the boundary (vertices included).
    radius : float
        The cover radius used, metres.
    """
    edges = np.roll(P, -1, axis=0) - P
    lengths = np.linalg.norm(edges, axis=1)
    perimeter = float(lengths.sum())
    a = max(radius, perimeter / (2 * POLYGON_COVER_MAX))
    pts = []
    for p, e, L in zip(P, edges, lengths, strict=True):
        n = max(1, math.ceil(L / (2 * a)))
        t = np.arange(n) / n
        pts.append(p + t[:, None] * e)
    return np.concatenate(pts), a


def inflate(
    obstacles: Obstacles, margin: float, min_radius: float
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.intp]]:
    """Inflated obstacle circles the route may touch but not enter.

    Parameters
    ----------
    obstacles : Obstacles
    margin : float
        Half-width of the dog plus clearance, metres, >= 0.
    min_radius : float
        Minimum turning radius, metres.

    Returns
    -------
    centers : array, shape (n, 2)
    radii : array, shape (n,)
        ``max(r + margin, min_radius)``, metres.
    source : array of int, shape (n,)
        Index into :attr:`Obstacles.names` of the obstacle each circle covers.
        Circles lying inside another inflated circle are dropped.
    """
    C = [obstacles.centers]
    R = [np.maximum(obstacles.radii + margin, min_radius)]
    src = [np.arange(len(obstacles.radii))]
    for j, P in enumerate(obstacles.polygons):
        centers, a = cover_polygon(P, max(min_radius - margin, 0.0))
        C.append(centers)
        R.append(np.full(len(centers), max(a + margin, min_radius)))
        src.append(np.full(len(centers), len(obstacles.radii) + j))
    centers = np.concatenate(C).reshape(-1, 2)
    radii = np.concatenate(R)
    source = np.concatenate(src).astype(np.intp)
    # Drop circles inside others (keep the first of identical ones).
    if len(radii) > 1:
        D = np.linalg.norm(centers[:, None] - centers[None], axis=-1)
        inside = D + radii[:, None] <= radii[None, :] * (1 + 1e-12)
        n = len(radii)
        same = inside & inside.T
        inside &= ~same | (np.arange(n)[:, None] > np.arange(n)[None, :])
        np.fill_diagonal(inside, False)
        keep = ~inside.any(axis=1)
        centers, radii, source = centers[keep], radii[keep], source[keep]
    return centers, radii, source


def segments_clear(
    p: NDArray, q: NDArray, centers: NDArray, radii: NDArray, *, chunk: int = 1 << 20
) -> NDArray[np.bool_]:
    """Which segments enter no circle (touching is allowed).

    Parameters
    ----------
    p, q : array, shape (M, 2)
        Segment ends, metres.
    centers : array, shape (n, 2)
    radii : array, shape (n,)

    Returns
    -------
    clear : array of bool, shape (M,)
    """
    M, n = len(p), len(radii)
    clear = np.ones(M, bool)
    if n == 0 or M == 0:
        return clear
    d = q - p
    L = np.linalg.norm(d, axis=1)
    with np.errstate(invalid="ignore", divide="ignore"):
        u = np.where(L[:, None] > 0, d / L[:, None], 0.0)
    limit = (radii * radii * (1 - 2 * CONTACT_RTOL))[None, :]
    cx, cy = centers[:, 0][None, :], centers[:, 1][None, :]
    rmax = float(radii.max())
    step = max(1, chunk // n)
    for i in range(0, M, step):
        sl = slice(i, i + step)
        # Broad phase: segment bounding boxes against circle centres.
        lo = np.minimum(p[sl], q[sl]) - rmax
        hi = np.maximum(p[sl], q[sl]) + rmax
        near = (cx > lo[:, :1]) & (cx < hi[:, :1]) & (cy > lo[:, 1:]) & (cy < hi[:, 1:])
        si, ci = np.nonzero(near)
        si_g = si + i
        wx = centers[ci, 0] - p[si_g, 0]
        wy = centers[ci, 1] - p[si_g, 1]
        proj = wx * u[si_g, 0] + wy * u[si_g, 1]
        t = np.clip(proj, 0.0, L[si_g])
        d2 = wx * wx + wy * wy - t * (2 * proj - t)
        hit = d2 < limit[0, ci]
        clear[si_g[hit]] = False
    return clear


def _arc_key(angle: NDArray, origin: NDArray, sense: NDArray) -> NDArray:
    """Angle travelled from ``origin`` in the circle's sense, in [0, 2 pi)."""
    k = np.mod(sense * (angle - origin), TWO_PI)
    return np.where(k > TWO_PI - 1e-12, 0.0, k)


def _blocked_centres(
    c: NDArray, r: NDArray, centers: NDArray, radii: NDArray, skip: NDArray | None = None
) -> tuple[NDArray[np.intp], NDArray[np.float64]]:
    """Where obstacles cut into circles: (circle index, angle of the cut's middle)."""
    D = np.linalg.norm(c[:, None] - centers[None], axis=-1)
    cut = (D < (r[:, None] + radii[None]) * (1 - CONTACT_RTOL)) & (D + radii[None] > r[:, None])
    if skip is not None:
        cut &= skip
    i, k = np.nonzero(cut)
    ang = np.arctan2(centers[k, 1] - c[i, 1], centers[k, 0] - c[i, 0])
    return i, ang


@dataclass(frozen=True)
class Route:
    """A route around obstacles.

    Attributes
    ----------
    graph : PathGraph
    length : float
        Metres, as found by the search.
    centers, radii : array, shapes (n, 2), (n,)
        The inflated obstacle circles it avoids.
    """

    graph: PathGraph
    length: float
    centers: NDArray[np.float64]
    radii: NDArray[np.float64]


def route_around_obstacles(
    start: ArrayLike,
    goal: ArrayLike,
    radius: float,
    obstacles: Obstacles,
    *,
    margin: float = 0.0,
    names: tuple[str, str] = ("start", "goal"),
) -> Route:
    """The shortest route of tangents and arcs from start pose to goal pose.

    Parameters
    ----------
    start, goal : array-like, shape (3,)
        Poses ``x, y`` (metres), ``heading`` (radians).
    radius : float
        Minimum turning radius ``R``, metres.
    obstacles : Obstacles
    margin : float
        Dog half-width plus clearance, metres, >= 0.
    names : (str, str)
        What messages call the two poses (a leg between waypoints is not
        from "start" to "goal").

    Returns
    -------
    Route

    Raises
    ------
    InputError
        Start or goal inside an inflated obstacle, or no route.
    """
    if not (math.isfinite(radius) and radius > 0):
        raise InputError(f"minimum turning radius must be a finite number > 0, got {radius}")
    if not (math.isfinite(margin) and margin >= 0):
        raise InputError(f"obstacle margin must be a finite number >= 0, got {margin}")
    start = np.asarray(start, float)
    goal = np.asarray(goal, float)
    for name, pose in zip(names, (start, goal), strict=True):
        if not np.all(np.isfinite(pose)):
            raise InputError(f"{name}: pose must be finite numbers, got {list(pose)}")
    if math.dist(start[:2], goal[:2]) == 0 and start[2] == goal[2]:
        raise InputError(f"{names[0]} and {names[1]} are the same pose: nothing to route")
    centers, radii, source = inflate(obstacles, margin, radius)
    culprits = obstacles.names
    for name, pose in zip(names, (start, goal), strict=True):
        d = np.linalg.norm(centers - pose[:2], axis=1)
        inside = np.flatnonzero(d < radii * (1 - CONTACT_RTOL))
        if inside.size:
            k = int(inside[np.argmin(d[inside] - radii[inside])])
            raise InputError(
                f"{name} ({pose[0]:g}, {pose[1]:g}) is inside {culprits[source[k]]} "
                f"(clearance radius {radii[k]:g} m: {_clearance_why(radii[k], margin, radius)})"
            )
        for j, P in enumerate(obstacles.polygons):
            if points_in_polygon(pose[:2], P):
                culprit = culprits[len(obstacles.radii) + j]
                raise InputError(f"{name} ({pose[0]:g}, {pose[1]:g}) is inside {culprit}")
    try:
        graph, length = _search(start, goal, radius, centers, radii)
    except InputError as e:
        if names == ("start", "goal"):
            raise
        msg = str(e).replace("from the start", f"from {names[0]}")
        msg = msg.replace("from start to goal", f"from {names[0]} to {names[1]}")
        raise InputError(msg) from None
    return Route(graph, length, centers, radii)


def _clearance_why(clearance: float, margin: float, radius: float) -> str:
    """How an inflated radius came about, for messages."""
    if clearance <= radius * (1 + 1e-12):  # inflate() raised it to the turning radius
        return f"at least the turning radius {radius:g} m"
    return f"its radius + {margin:g} m margin"


def _pose_circles(pose: NDArray, radius: float) -> tuple[NDArray, NDArray, NDArray]:
    """Left and right circles through a pose: centres (2, 2), senses (2,), angles (2,)."""
    x, y, h = pose
    s = np.array([1.0, -1.0])
    c = np.stack([x - s * radius * math.sin(h), y + s * radius * math.cos(h)], axis=-1)
    return c, s, h - s * math.pi / 2


def _search(
    start: NDArray, goal: NDArray, rho: float, centers: NDArray, radii: NDArray
) -> tuple[PathGraph, float]:
    n = len(radii)
    # Directed circles: obstacle o with sense +1 is 2o, with -1 is 2o+1; then
    # start L, start R, goal L, goal R.
    cs, ss, a_start = _pose_circles(start, rho)
    cg, sg, a_goal = _pose_circles(goal, rho)
    C = np.concatenate([np.repeat(centers, 2, axis=0), cs, cg])
    R = np.concatenate([np.repeat(radii, 2), np.full(4, rho)])
    S = np.concatenate([np.tile([1.0, -1.0], n), ss, sg])
    first_start, first_goal = 2 * n, 2 * n + 2

    # Candidate tangents, each segment once: obstacle pairs i < j with their
    # four sense combinations (the reverse is the same segment travelled back),
    # start -> obstacle, obstacle -> goal, start -> goal.
    oi, oj = np.triu_indices(n, 1)
    sa = np.array([0, 0, 1, 1])
    sb = np.array([0, 1, 0, 1])
    A = [(2 * oi[:, None] + sa).ravel()]
    B = [(2 * oj[:, None] + sb).ravel()]
    obst = np.arange(2 * n)
    for s in (first_start, first_start + 1):
        A.append(np.full(2 * n + 2, s))
        B.append(np.concatenate([obst, [first_goal, first_goal + 1]]))
    for g in (first_goal, first_goal + 1):
        A.append(obst)
        B.append(np.full(2 * n, g))
    A = np.concatenate(A)
    B = np.concatenate(B)
    n_pair = len(oi) * 4
    p_a, p_b, _, ok = directed_tangents(C[A], R[A], S[A], C[B], R[B], S[B])
    ok[ok] = segments_clear(p_a[ok], p_b[ok], centers, radii)
    # Obstacle pair segments also serve the reverse direction.
    rev = np.arange(n_pair)
    A = np.concatenate([A, B[rev] ^ 1])
    B = np.concatenate([B, A[rev] ^ 1])
    p_a, p_b = np.concatenate([p_a, p_b[rev]]), np.concatenate([p_b, p_a[rev]])
    ok = np.concatenate([ok, ok[rev]])
    A, B, p_a, p_b = A[ok], B[ok], p_a[ok], p_b[ok]
    T = len(A)
    if T == 0:
        raise InputError("no route: every tangent from the start is blocked by obstacles")
    tlen = np.linalg.norm(p_b - p_a, axis=1)

    # Nodes: departure 2e and arrival 2e+1 of tangent e; then the two start
    # points and the two goal points.
    node_circle = np.empty(2 * T + 4, np.intp)
    node_circle[0 : 2 * T : 2] = A
    node_circle[1 : 2 * T : 2] = B
    node_circle[2 * T :] = [first_start, first_start + 1, first_goal, first_goal + 1]
    pts = np.empty((2 * T, 2))
    pts[0::2], pts[1::2] = p_a, p_b
    node_angle = np.concatenate(
        [
            np.arctan2(
                pts[:, 1] - C[node_circle[: 2 * T], 1], pts[:, 0] - C[node_circle[: 2 * T], 0]
            ),
            a_start,
            a_goal,
        ]
    )
    src, dst, w = [2 * np.arange(T)], [2 * np.arange(T) + 1], [tlen]

    # Arcs on obstacle circles: a ring through the tangent points in travel order.
    on_obst = np.flatnonzero(node_circle[: 2 * T] < 2 * n)
    circ = node_circle[on_obst]
    key = _arc_key(node_angle[on_obst], 0.0, S[circ])
    is_dep = (on_obst % 2 == 0).astype(int)  # arrivals first on ties
    order = np.lexsort((is_dep, key, circ))
    on_obst, circ, key = on_obst[order], circ[order], key[order]
    if len(on_obst):
        first = np.r_[True, circ[1:] != circ[:-1]]
        starts = np.flatnonzero(first)
        nxt = np.arange(1, len(on_obst) + 1)
        ends = np.r_[starts[1:], len(on_obst)] - 1
        nxt[ends] = starts
        sweep = key[nxt] - key
        sweep[ends] += TWO_PI
        # An obstacle cutting into circle o blocks the one ring piece its cut lies in.
        phys = np.arange(2 * n) // 2
        bi, bang = _blocked_centres(
            C[: 2 * n], R[: 2 * n], centers, radii, skip=phys[:, None] != np.arange(n)[None]
        )
        blocked = np.zeros(len(on_obst), bool)
        if len(bi):
            bkey = _arc_key(bang, 0.0, S[bi])
            # Piece containing bkey on circle bi: last point with (circ, key) <= (bi, bkey).
            flat = circ * 8.0 + key
            pos = np.searchsorted(flat, bi * 8.0 + bkey, side="right") - 1
            has = np.zeros(2 * n, bool)
            has[circ] = True
            pos_ok = has[bi]
            # Before the circle's first point: the wrap-around piece (its last point).
            first_of = np.full(2 * n, -1)
            last_of = np.full(2 * n, -1)
            first_of[circ[starts]] = starts
            last_of[circ[ends]] = ends
            before = pos < first_of[bi]
            pos = np.where(before, last_of[bi], pos)
            blocked[pos[pos_ok]] = True
        keep = ~blocked
        src.append(on_obst[keep])
        dst.append(on_obst[nxt][keep])
        w.append(R[circ][keep] * sweep[keep])

    # Start arcs: start point -> each departure on its circle; goal arcs:
    # each arrival on a goal circle -> goal point.
    for g, first_c, angles, kind in (
        (0, first_start, a_start, "start"),
        (1, first_goal, a_goal, "goal"),
    ):
        for s in range(2):
            ci = first_c + s
            nodes = np.flatnonzero(node_circle[: 2 * T] == ci)
            sense = S[ci]
            if kind == "start":
                sweep = _arc_key(node_angle[nodes], angles[s], sense)
            else:
                sweep = _arc_key(angles[s], node_angle[nodes], sense)
            bi, bang = _blocked_centres(C[ci : ci + 1], R[ci : ci + 1], centers, radii)
            if len(bi):
                if kind == "start":
                    bk = _arc_key(bang, angles[s], sense)
                else:
                    bk = _arc_key(angles[s], bang, sense)
                free = sweep < bk.min()
            else:
                free = np.ones(len(nodes), bool)
            nodes, sweep = nodes[free], sweep[free]
            special = 2 * T + 2 * g + s
            if kind == "start":
                src.append(np.full(len(nodes), special))
                dst.append(nodes)
            else:
                src.append(nodes)
                dst.append(np.full(len(nodes), special))
            w.append(rho * sweep)

    src_a = np.concatenate(src)
    dst_a = np.concatenate(dst)
    w_a = np.concatenate(w)
    N = 2 * T + 4
    G = coo_matrix((np.maximum(w_a, 1e-300), (src_a, dst_a)), shape=(N, N)).tocsr()
    dist, pred, _ = dijkstra(G, indices=[2 * T, 2 * T + 1], min_only=True, return_predecessors=True)
    goals = np.array([2 * T + 2, 2 * T + 3])
    best = int(goals[np.argmin(dist[goals])])
    if not np.isfinite(dist[best]):
        raise InputError(
            "no route: the obstacles leave no collision-free way from start to goal "
            "(lower --min-radius, --clearance or --half-width, or move start or goal)"
        )
    chain = [best]
    while pred[chain[-1]] >= 0:
        chain.append(int(pred[chain[-1]]))
    chain.reverse()
    # Edge weights along the chain, summed exactly (the tiny stand-in for zero
    # weights included; it is far below rounding).
    length = float(sum(G[a, b] for a, b in itertools.pairwise(chain)))
    seq: list[int] = []
    for node in chain:
        c = int(node_circle[node])
        if not seq or seq[-1] != c:
            seq.append(c)
    circles = tuple(Circle((float(C[c, 0]), float(C[c, 1])), float(R[c]), int(S[c])) for c in seq)
    s_idx = chain[0] - 2 * T
    g_idx = chain[-1] - 2 * T - 2
    return PathGraph(circles, False, float(a_start[s_idx]), float(a_goal[g_idx])), length
