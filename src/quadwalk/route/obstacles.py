"""Shortest routes around obstacles through the graph of common tangents.

Model
-----
Obstacles are circles and polygons on the ground. A circle is *inflated* by
the dog's half-width plus a clearance (the *margin*) and given at least the
minimum turning radius ``R``, so the dog can walk along its rim. A polygon
``P`` is inflated to ``P + disk(rho)`` with ``rho = max(R, margin)``: its
interior and one *capsule* (an edge widened by ``rho`` on every side) per
edge. The route may touch an inflated obstacle but not enter it.

The route starts on a circle of radius ``R`` through the start pose (left or
right turn), leaves it along a common tangent, follows obstacle circles
(counter-clockwise: the obstacle on the left; clockwise: on the right) joined
by common tangents, and ends on a circle of radius ``R`` through the goal
pose. These are exactly the paper's primitives, so the result is a
:class:`~quadwalk.path.PathGraph`. The circles a route can follow (*route
circles*) are the inflated obstacle circles and, for each polygon, the circles
of radius ``rho`` centred on its convex vertices. A route touches a polygon's
inflated outline only there: each vertex circle is usable only on the arc of
outward normals between its two edges (its *cone*; anywhere else on the circle
a point lies inside a neighbouring edge's capsule), and a flat side is the
common tangent of its two end circles. The graph searched has a node at every
tangent point; its edges are the collision-free tangents and the arcs between
neighbouring tangent points on each circle that enter no obstacle. Dijkstra's
algorithm (``scipy.sparse.csgraph``) finds the shortest route in this graph.
It is the shortest route made of these pieces; with a turning radius the
free-space optimum may also use arc-arc-arc pieces near the start and goal,
which this graph leaves out. Reflex vertices, and convex vertices of a
self-intersecting polygon whose outside is not where its orientation says,
carry no route circle: the route never enters the polygon, but may pass such a
vertex more widely than it could.

Why the cost grows gently
-------------------------
An earlier version covered each polygon's boundary by up to 64 circles of one
radius and joined every pair of circles by four tangents, each tested against
every circle: 200 thin triangles (a 10 KB file) took 431 s and 2.9 GB. Now:

* A polygon costs one route circle per convex vertex (a triangle three, not
  dozens), and the exact inflated outline (capsules) replaces the cover in the
  collision tests, so no bumps of a cover narrow the gaps either.
* Before any tangent is computed, a pair of route circles is kept only if a
  line at the pair's bearing, turned by at most ``asin((r_a + r_b) / D)``
  (how far a common tangent turns from the centre line), fits both cones (a
  test without trigonometry), and then only those of its four tangents whose
  direction (``asin(k / D)`` off the centre line, ``k`` the signed radii)
  puts both tangent points in their cones. On a convex polygon only
  neighbouring vertices pass, so a polygon of 2000 vertices gives thousands
  of candidate tangents, not millions. The tests drop only tangents the
  collision test would reject, so the graph, and every route, is the same as
  without them (the tests check this against testing every tangent).
* The collision broad phase is a uniform grid of the obstacles' shapes. A
  segment is walked from both ends at once, one sample per end and round, and
  dropped at its first hit; in empty space a sample jumps as far as the grid
  is empty around it (a chessboard distance transform). Most tangents in a
  crowded field are blocked within a few metres and free ones cross empty
  space in a few jumps, so the work follows the segments' length near
  obstacles, not the size of the field. Arcs are tested exactly against the
  capsules near their circle.
* Legs between waypoints share the tangents between route circles; each leg
  adds only its own start and goal tangents and searches the graph.

Work budget and cancellation
----------------------------
The size of the problem is checked before the work it sizes, and refused with
one line naming the limit and the value
(:class:`~quadwalk.errors.WorkLimitError`, an
:class:`~quadwalk.errors.InputError`: the HTTP API answers 422):
:data:`MAX_POLYGON_VERTICES` polygon vertices (checked while reading a file,
before its vertices are validated), :data:`MAX_ROUTE_CIRCLES` route circles
(the pair test looks at every pair), :data:`MAX_TANGENTS` candidate tangents
(counted as the pair test finds them, before their arrays exist; memory and
collision tests grow with them) and :data:`MAX_SEARCH_NODES` graph nodes
summed over the legs (before the first leg is searched). How much collision
testing a scene takes depends on where its tangents run, so
:data:`MAX_COLLISION_TESTS` is counted as the tests are made. Together they
keep anything accepted to about 2 s and a few hundred MB on two shared cores
(the largest arrays are a few per candidate tangent, and every vectorised
step works on at most :data:`CHUNK` elements).

``cancel`` (a :class:`threading.Event`) is looked at between chunks of work and
raises :class:`~quadwalk.errors.CancelledError` within about 0.1 s of being
set; ``deadline`` (a :func:`time.monotonic` value) raises
:class:`~quadwalk.errors.WorkLimitError` ("route planning took longer than
N s") once passed. A search of a leg's graph (one Dijkstra call) is not
interrupted: 0.1 s for 400,000 nodes, up to about 0.4 s at the budget's limit.
"""

from __future__ import annotations

import itertools
import json
import math
import threading
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path as FilePath
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.ndimage import distance_transform_cdt
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import dijkstra
from scipy.spatial import cKDTree

from quadwalk.errors import (
    CancelledError,
    FieldKey,
    InputError,
    Name,
    Ref,
    WorkLimitError,
    obstacle_ref,
)
from quadwalk.path.geometry import directed_tangents
from quadwalk.path.graph import Circle, PathGraph
from quadwalk.route.chain import TWO_PI
from quadwalk.route.waypoints import point_names
from quadwalk.util import parse_json, read_text
from quadwalk.validate import is_number, number, shown

#: Relative tolerance for grazing contact: touching an inflated obstacle is allowed.
CONTACT_RTOL = 1e-9
#: Obstacle coordinates must lie within this many metres of the origin.
MAX_COORD = 1e6
#: Obstacle radii must lie in (0, MAX_RADIUS] metres.
MAX_RADIUS = 1e4
# The work budget. Measured on two shared cores, each stage at its limit takes
# about: pair test 0.4 s (MAX_ROUTE_CIRCLES), tangents and their graph 1 s
# (MAX_TANGENTS), collision tests 1.5 s (MAX_COLLISION_TESTS at ~4e6 a second),
# search 1 s (MAX_SEARCH_NODES); real scenes come near one limit, not all.
#: Polygon vertices of all obstacles together, at most.
MAX_POLYGON_VERTICES = 20_000
#: Route circles (inflated obstacle circles plus convex polygon vertices), at
#: most: the pair test looks at every pair.
MAX_ROUTE_CIRCLES = 4_000
#: Candidate tangents (between route circles, passing the cone test), at most:
#: 400 circles alone make 319,200.
MAX_TANGENTS = 400_000
#: Collision tests (segment samples, and exact segment- or arc-against-shape
#: tests) of one planning, at most.
MAX_COLLISION_TESTS = 6_000_000
#: Graph nodes searched, summed over the legs between waypoints, at most.
MAX_SEARCH_NODES = 2_000_000
#: Tangent points up to this far (radians) outside a vertex circle's cone still
#: pass the cone tests, which must drop only what the collision test would: a
#: point the contact tolerance lets touch a neighbouring capsule lies at most
#: 4.5e-5 rad outside.
CONE_TOL = 1e-4
#: Elements per chunk of vectorised work: bounds the memory of one step and how
#: long a cancel waits.
CHUNK = 1 << 18
#: Grid cells are this many times the shapes' median radius wide (a segment's
#: tests per metre go as (2 r + 2 h)^2 / h: fewest near h = r).
H_FACTOR = 1.0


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

    def ref(self, k: int) -> tuple[Ref, ...]:
        """Obstacle ``k`` (circles, then polygons) as the objects an error names."""
        k_all = len(self.radii) + len(self.polygons)
        return (obstacle_ref((self.numbers[k] if len(self.numbers) == k_all else k + 1) - 1),)

    def field(self, k: int) -> FieldKey:
        """Obstacle ``k``'s key in the document it came from: ``("obstacles", i)``."""
        return ("obstacles", self.ref(k)[0].index)


#: A number for a one-line message: huge integers as ``1e+400``, not 400 digits.
show_number = shown


def _point(v: Any, where: str, k: int) -> list[float]:
    """``[x, y]`` of obstacle ``k`` (0-based in the document), within MAX_COORD."""
    at, ref = ("obstacles", k), (obstacle_ref(k),)
    if not isinstance(v, list) or len(v) != 2:
        raise InputError(f"{where} must be a list of two numbers [x, y], got {json.dumps(v)}",
                         field=at, objects=ref)  # fmt: skip
    return [number(c, where, -MAX_COORD, MAX_COORD, style="in", unit="m", field=Name(at),
                   objects=ref) for c in v]  # fmt: skip


def obstacles_from_json(data: Any) -> Obstacles:
    """Validate decoded obstacle JSON.

    The document is a list (or ``{"obstacles": [...]}``) whose items are
    circles ``{"center": [x, y], "radius": r}`` or polygons
    ``{"polygon": [[x, y], ...]}`` (at least three vertices), metres;
    coordinates within :data:`MAX_COORD` m, radii in (0, :data:`MAX_RADIUS`] m.
    """
    if isinstance(data, dict):
        if set(data) != {"obstacles"}:
            raise InputError("the document must be a list of obstacles or {'obstacles': [...]}",
                             field="obstacles")  # fmt: skip
        data = data["obstacles"]
    if not isinstance(data, list):
        raise InputError("the document must be a list of obstacles or {'obstacles': [...]}",
                         field="obstacles")  # fmt: skip
    centers, radii, polys = [], [], []
    circle_no, polygon_no = [], []
    n_vertices = 0
    for i, item in enumerate(data, 1):
        name = f"obstacle {i}"
        at = {"field": ("obstacles", i - 1), "objects": (obstacle_ref(i - 1),)}
        if not isinstance(item, dict):
            raise InputError(
                f"{name}: must be an object with 'center' and 'radius' or 'polygon'", **at
            )
        if "polygon" in item:
            if set(item) != {"polygon"}:
                raise InputError(f"{name}: a polygon has only the field 'polygon'", **at)
            verts = item["polygon"]
            if not isinstance(verts, list) or len(verts) < 3:
                raise InputError(
                    f"{name}: 'polygon' must list at least three [x, y] vertices", **at
                )
            n_vertices += len(verts)
            _check_vertices(n_vertices)  # before validating a million vertices
            P = np.array([_point(v, f"{name}: vertex {j}", i - 1) for j, v in enumerate(verts, 1)])
            if _polygon_area(P) == 0.0:
                raise InputError(f"{name}: the polygon has zero area", **at)
            polys.append(P)
            polygon_no.append(i)
        else:
            bad = sorted(set(item) - {"center", "radius"})
            if bad:
                raise InputError(f"{name}: unknown field {bad[0]!r}", **at)
            for key in ("center", "radius"):
                if key not in item:
                    raise InputError(f"{name}: missing field {key!r}", **at)
            c = _point(item["center"], f"{name}: center", i - 1)
            r = item["radius"]
            if isinstance(r, bool) or not isinstance(r, int | float):
                raise InputError(f"{name}: radius must be a number, got {json.dumps(r)}", **at)
            if not (is_number(r) and 0 < r <= MAX_RADIUS):  # compared, never converted
                raise InputError(
                    f"{name}: radius must be > 0 and at most {MAX_RADIUS:g} m, "
                    f"got {show_number(r)}", **at,
                )  # fmt: skip
            centers.append(c)
            radii.append(float(r))
            circle_no.append(i)
    return Obstacles(
        np.array(centers, float).reshape(-1, 2),
        np.array(radii, float),
        tuple(polys),
        (*circle_no, *polygon_no),
    )


def _check_vertices(n: int) -> None:
    if n > MAX_POLYGON_VERTICES:
        raise WorkLimitError(
            f"the obstacles have {n} polygon vertices: at most {MAX_POLYGON_VERTICES} "
            "(fewer or simpler polygons)"
        )


def load_obstacles(file: str | FilePath) -> Obstacles:
    """Read an obstacle JSON file; errors are prefixed with the file name."""
    text = read_text(file)
    try:
        return obstacles_from_json(parse_json(text))
    except InputError as e:  # a WorkLimitError stays one
        raise e.prefixed(f"{file}: ") from None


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


# ------------------------------------------------------------------ work guard


class _Guard:
    """Raises when the caller cancels or the deadline passes; counts shape tests."""

    def __init__(self, cancel: threading.Event | None, deadline: float | None) -> None:
        self.cancel = cancel
        self.deadline = deadline
        self.allowed = None if deadline is None else deadline - time.monotonic()
        self.tests = 0

    def __call__(self, tests: int = 0) -> None:
        if self.cancel is not None and self.cancel.is_set():
            raise CancelledError("route planning cancelled")
        if self.deadline is not None and time.monotonic() > self.deadline:
            raise WorkLimitError(f"route planning took longer than {max(self.allowed, 0):.3g} s")
        self.tests += tests
        if self.tests > MAX_COLLISION_TESTS:
            raise WorkLimitError(
                f"the route needs more than {MAX_COLLISION_TESTS} collision tests "
                "(fewer or simpler obstacles)"
            )


def _ranges(starts: NDArray, counts: NDArray) -> NDArray[np.intp]:
    """Concatenated ``arange(s, s + c)`` for each start and count."""
    total = int(counts.sum())
    if total == 0:
        return np.zeros(0, np.intp)
    offsets = np.cumsum(counts) - counts
    return np.repeat(starts - offsets, counts) + np.arange(total)


# ------------------------------------------------------------------ the inflated scene


@dataclass(frozen=True, eq=False)
class _Scene:
    """The inflated obstacles as the search sees them.

    Route circles (``node_*``, shape (m, ...)): first the inflated obstacle
    circles (which are also the disks of the collision tests), then the circles
    on convex polygon vertices with the unit directions of the edges into and
    out of the vertex (zero for a circle usable all round). Capsules
    (``cap_*``, shape (e, ...)): the polygon edges and their inflation radius.
    """

    node_c: NDArray[np.float64]
    node_r: NDArray[np.float64]
    node_src: NDArray[np.intp]
    node_ein: NDArray[np.float64]
    node_eout: NDArray[np.float64]
    n_disk: int
    cap_a: NDArray[np.float64]
    cap_b: NDArray[np.float64]
    cap_r: NDArray[np.float64]
    cap_src: NDArray[np.intp]
    rho: float
    polygons: tuple[NDArray[np.float64], ...]

    @property
    def n_node(self) -> int:
        return len(self.node_r)


def _polygon_vertices(P: NDArray) -> tuple[NDArray, NDArray, NDArray, NDArray]:
    """A polygon without repeated consecutive vertices: vertices (k, 2), which
    are convex (k,), unit edge directions into (k, 2) and out of (k, 2) each."""
    P = np.asarray(P, float)
    P = P[np.any(P != np.roll(P, -1, axis=0), axis=1)]
    e = np.roll(P, -1, axis=0) - P
    e_out = e / np.linalg.norm(e, axis=1, keepdims=True)
    e_in = np.roll(e_out, 1, axis=0)
    cross = e_in[:, 0] * e_out[:, 1] - e_in[:, 1] * e_out[:, 0]
    dot = np.einsum("ij,ij->i", e_in, e_out)
    # Turning the polygon's way is convex; a spike (turning back) is a convex tip.
    convex = (cross * np.sign(_polygon_area(P)) > 0) | ((cross == 0) & (dot < 0))
    return P, convex, e_in, e_out


def _drop_inside(c: NDArray, r: NDArray) -> NDArray[np.bool_]:
    """Which circles lie inside no other (of identical ones the first is kept)."""
    keep = np.ones(len(r), bool)
    if len(r) < 2:
        return keep
    # Only circles closer than the largest radius can contain one another.
    pairs = cKDTree(c).query_pairs(float(r.max()) * (1 + 1e-9), output_type="ndarray")
    if len(pairs):
        i, j = pairs[:, 0], pairs[:, 1]  # i < j
        D = np.linalg.norm(c[i] - c[j], axis=1)
        i_in_j = D + r[i] <= r[j] * (1 + 1e-12)
        j_in_i = D + r[j] <= r[i] * (1 + 1e-12)
        keep[i[i_in_j & ~j_in_i]] = False
        keep[j[j_in_i]] = False
    return keep


def _check_obstacles(obstacles: Obstacles) -> None:
    """Obstacles built in Python get the file's checks of their numbers and sizes."""
    names = obstacles.names
    c, r = np.asarray(obstacles.centers, float), np.asarray(obstacles.radii, float)
    _check_vertices(sum(len(P) for P in obstacles.polygons))
    bad = ~(np.all(np.abs(c) <= MAX_COORD, axis=1) & (r > 0) & (r <= MAX_RADIUS))
    if bad.any():
        k = int(np.flatnonzero(bad)[0])
        raise InputError(
            f"{names[k]}: centre within {MAX_COORD:g} m and radius in (0, {MAX_RADIUS:g}] m "
            f"needed, got centre {list(c[k])}, radius {r[k]:g}",
            field=obstacles.field(k), objects=obstacles.ref(k),
        )  # fmt: skip
    for j, P in enumerate(obstacles.polygons):
        P = np.asarray(P, float)
        k = len(r) + j
        name, at = names[k], {"field": obstacles.field(k), "objects": obstacles.ref(k)}
        if P.ndim != 2 or P.shape[1] != 2 or len(P) < 3:
            raise InputError(f"{name}: a polygon needs at least three [x, y] vertices", **at)
        if not np.all(np.abs(P) <= MAX_COORD):  # False for NaN
            raise InputError(f"{name}: vertices must be numbers within {MAX_COORD:g} m", **at)
        if _polygon_area(P) == 0.0:
            raise InputError(f"{name}: the polygon has zero area", **at)


def _scene(obstacles: Obstacles, margin: float, min_radius: float) -> _Scene:
    """Inflate the obstacles (see the module docstring); checks the work budget."""
    _check_obstacles(obstacles)
    n_circle = len(obstacles.radii)
    rho = max(min_radius, margin)
    parts = [_polygon_vertices(P) for P in obstacles.polygons]
    n_route = n_circle + sum(int(convex.sum()) for _, convex, _, _ in parts)
    if n_route > MAX_ROUTE_CIRCLES:
        raise WorkLimitError(
            f"the obstacles make {n_route} route circles: at most {MAX_ROUTE_CIRCLES} "
            "(fewer or simpler obstacles)"
        )
    C = [np.asarray(obstacles.centers, float).reshape(-1, 2)]
    R = [np.maximum(np.asarray(obstacles.radii, float) + margin, min_radius)]
    src = [np.arange(n_circle)]
    e_in, e_out = [np.zeros((n_circle, 2))], [np.zeros((n_circle, 2))]
    cap_a, cap_b, cap_src, polygons = [], [], [], []
    for j, (P, convex, ei, eo) in enumerate(parts):
        C.append(P[convex])
        R.append(np.full(int(convex.sum()), rho))
        src.append(np.full(int(convex.sum()), n_circle + j))
        e_in.append(ei[convex])
        e_out.append(eo[convex])
        cap_a.append(P)
        cap_b.append(np.roll(P, -1, axis=0))
        cap_src.append(np.full(len(P), n_circle + j))
        polygons.append(P)
    c, r = np.concatenate(C), np.concatenate(R)
    source = np.concatenate(src).astype(np.intp)
    disk = source < n_circle
    # A circle inside another can neither be followed nor block anything more.
    keep = _drop_inside(c, r)
    cat = np.concatenate
    return _Scene(
        c[keep],
        r[keep],
        source[keep],
        cat(e_in)[keep],
        cat(e_out)[keep],
        int((keep & disk).sum()),
        cat(cap_a) if cap_a else np.zeros((0, 2)),
        cat(cap_b) if cap_b else np.zeros((0, 2)),
        np.full(sum(len(P) for P in polygons), rho),
        cat(cap_src).astype(np.intp) if cap_src else np.zeros(0, np.intp),
        rho,
        tuple(polygons),
    )


def inflate(
    obstacles: Obstacles, margin: float, min_radius: float
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.intp]]:
    """The route circles: inflated obstacle circles and polygon vertex circles.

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
        ``max(r + margin, min_radius)`` for circles, ``max(min_radius, margin)``
        on the convex vertices of polygons, metres. A route clears all of them
        (and the polygons inflated by ``max(min_radius, margin)``).
    source : array of int, shape (n,)
        Index into :attr:`Obstacles.names` of the obstacle each circle belongs
        to. Circles lying inside another are dropped.
    """
    s = _scene(obstacles, margin, min_radius)
    return s.node_c, s.node_r, s.node_src


# ------------------------------------------------------------------ collision tests


class _Grid:
    """Uniform grid of the obstacle shapes for the collision broad phase.

    Shapes are disks (the first ``n_disk``: centre ``a``) and capsules
    (segment ``a``-``b``), each with a radius. A shape is listed in every cell
    within its radius plus one cell of its core, so that a point sampled at most
    half a cell from where a segment meets a shape finds the shape in its cell.
    """

    #: Cells of the grid, and shape-cell entries, at most.
    MAX_CELLS = 1 << 22
    MAX_ENTRIES = 1 << 20

    def __init__(self, a: NDArray, b: NDArray, r: NDArray, n_disk: int) -> None:
        self.a, self.b, self.r, self.n_disk = a, b, r, n_disk
        self.n = len(r)
        span = np.linalg.norm(b - a, axis=1)
        with np.errstate(invalid="ignore", divide="ignore"):
            self.ue = np.where(span[:, None] > 0, (b - a) / span[:, None], 0.0)
        self.span = span
        self.mid = 0.5 * (a + b)
        self.reach = r + 0.5 * span
        if self.n == 0:
            return
        lo = np.minimum(a, b).min(axis=0) - r.max()
        hi = np.maximum(a, b).max(axis=0) + r.max()
        extent = float(np.max(hi - lo))
        h = max(H_FACTOR * float(np.median(r)), extent / 2048, 1e-9)
        disk = np.arange(self.n) < n_disk
        while True:
            n_cells = np.prod(np.floor((hi - lo) / h) + 6)
            samples = np.where(disk, 1, np.ceil(2 * span / h) + 1)
            side = np.floor(2 * (r + h) / h) + 2
            entries = float((samples * side * side).sum())
            if n_cells <= self.MAX_CELLS and entries <= self.MAX_ENTRIES:
                break
            h *= 1.5
        self.h = h
        self.origin = lo - 2 * h
        self.nx, self.ny = (np.floor((hi - lo) / h) + 6).astype(int)
        # A segment is sampled at most h apart, so every point of it is within
        # h / 2 of a sample: list each shape in every cell within its radius
        # plus h / 2 of its core, found from samples of the core h / 2 apart
        # (each within h / 4 of any core point).
        ns = np.where(disk, 1, np.ceil(2 * span / h) + 1).astype(np.intp)
        obj = np.repeat(np.arange(self.n), ns)
        k = _ranges(np.zeros(self.n, np.intp), ns)
        t = k / np.maximum(ns[obj] - 1, 1)
        pts = a[obj] + t[:, None] * (b - a)[obj]
        e = (r[obj] + np.where(disk[obj], h / 2, 0.75 * h))[:, None]
        top = [self.nx - 1, self.ny - 1]  # only rounding could reach past the margin
        i0 = np.clip(np.floor((pts - e - self.origin) / h), 0, top).astype(np.intp)
        i1 = np.clip(np.floor((pts + e - self.origin) / h), 0, top).astype(np.intp)
        wx, wy = i1[:, 0] - i0[:, 0] + 1, i1[:, 1] - i0[:, 1] + 1
        cnt = wx * wy
        sample = np.repeat(np.arange(len(obj)), cnt)
        local = _ranges(np.zeros(len(obj), np.intp), cnt)
        ix = i0[sample, 0] + local % wx[sample]
        iy = i0[sample, 1] + local // wx[sample]
        key = np.unique(obj[sample] * (self.nx * self.ny) + iy * self.nx + ix)
        cell = key % (self.nx * self.ny)
        order = np.argsort(cell, kind="stable")
        self.objects = (key // (self.nx * self.ny))[order]
        self.start = np.searchsorted(cell[order], np.arange(self.nx * self.ny + 1))
        # Chessboard distance from each cell to the nearest listing a shape:
        # a segment skips empty space that fast.
        listed = np.diff(self.start).reshape(self.ny, self.nx)
        self.most = max(1, int(listed.max()))  # shapes in the fullest cell
        listed = listed > 0
        # Cells inside a shape (all four corners: the shapes are convex): a
        # sample there is a hit without testing.
        inside = np.zeros(self.nx * self.ny, bool)
        cell_of = cell[order]
        for i in range(0, len(cell_of), CHUNK // 4):
            cs, ks = cell_of[i : i + CHUNK // 4], self.objects[i : i + CHUNK // 4]
            x0 = self.origin[0] + h * (cs % self.nx)
            y0 = self.origin[1] + h * (cs // self.nx)
            solid = np.ones(len(cs), bool)
            for dx, dy in ((0, 0), (h, 0), (0, h), (h, h)):
                d2 = _point_segment_d2(
                    x0 + dx, y0 + dy, a[ks, 0], a[ks, 1], self.ue[ks, 0], self.ue[ks, 1],
                    span[ks],
                )  # fmt: skip
                solid &= d2 < r[ks] ** 2 * (1 - 1e-6)
            inside[cs[solid]] = True
        self.inside = inside
        self.empty = distance_transform_cdt(~listed, metric="chessboard").ravel().astype(np.intp)

    def lookup(self, pts: NDArray) -> tuple[NDArray[np.intp], NDArray[np.intp]]:
        """Cell index of each point (-1 outside the grid), and how many cells
        away (chessboard) the nearest listing any shape is (0: its own)."""
        ij = np.floor((pts - self.origin) / self.h)
        top = np.array([self.nx - 1, self.ny - 1])
        # Outside, every cell up to the grid is empty.
        out = np.maximum(np.maximum(-ij, ij - top).max(axis=1), 0)
        inside = out == 0
        ij = np.where(inside[:, None], ij, 0).astype(np.intp)
        cell = ij[:, 1] * self.nx + ij[:, 0]
        empty = np.where(inside, self.empty[cell], np.minimum(out, 1 << 30).astype(np.intp))
        return np.where(inside, cell, -1), empty

    def candidates(self, owner: NDArray, cells: NDArray) -> tuple[NDArray, NDArray]:
        """(owner, shape) for every shape listed in each owner's cell (-1: none)."""
        ok = cells >= 0
        owner, cells = owner[ok], cells[ok]
        st = self.start[cells]
        cnt = self.start[cells + 1] - st
        return np.repeat(owner, cnt), self.objects[_ranges(st, cnt)]

    def near_circles(
        self, c: NDArray, r: NDArray, guard: _Guard
    ) -> tuple[NDArray[np.intp], NDArray[np.intp]]:
        """(circle, shape) pairs, unique, for every shape that may reach a
        circle's rim: listed in the cell of a rim sample. The rim is sampled at
        most one cell apart, so a shape touching it at some point is listed in
        the cell of the sample within half a cell of that point."""
        none = np.zeros(0, np.intp)
        if self.n == 0 or len(r) == 0:
            return none, none
        ns = np.maximum(np.ceil(TWO_PI * r / self.h), 4).astype(np.intp)
        # Chunks of samples whose candidates number about CHUNK at most.
        per = max(64, CHUNK // self.most)
        ends = np.searchsorted(np.cumsum(ns), np.arange(per, ns.sum(), per))
        out_c, out_s = [none], [none]
        for lo, hi in itertools.pairwise(np.unique(np.r_[0, ends + 1, len(r)])):
            lo, hi = int(lo), min(int(hi), len(r))
            if hi <= lo:
                continue
            owner = np.repeat(np.arange(lo, hi), ns[lo:hi])
            t = TWO_PI * _ranges(np.zeros(hi - lo, np.intp), ns[lo:hi]) / ns[owner]
            pts = c[owner] + r[owner, None] * np.c_[np.cos(t), np.sin(t)]
            cells, _ = self.lookup(pts)
            o, sh = self.candidates(owner, cells)
            key = np.unique(o.astype(np.int64) * self.n + sh)
            out_c.append((key // self.n).astype(np.intp))
            out_s.append((key % self.n).astype(np.intp))
            guard(len(pts) + len(o))
        return np.concatenate(out_c), np.concatenate(out_s)


def _point_segment_d2(
    x: NDArray, y: NDArray, px: NDArray, py: NDArray, ux: NDArray, uy: NDArray, L: NDArray
) -> NDArray:
    """Squared distance from points (x, y) to segments from (px, py) along unit
    (ux, uy) for length L (the expression the disk test has always used)."""
    wx = x - px
    wy = y - py
    proj = wx * ux + wy * uy
    t = np.clip(proj, 0.0, L)
    return wx * wx + wy * wy - t * (2 * proj - t)


def _hits(grid: _Grid, p: NDArray, u: NDArray, L: NDArray, seg: NDArray, obj: NDArray) -> NDArray:
    """Which (segment, shape) pairs collide: distance below the shape's radius."""
    hit = np.zeros(len(seg), bool)
    d = obj < grid.n_disk
    if d.any():
        s, k = seg[d], obj[d]
        c = grid.a[k]
        d2 = _point_segment_d2(c[:, 0], c[:, 1], p[s, 0], p[s, 1], u[s, 0], u[s, 1], L[s])
        hit[d] = d2 < grid.r[k] * grid.r[k] * (1 - 2 * CONTACT_RTOL)
    cap = np.flatnonzero(~d)
    if len(cap):
        s, k = seg[cap], obj[cap]
        # Cheap first: the capsule lies within its reach of its middle.
        m = grid.mid[k]
        d2 = _point_segment_d2(m[:, 0], m[:, 1], p[s, 0], p[s, 1], u[s, 0], u[s, 1], L[s])
        near = d2 < (grid.reach[k] * (1 + 1e-9)) ** 2
        cap, s, k = cap[near], s[near], k[near]
        ps, us, Ls = p[s], u[s], L[s]
        qs = ps + Ls[:, None] * us
        a, b, ue, Le = grid.a[k], grid.b[k], grid.ue[k], grid.span[k]
        d2 = np.minimum.reduce(
            [
                _point_segment_d2(a[:, 0], a[:, 1], ps[:, 0], ps[:, 1], us[:, 0], us[:, 1], Ls),
                _point_segment_d2(b[:, 0], b[:, 1], ps[:, 0], ps[:, 1], us[:, 0], us[:, 1], Ls),
                _point_segment_d2(ps[:, 0], ps[:, 1], a[:, 0], a[:, 1], ue[:, 0], ue[:, 1], Le),
                _point_segment_d2(qs[:, 0], qs[:, 1], a[:, 0], a[:, 1], ue[:, 0], ue[:, 1], Le),
            ]
        )
        o1 = us[:, 0] * (a[:, 1] - ps[:, 1]) - us[:, 1] * (a[:, 0] - ps[:, 0])
        o2 = us[:, 0] * (b[:, 1] - ps[:, 1]) - us[:, 1] * (b[:, 0] - ps[:, 0])
        o3 = ue[:, 0] * (ps[:, 1] - a[:, 1]) - ue[:, 1] * (ps[:, 0] - a[:, 0])
        o4 = ue[:, 0] * (qs[:, 1] - a[:, 1]) - ue[:, 1] * (qs[:, 0] - a[:, 0])
        crossing = (o1 * o2 < 0) & (o3 * o4 < 0)
        r = grid.r[k]
        hit[cap] = crossing | (d2 < r * r * (1 - 2 * CONTACT_RTOL))
    return hit


def _segments_clear(p: NDArray, q: NDArray, grid: _Grid, guard: _Guard) -> NDArray[np.bool_]:
    """Which segments enter no shape (touching is allowed).

    Parameters
    ----------
    p, q : array, shape (M, 2)
        Segment ends, metres.

    Returns
    -------
    clear : array of bool, shape (M,)

    Each segment is walked from both ends at once, one sample per end and
    round, and dropped at its first hit, so a blocked segment costs only its
    first metres. A sample certifies the segment within half a cell of it (a
    shape that close is listed in its cell and tested), or, in empty space, as
    far as the grid is empty around it: the next sample is that much further.
    """
    M = len(p)
    clear = np.ones(M, bool)
    if M == 0 or grid.n == 0:
        return clear
    d = q - p
    L = np.linalg.norm(d, axis=1)
    with np.errstate(invalid="ignore", divide="ignore"):
        u = np.where(L[:, None] > 0, d / L[:, None], 0.0)
    h = grid.h
    s_p = np.zeros(M)  # next sample of each end, metres from that end
    s_q = np.zeros(M)
    act = np.arange(M)
    while len(act):
        pa, ua, La = p[act], u[act], L[act]
        pts = np.concatenate(
            [pa + np.minimum(s_p[act], La)[:, None] * ua,
             pa + np.maximum(La - s_q[act], 0.0)[:, None] * ua]
        )  # fmt: skip
        cells, empty = grid.lookup(pts)
        owner = np.concatenate([act, act])
        solid = grid.inside[np.maximum(cells, 0)] & (cells >= 0)
        clear[owner[solid]] = False
        cells = np.where(solid, -1, cells)
        safe = np.maximum(cells, 0)
        cnt = np.where(cells >= 0, grid.start[safe + 1] - grid.start[safe], 0)
        # Split a round whose pairs would be too many for one step.
        total = int(cnt.sum())
        bounds = [0, len(cells)]
        if total > CHUNK:
            at = np.searchsorted(np.cumsum(cnt), np.arange(CHUNK, total, CHUNK), side="right")
            bounds = np.unique(np.r_[0, at, len(cells)])
        for lo, hi in itertools.pairwise(bounds):
            seg, obj = grid.candidates(owner[lo:hi], cells[lo:hi])
            guard(len(seg) + hi - lo)
            if len(seg):
                clear[seg[_hits(grid, p, u, L, seg, obj)]] = False
        # Certified from each sample on: half a cell, or the empty cells around it.
        reach = np.maximum(0.5 * h, (empty - 1) * h)
        n = len(act)
        s_p[act] += reach[:n]
        s_q[act] += reach[n:]
        done = s_p[act] + s_q[act] >= La
        s_p[act] += 0.5 * h
        s_q[act] += 0.5 * h
        act = act[clear[act] & ~done]
    return clear


def _arcs_hit_capsules(
    C: NDArray,
    r: NDArray,
    s: NDArray,
    k0: NDArray,
    w: NDArray,
    a: NDArray,
    b: NDArray,
    rad: NDArray,
) -> NDArray[np.bool_]:
    """Which arcs come closer than ``rad`` (within the contact tolerance) to segments.

    Parameters
    ----------
    C : array, shape (M, 2)
        Arc circle centres, metres.
    r, s : array, shape (M,)
        Radii (metres) and senses (+1 / -1).
    k0, w : array, shape (M,)
        Where each arc starts as an angle travelled in its sense from angle 0,
        and how far it sweeps, radians, ``w`` in [0, 2 pi].
    a, b, rad : arrays, shapes (M, 2), (M, 2), (M,)
        Capsule cores and radii, metres.

    The arcs' ends are tangent points already tested clear, so only the other
    places where an arc and a segment can be nearest are looked at: the
    segment's ends, the foot of the centre on it, and where it crosses the circle.
    """

    def in_arc(x: NDArray) -> NDArray[np.bool_]:
        ang = np.arctan2(x[:, 1] - C[:, 1], x[:, 0] - C[:, 0])
        return np.mod(s * ang - k0, TWO_PI) <= w

    lim = rad * (1 - CONTACT_RTOL)
    e = b - a
    Le2 = np.einsum("ij,ij->i", e, e)
    hit = np.zeros(len(r), bool)
    for x in (a, b):
        dist = np.abs(np.linalg.norm(x - C, axis=1) - r)
        hit |= (dist < lim) & in_arc(x)
    t = np.einsum("ij,ij->i", C - a, e) / Le2
    f = a + t[:, None] * e
    df = np.linalg.norm(f - C, axis=1)
    hit |= (t > 0) & (t < 1) & (np.abs(df - r) < lim) & in_arc(f)
    h2 = r * r - df * df
    dt = np.sqrt(np.maximum(h2, 0.0) / Le2)
    for x in (t - dt, t + dt):
        on = (h2 >= 0) & (x >= 0) & (x <= 1)
        hit |= on & in_arc(a + x[:, None] * e)
    return hit


def _arc_key(angle: NDArray, origin: NDArray, sense: NDArray) -> NDArray:
    """Angle travelled from ``origin`` in the circle's sense, in [0, 2 pi)."""
    k = np.mod(sense * (angle - origin), TWO_PI)
    return np.where(k > TWO_PI - 1e-12, 0.0, k)


# ------------------------------------------------------------------ the route


@dataclass(frozen=True)
class Route:
    """A route around obstacles.

    Attributes
    ----------
    graph : PathGraph
    length : float
        Metres, as found by the search.
    centers, radii : array, shapes (n, 2), (n,)
        The route circles (inflated obstacle circles and polygon vertex circles);
        the route clears them all.
    polygons : tuple of array, shape (k_i, 2)
        The polygons it avoids, metres ...
    polygon_margin : float
        ... by at least this, metres.
    """

    graph: PathGraph
    length: float
    centers: NDArray[np.float64]
    radii: NDArray[np.float64]
    polygons: tuple[NDArray[np.float64], ...] = ()
    polygon_margin: float = 0.0


@dataclass(frozen=True, eq=False)
class _ObstacleGraph:
    """What every leg among the same obstacles shares: the scene, its grid, the
    collision-free tangents between route circles and where obstacles cut them."""

    scene: _Scene
    grid: _Grid
    A: NDArray[np.intp]
    B: NDArray[np.intp]
    p_a: NDArray[np.float64]
    p_b: NDArray[np.float64]
    ok: NDArray[np.bool_]
    n_pair: int
    cut_circle: NDArray[np.intp]  # directed route circle cut by a disk
    cut_angle: NDArray[np.float64]  # angle of the cut's middle
    near_circle: NDArray[np.intp]  # physical route circle near a capsule
    near_capsule: NDArray[np.intp]


def _directed(scene: _Scene, extra_c: NDArray, extra_r: NDArray, extra_s: NDArray):
    """Directed circles: route circle o with sense +1 is 2o, with -1 is 2o+1;
    then the extra circles. Centres, radii, senses, edge directions in and out."""
    n = scene.n_node
    C = np.concatenate([np.repeat(scene.node_c, 2, axis=0), extra_c])
    R = np.concatenate([np.repeat(scene.node_r, 2), extra_r])
    S = np.concatenate([np.tile([1.0, -1.0], n), extra_s])
    k = len(extra_r)
    e_in = np.concatenate([np.repeat(scene.node_ein, 2, axis=0), np.zeros((k, 2))])
    e_out = np.concatenate([np.repeat(scene.node_eout, 2, axis=0), np.zeros((k, 2))])
    return C, R, S, e_in, e_out


def _tangents(
    A: NDArray,
    B: NDArray,
    C: NDArray,
    R: NDArray,
    S: NDArray,
    e_in: NDArray,
    e_out: NDArray,
    guard: _Guard,
) -> tuple[NDArray, NDArray, NDArray]:
    """Directed tangents A -> B in chunks; not ok outside a vertex circle's cone."""
    p_a = np.empty((len(A), 2))
    p_b = np.empty((len(A), 2))
    ok = np.empty(len(A), bool)
    step = CHUNK // 4  # a tangent takes a few dozen array operations
    for i in range(0, len(A), step):
        guard()
        a, b = A[i : i + step], B[i : i + step]
        pa, pb, _, k = directed_tangents(C[a], R[a], S[a], C[b], R[b], S[b])
        for x, p in ((a, pa), (b, pb)):
            m = (p - C[x]) / R[x][:, None]
            # A zero edge direction (a circle obstacle) leaves the whole circle usable.
            k &= np.einsum("ij,ij->i", m, e_out[x]) <= CONE_TOL
            k &= np.einsum("ij,ij->i", m, e_in[x]) >= -CONE_TOL
        p_a[i : i + step], p_b[i : i + step], ok[i : i + step] = pa, pb, k
    return p_a, p_b, ok


def _candidate_tangents(scene: _Scene, guard: _Guard) -> tuple[NDArray, NDArray]:
    """Directed tangents between route circles that can fit both cones.

    Returns directed circle indices ``A -> B`` (see :func:`_directed`): for each
    pair i < j in ``triu_indices`` order its four sense combinations, in the
    order (+, +), (+, -), (-, +), (-, -), less those whose tangent points would
    lie outside a vertex circle's cone (module docstring). The reverse of each
    is the same segment travelled back. The budget is checked as they come.
    """
    m = scene.n_node
    sa = np.array([0, 0, 1, 1])
    sb = np.array([0, 1, 0, 1])
    if m < 2:
        return np.zeros(0, np.intp), np.zeros(0, np.intp)
    if scene.n_disk == m:  # circles only: every pair
        if 2 * m * (m - 1) > MAX_TANGENTS:
            _too_many_tangents(2 * m * (m - 1))
        oi, oj = np.triu_indices(m, 1)
        return (2 * oi[:, None] + sa).ravel(), (2 * oj[:, None] + sb).ravel()
    c, r = scene.node_c, scene.node_r
    # Each circle's cone of outward normals: middle direction and half-width
    # (more than pi: the whole circle).
    mid = scene.node_ein - scene.node_eout
    centre = np.arctan2(mid[:, 1], mid[:, 0])
    half = 0.5 * np.arccos(np.clip(np.einsum("ij,ij->i", scene.node_ein, scene.node_eout), -1, 1))
    half[: scene.n_disk] = 4.0
    half = half + CONE_TOL
    # The line directions the cone allows: unit vector v at its middle, and
    # cos / sin of its half-width (-1 / 0: every direction).
    v = np.c_[-np.sin(centre), np.cos(centre)]
    cos_h = np.where(half < math.pi / 2, np.cos(half), -1.0)
    sin_h = np.where(half < math.pi / 2, np.sin(half), 0.0)
    sign = np.array([1.0, -1.0])
    out_a, out_b = [], []
    kept = 0
    cx, cy, vx, vy = c[:, 0], c[:, 1], v[:, 0], v[:, 1]
    i0 = 0
    while i0 < m - 1:
        # A block of rows against the columns after its first row, by
        # broadcasting (gathering every pair's values would cost more).
        i1 = min(m - 1, i0 + max(1, CHUNK // (m - i0)))
        rows, cols = slice(i0, i1), slice(i0 + 1, m)
        dx = cx[None, cols] - cx[rows, None]
        dy = cy[None, cols] - cy[rows, None]
        # Broad, without trigonometry: a common tangent's line turns from the
        # centre line by at most asin(g / D), g = r_i + r_j; it must fit both
        # cones, i.e. the angle between d and v_i be at most half_i + asin(g / D):
        # |d . v_i| >= cos(half_i) sqrt(D^2 - g^2) - sin(half_i) g.
        g = r[None, cols] + r[rows, None]
        lam = np.sqrt(np.maximum(dx * dx + dy * dy - g * g, 0.0))
        fit = np.abs(dx * vx[rows, None] + dy * vy[rows, None]) >= (
            cos_h[rows, None] * lam - sin_h[rows, None] * g
        )
        fit &= np.abs(dx * vx[None, cols] + dy * vy[None, cols]) >= (
            cos_h[None, cols] * lam - sin_h[None, cols] * g
        )
        fit &= np.arange(i0 + 1, m)[None, :] > np.arange(i0, i1)[:, None]
        bi, bj = np.nonzero(fit)  # row-major: triu_indices order
        ii, jj = bi + i0, bj + i0 + 1
        d = np.c_[dx[bi, bj], dy[bi, bj]]
        D = np.hypot(d[:, 0], d[:, 1])
        beta = np.arctan2(d[:, 1], d[:, 0])
        # Exact: the tangent of senses (s_i, s_j) leaves the centre line at
        # asin(k / D), k = s_j r_j - s_i r_i, and touches circle i where its
        # outward normal points at (direction - s_i pi / 2).
        s_i, s_j = sign[sa], sign[sb]
        k = s_j * r[jj, None] - s_i * r[ii, None]
        with np.errstate(divide="ignore", invalid="ignore"):
            theta = beta[:, None] - np.arcsin(np.clip(k / D[:, None], -1.0, 1.0))
        ok = np.abs(k) <= D[:, None] * (1 + 1e-6)
        ok &= _off_angle(theta - s_i * math.pi / 2, centre[ii, None]) <= half[ii, None]
        ok &= _off_angle(theta - s_j * math.pi / 2, centre[jj, None]) <= half[jj, None]
        pi_, ci_ = np.nonzero(ok)  # row-major: pair order, then combination order
        out_a.append(2 * ii[pi_] + sa[ci_])
        out_b.append(2 * jj[pi_] + sb[ci_])
        kept += len(pi_)
        if kept > MAX_TANGENTS:
            _too_many_tangents(kept, at_least=True)
        guard()
        i0 = i1
    return np.concatenate(out_a), np.concatenate(out_b)


def _off_angle(a: NDArray, b: NDArray) -> NDArray:
    """Angle between directions ``a`` and ``b`` (radians), in [0, pi]."""
    return np.abs(np.mod(a - b + math.pi, TWO_PI) - math.pi)


def _too_many_tangents(n: int, *, at_least: bool = False) -> None:
    more = "more than " if at_least else ""
    raise WorkLimitError(
        f"the obstacles make {more}{n} candidate tangents: at most {MAX_TANGENTS} "
        "(fewer or simpler obstacles)"
    )


def _obstacle_graph(scene: _Scene, guard: _Guard) -> _ObstacleGraph:
    guard()
    grid = _Grid(
        np.concatenate([scene.node_c[: scene.n_disk], scene.cap_a]),
        np.concatenate([scene.node_c[: scene.n_disk], scene.cap_b]),
        np.concatenate([scene.node_r[: scene.n_disk], scene.cap_r]),
        scene.n_disk,
    )
    guard()
    A, B = _candidate_tangents(scene, guard)
    C, R, S, e_in, e_out = _directed(scene, np.zeros((0, 2)), np.zeros(0), np.zeros(0))
    p_a, p_b, ok = _tangents(A, B, C, R, S, e_in, e_out, guard)
    guard()
    ok[ok] = _segments_clear(p_a[ok], p_b[ok], grid, guard)
    # Where disks cut route circles, and which capsules come near them.
    circ, shape = grid.near_circles(scene.node_c, scene.node_r, guard)
    disk = shape < scene.n_disk
    ci, k = circ[disk], shape[disk]
    D = np.linalg.norm(scene.node_c[ci] - grid.a[k], axis=1)
    r, rk = scene.node_r[ci], grid.r[k]
    cut = (D < (r + rk) * (1 - CONTACT_RTOL)) & (D + rk > r) & (ci != k)
    ci, k = ci[cut], k[cut]
    ang = np.arctan2(grid.a[k, 1] - scene.node_c[ci, 1], grid.a[k, 0] - scene.node_c[ci, 0])
    # Capsules that can reach a circle: core closer than the two radii.
    near_c, near_k = circ[~disk], shape[~disk]
    e = grid.span[near_k]
    d2 = _point_segment_d2(
        scene.node_c[near_c, 0], scene.node_c[near_c, 1], grid.a[near_k, 0], grid.a[near_k, 1],
        grid.ue[near_k, 0], grid.ue[near_k, 1], e,
    )  # fmt: skip
    reach = scene.node_r[near_c] + grid.r[near_k]
    near = d2 < reach * reach
    near_c, near_k = near_c[near], near_k[near]
    guard()
    return _ObstacleGraph(
        scene,
        grid,
        A,
        B,
        p_a,
        p_b,
        ok,
        len(A),
        np.concatenate([2 * ci, 2 * ci + 1]),
        np.concatenate([ang, ang]),
        near_c,
        near_k,
    )


def route_around_obstacles(
    start: ArrayLike,
    goal: ArrayLike,
    radius: float,
    obstacles: Obstacles,
    *,
    margin: float = 0.0,
    names: tuple[str | Name, str | Name] = (Name("start"), Name("goal")),
    cancel: threading.Event | None = None,
    deadline: float | None = None,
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
    names : (Name, Name)
        What messages call the two poses (a leg between waypoints is not
        from "start" to "goal"); a plain string names no field.
    cancel : threading.Event or None
        Looked at between chunks of work: once set, planning stops within
        about 0.1 s with :class:`~quadwalk.errors.CancelledError`.
    deadline : float or None
        A :func:`time.monotonic` time: planning still running then stops with
        :class:`~quadwalk.errors.WorkLimitError`.

    Returns
    -------
    Route

    Raises
    ------
    InputError
        Start or goal inside an inflated obstacle, or no route.
    WorkLimitError
        The obstacles need more work than the limits in this module allow
        (checked before the work), or the deadline passed.
    CancelledError
        ``cancel`` was set.
    """
    (route,) = routes_between(
        [start, goal], radius, obstacles, margin=margin, names=names, cancel=cancel,
        deadline=deadline,
    )  # fmt: skip
    return route


def routes_between(
    poses: Sequence[ArrayLike],
    radius: float,
    obstacles: Obstacles,
    *,
    margin: float = 0.0,
    names: Sequence[str | Name] | None = None,
    cancel: threading.Event | None = None,
    deadline: float | None = None,
) -> list[Route]:
    """:func:`route_around_obstacles` from each pose to the next; the obstacles'
    tangent graph is built once for all legs.

    Parameters
    ----------
    poses : sequence of array-like, shape (3,) each, at least two
    names : sequence of Name, one per pose
        What messages call the poses; default "start", "via 1", ..., "goal"
        (:func:`~quadwalk.route.waypoints.point_names`).
    radius, obstacles, margin, cancel, deadline
        As for :func:`route_around_obstacles`.

    Returns
    -------
    list of Route, one per leg
    """
    guard = _Guard(cancel, deadline)
    guard()
    if not (math.isfinite(radius) and 0 < radius <= MAX_RADIUS):
        raise InputError(
            f"minimum turning radius must be a number > 0 and at most {MAX_RADIUS:g} m, "
            f"got {show_number(radius)}", field="min_radius",
        )  # fmt: skip
    if not (math.isfinite(margin) and 0 <= margin <= MAX_RADIUS):
        raise InputError(
            f"obstacle margin must be a number >= 0 and at most {MAX_RADIUS:g} m, "
            f"got {show_number(margin)}", field="margin",
        )  # fmt: skip
    P = [np.asarray(p, float) for p in poses]
    if names is None:
        names = point_names(len(P) - 2)
    for k, (name, pose) in enumerate(zip(names, P, strict=True)):
        point = (Ref("point", k),)
        if not np.all(np.isfinite(pose)):
            raise InputError(name, f": pose must be finite numbers, got {list(pose)}",
                             objects=point)  # fmt: skip
        if not np.all(np.abs(pose[:2]) <= MAX_COORD):
            raise InputError(name, f": pose must be within {MAX_COORD:g} m, got {list(pose)}",
                             objects=point)  # fmt: skip
    for k in range(len(P) - 1):
        if math.dist(P[k][:2], P[k + 1][:2]) == 0 and P[k][2] == P[k + 1][2]:
            raise InputError(names[k], " and ", names[k + 1], " are the same pose: nothing to "
                             "route", objects=(Ref("point", k), Ref("point", k + 1)))  # fmt: skip
    scene = _scene(obstacles, margin, radius)
    for k, (name, pose) in enumerate(zip(names, P, strict=True)):
        _check_outside(scene, obstacles, name, pose, margin, radius, k)
    og = _obstacle_graph(scene, guard)
    # Each leg searches the obstacle tangents both ways, two nodes each, and its
    # own tangents from and to its poses.
    per_leg = 4 * int(og.ok.sum()) + 8 * scene.n_node + 16
    legs = len(P) - 1
    if legs * per_leg > MAX_SEARCH_NODES:
        what = f"{legs} legs of" if legs > 1 else "a"
        raise WorkLimitError(
            f"the route searches {what} {per_leg} graph nodes: at most "
            f"{MAX_SEARCH_NODES} in all (fewer or simpler obstacles, or fewer waypoints)"
        )
    routes = []
    for k in range(len(P) - 1):
        graph, length = _search(P[k], P[k + 1], radius, og, guard, (names[k], names[k + 1]))
        routes.append(Route(graph, length, scene.node_c, scene.node_r, scene.polygons, scene.rho))
    return routes


def _check_outside(
    scene: _Scene,
    obstacles: Obstacles,
    name: str | Name,
    pose: NDArray,
    margin: float,
    radius: float,
    k: int = 0,
) -> None:
    """InputError naming the obstacle pose ``k`` (of the route's points) lies inside of."""
    culprits = obstacles.names
    x, y = pose[:2]
    c, r = scene.node_c[: scene.n_disk], scene.node_r[: scene.n_disk]
    d = np.linalg.norm(c - pose[:2], axis=1)
    inside = np.flatnonzero(d < r * (1 - CONTACT_RTOL))
    if inside.size:
        j = int(inside[np.argmin(d[inside] - r[inside])])
        o = int(scene.node_src[j])
        raise InputError(
            name, f" ({x:g}, {y:g}) is inside {culprits[o]} "
            f"(clearance radius {r[j]:g} m: {_clearance_why(r[j], margin, radius)})",
            objects=(Ref("point", k), *obstacles.ref(o)),
        )  # fmt: skip
    if len(scene.cap_r):
        a, b = scene.cap_a, scene.cap_b
        e = b - a
        Le = np.linalg.norm(e, axis=1)
        ue = e / Le[:, None]
        px, py = np.full(len(Le), x), np.full(len(Le), y)
        d2 = _point_segment_d2(px, py, a[:, 0], a[:, 1], ue[:, 0], ue[:, 1], Le)
        near = np.flatnonzero(d2 < scene.cap_r**2 * (1 - 2 * CONTACT_RTOL))
        if near.size:
            o = int(scene.cap_src[int(near[np.argmin(d2[near])])])
            raise InputError(
                name, f" ({x:g}, {y:g}) is inside {culprits[o]} "
                f"(clearance {scene.rho:g} m from its edges: "
                f"{_clearance_why(scene.rho, margin, radius, polygon=True)})",
                objects=(Ref("point", k), *obstacles.ref(o)),
            )  # fmt: skip
    for j, P in enumerate(scene.polygons):
        if points_in_polygon(pose[:2], P):
            o = len(obstacles.radii) + j
            raise InputError(name, f" ({x:g}, {y:g}) is inside {culprits[o]}",
                             objects=(Ref("point", k), *obstacles.ref(o)))  # fmt: skip


def _clearance_why(clearance: float, margin: float, radius: float, *, polygon: bool = False) -> str:
    """How an inflated radius came about, for messages."""
    if clearance <= radius * (1 + 1e-12):  # inflate() raised it to the turning radius
        return f"at least the turning radius {radius:g} m"
    return f"the {margin:g} m margin" if polygon else f"its radius + {margin:g} m margin"


def _pose_circles(pose: NDArray, radius: float) -> tuple[NDArray, NDArray, NDArray]:
    """Left and right circles through a pose: centres (2, 2), senses (2,), angles (2,)."""
    x, y, h = pose
    s = np.array([1.0, -1.0])
    c = np.stack([x - s * radius * math.sin(h), y + s * radius * math.cos(h)], axis=-1)
    return c, s, h - s * math.pi / 2


def _capsule_pairs(
    og: _ObstacleGraph, circles: NDArray, count: NDArray, first: NDArray
) -> tuple[NDArray, NDArray]:
    """(item, capsule) pairs: items are grouped by physical route circle
    (``count`` of them from ``first`` on circle ``circles[i]``)."""
    nc, nk = og.near_circle, og.near_capsule
    sel = np.isin(nc, circles)
    nc, nk = nc[sel], nk[sel]
    pos = np.searchsorted(circles, nc)
    reps = count[pos]
    item = _ranges(first[pos], reps)
    return item, np.repeat(nk, reps)


def _search(
    start: NDArray,
    goal: NDArray,
    rho: float,
    og: _ObstacleGraph,
    guard: _Guard,
    names: tuple[str | Name, str | Name] = (Name("start"), Name("goal")),
) -> tuple[PathGraph, float]:
    scene, grid = og.scene, og.grid
    n = scene.n_node
    # Directed circles: route circle o with sense +1 is 2o, with -1 is 2o+1; then
    # start L, start R, goal L, goal R.
    cs, ss, a_start = _pose_circles(start, rho)
    cg, sg, a_goal = _pose_circles(goal, rho)
    C, R, S, e_in, e_out = _directed(
        scene, np.concatenate([cs, cg]), np.full(4, rho), np.concatenate([ss, sg])
    )
    first_start, first_goal = 2 * n, 2 * n + 2

    # Start -> route circle, route circle -> goal, start -> goal.
    obst = np.arange(2 * n)
    A = []
    B = []
    for s in (first_start, first_start + 1):
        A.append(np.full(2 * n + 2, s))
        B.append(np.concatenate([obst, [first_goal, first_goal + 1]]))
    for g in (first_goal, first_goal + 1):
        A.append(obst)
        B.append(np.full(2 * n, g))
    A_e = np.concatenate(A)
    B_e = np.concatenate(B)
    pa_e, pb_e, ok_e = _tangents(A_e, B_e, C, R, S, e_in, e_out, guard)
    guard()
    ok_e[ok_e] = _segments_clear(pa_e[ok_e], pb_e[ok_e], grid, guard)
    n_pair = og.n_pair
    A = np.concatenate([og.A, A_e])
    B = np.concatenate([og.B, B_e])
    p_a = np.concatenate([og.p_a, pa_e])
    p_b = np.concatenate([og.p_b, pb_e])
    ok = np.concatenate([og.ok, ok_e])
    # Route circle pair segments also serve the reverse direction.
    rev = np.arange(n_pair)
    A, B = np.concatenate([A, B[rev] ^ 1]), np.concatenate([B, A[rev] ^ 1])
    p_a, p_b = np.concatenate([p_a, p_b[rev]]), np.concatenate([p_b, p_a[rev]])
    ok = np.concatenate([ok, ok[rev]])
    A, B, p_a, p_b = A[ok], B[ok], p_a[ok], p_b[ok]
    T = len(A)
    if T == 0:
        first = Name("start", "the start") if names[0] == Name("start") else names[0]
        raise InputError("no route: every tangent from ", first, " is blocked by obstacles")
    tlen = np.linalg.norm(p_b - p_a, axis=1)
    guard()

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

    # Arcs on route circles: a ring through the tangent points in travel order.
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
        # A disk cutting into circle o blocks the one ring piece its cut lies in.
        bi, bang = og.cut_circle, og.cut_angle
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
        if len(og.near_capsule):
            # Pieces on both directed circles of each physical circle, by circle.
            phys = circ[starts] // 2
            uniq, inv = np.unique(phys, return_inverse=True)
            count = np.zeros(len(uniq), np.intp)
            np.add.at(count, inv, ends - starts + 1)
            first_p = np.full(len(uniq), len(on_obst))
            np.minimum.at(first_p, inv, starts)
            # Both senses of a circle are neighbours in ``circ`` order: contiguous.
            item, capsule = _capsule_pairs(og, uniq, count, first_p)
            for i in range(0, len(item), CHUNK):
                it, cp = item[i : i + CHUNK], capsule[i : i + CHUNK]
                cc = circ[it]
                hit = _arcs_hit_capsules(
                    C[cc], R[cc], S[cc], key[it], sweep[it], grid.a[cp], grid.b[cp], grid.r[cp]
                )
                blocked[it[hit]] = True
                guard(2 * len(it))  # an arc test costs about two segment tests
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
            free = _pose_arcs_free(
                og, C[ci], R[ci], sense, angles[s], node_angle[nodes], sweep, kind, guard
            )
            nodes, sweep = nodes[free], sweep[free]
            special = 2 * T + 2 * g + s
            if kind == "start":
                src.append(np.full(len(nodes), special))
                dst.append(nodes)
            else:
                src.append(nodes)
                dst.append(np.full(len(nodes), special))
            w.append(rho * sweep)
    guard()

    src_a = np.concatenate(src)
    dst_a = np.concatenate(dst)
    w_a = np.concatenate(w)
    N = 2 * T + 4
    G = coo_matrix((np.maximum(w_a, 1e-300), (src_a, dst_a)), shape=(N, N)).tocsr()
    dist, pred, _ = dijkstra(G, indices=[2 * T, 2 * T + 1], min_only=True, return_predecessors=True)
    guard()
    goals = np.array([2 * T + 2, 2 * T + 3])
    best = int(goals[np.argmin(dist[goals])])
    if not np.isfinite(dist[best]):
        raise InputError(
            "no route: the obstacles leave no collision-free way from ", names[0], " to ",
            names[1], " (lower ", Name("min_radius", "--min-radius"), ", ",
            Name("margin", "--clearance or --half-width"), ", or move ",
            Name("poses", "start or goal"), ")",
        )  # fmt: skip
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


def _pose_arcs_free(
    og: _ObstacleGraph,
    c: NDArray,
    r: float,
    sense: float,
    pose_angle: float,
    angles: NDArray,
    sweep: NDArray,
    kind: str,
    guard: _Guard,
) -> NDArray[np.bool_]:
    """Which arcs between a pose and tangent points on its circle enter no obstacle.

    ``sweep`` (shape (k,)) is how far each arc turns from the pose (start) or to
    it (goal), radians, at the tangent points' ``angles``.
    """
    scene, grid = og.scene, og.grid
    c1, r1 = c[None], np.array([r])
    _, shape = grid.near_circles(c1, r1, guard)
    disk = shape < scene.n_disk
    k = shape[disk]
    D = np.linalg.norm(grid.a[k] - c, axis=1)
    cut = (D < (r + grid.r[k]) * (1 - CONTACT_RTOL)) & (D + grid.r[k] > r)
    k = k[cut]
    free = np.ones(len(sweep), bool)
    if len(k):
        # A cut contains no tangent point nor the pose: its middle tells which
        # arcs it blocks.
        bang = np.arctan2(grid.a[k, 1] - c[1], grid.a[k, 0] - c[0])
        if kind == "start":
            bk = _arc_key(bang, pose_angle, sense)
        else:
            bk = _arc_key(pose_angle, bang, sense)
        free = sweep < bk.min()
    caps = shape[~disk]
    rows = max(1, CHUNK // max(len(caps), 1))
    idx = np.flatnonzero(free) if len(caps) else np.zeros(0, np.intp)
    for i in range(0, len(idx), rows):
        it = np.repeat(idx[i : i + rows], len(caps))
        cp = np.tile(caps, len(idx[i : i + rows]))
        if kind == "start":
            k0 = np.full(len(it), _arc_key(np.array(pose_angle), 0.0, sense))
        else:
            k0 = _arc_key(angles[it], 0.0, sense)
        hit = _arcs_hit_capsules(
            np.broadcast_to(c, (len(it), 2)),
            np.full(len(it), r),
            np.full(len(it), sense),
            k0,
            sweep[it],
            grid.a[cp],
            grid.b[cp],
            grid.r[cp],
        )
        free[it[hit]] = False
        guard(2 * len(it))
    return free
