"""Routes around obstacles: collision-free, equal to exhaustive search on
small scenes, clear errors."""

from __future__ import annotations

import itertools
import json
import math
import threading
import time

import numpy as np
import pytest

import quadwalk.route.obstacles as obstacles_module
from quadwalk.errors import CancelledError, InputError, WorkLimitError
from quadwalk.path import Circle, PathGraph, build_path
from quadwalk.route import Obstacles, obstacles_from_json, route_around_obstacles, scenes
from quadwalk.route.obstacles import inflate, points_in_polygon

RADIUS = 0.5
MARGIN = 0.2


def clearance(path, centers, radii, step=1e-3) -> float:
    s = np.linspace(0.0, path.total_length, int(path.total_length / step) + 2)
    p = path.evaluate(s).position
    return float((np.linalg.norm(p[:, None] - centers[None], axis=-1) - radii).min())


def random_scene(seed: int, n: int) -> Obstacles:
    rng = np.random.default_rng(seed)
    c = np.c_[rng.uniform(-2.5, 2.5, n), rng.uniform(-1.5, 1.5, n)]
    return Obstacles(c, rng.uniform(0.2, 0.7, n))


def exhaustive(start, goal, centers, radii) -> float:
    """Shortest collision-free route over every sequence of distinct obstacle
    circles and senses (start and goal circles either way), sampled densely."""
    best = math.inf
    n = len(radii)
    x0, y0, h0 = start
    x1, y1, h1 = goal
    for s0, s1 in itertools.product((1, -1), repeat=2):
        c0 = Circle((x0 - s0 * RADIUS * math.sin(h0), y0 + s0 * RADIUS * math.cos(h0)), RADIUS, s0)
        c1 = Circle((x1 - s1 * RADIUS * math.sin(h1), y1 + s1 * RADIUS * math.cos(h1)), RADIUS, s1)
        for k in range(n + 1):
            for order in itertools.permutations(range(n), k):
                for senses in itertools.product((1, -1), repeat=k):
                    mid = tuple(
                        Circle(tuple(centers[i]), float(radii[i]), s)
                        for i, s in zip(order, senses, strict=True)
                    )
                    graph = PathGraph(
                        (c0, *mid, c1), False, h0 - s0 * math.pi / 2, h1 - s1 * math.pi / 2
                    )
                    try:
                        path = build_path(graph)
                    except InputError:
                        continue
                    if path.total_length >= best:
                        continue
                    if clearance(path, centers, radii, 2e-3) > -1e-9:
                        best = path.total_length
    return best


@pytest.mark.parametrize("seed", range(8))
def test_matches_exhaustive_search_on_small_scenes(seed: int) -> None:
    obstacles = random_scene(seed, 3)
    start = np.array([-4.0, 0.1, 0.3 * (seed % 3 - 1)])
    goal = np.array([4.0, -0.2, 0.5 * (seed % 2)])
    centers, radii, _ = inflate(obstacles, MARGIN, RADIUS)
    route = route_around_obstacles(start, goal, RADIUS, obstacles, margin=MARGIN)
    path = build_path(route.graph)
    assert abs(path.total_length - route.length) < 1e-9
    assert clearance(path, centers, radii) > -1e-9
    ref = exhaustive(start, goal, centers, radii)
    assert route.length == pytest.approx(ref, abs=1e-6)


@pytest.mark.parametrize("seed", range(5))
def test_dense_fields_are_collision_free_and_exact(seed: int) -> None:
    rng = np.random.default_rng(seed)
    n = 60
    c = rng.uniform(-8, 8, (n, 2))
    keep = (np.linalg.norm(c - [-9, -9], axis=1) > 2.5) & (np.linalg.norm(c - [9, 9], axis=1) > 2.5)
    obstacles = Obstacles(c[keep], rng.uniform(0.2, 0.6, keep.sum()))
    start, goal = np.array([-9.0, -9.0, 0.0]), np.array([9.0, 9.0, 1.2])
    route = route_around_obstacles(start, goal, RADIUS, obstacles, margin=MARGIN)
    path = build_path(route.graph)
    assert abs(path.total_length - route.length) < 1e-9
    assert clearance(path, route.centers, route.radii) > -1e-9
    end = path.evaluate(path.total_length)
    assert np.linalg.norm(end.position - goal[:2]) < 1e-9
    assert abs(math.remainder(float(end.heading) - goal[2], 2 * math.pi)) < 1e-9
    np.testing.assert_allclose(path.end[:-1], path.start[1:], atol=1e-9)
    np.testing.assert_allclose(path.heading1[:-1], path.heading0[1:], atol=1e-9)
    assert np.all(np.abs(path.curvature) <= 1 / RADIUS + 1e-12)
    # Never shorter than the straight-line distance, and free space gives Dubins CSC.
    assert route.length >= math.dist(start[:2], goal[:2])


def test_no_obstacles_gives_the_best_arc_line_arc() -> None:
    from quadwalk.route import dubins_words

    start, goal = [0.0, 0.0, 0.0], [6.0, 3.0, 2.0]
    route = route_around_obstacles(start, goal, 1.0, Obstacles())
    csc = np.nansum(dubins_words(start, goal, 1.0)[:4], axis=-1).min()
    assert route.length == pytest.approx(csc, abs=1e-9)


def test_polygon_is_avoided() -> None:
    square = np.array([[-1.0, -1.0], [1.0, -1.0], [1.0, 1.0], [-1.0, 1.0]])
    obstacles = Obstacles(polygons=(square,))
    route = route_around_obstacles([-4, 0, 0], [4, 0, 0], 0.3, obstacles, margin=0.2)
    path = build_path(route.graph)
    s = np.linspace(0, path.total_length, 20000)
    p = path.evaluate(s).position
    # Distance to the square (Chebyshev box distance is exact outside the corners'
    # diagonals; use the true point-to-box distance).
    d = np.linalg.norm(np.maximum(np.abs(p) - 1.0, 0.0), axis=1)
    assert d.min() >= 0.2 - 1e-9
    assert route.length > 8.0


def test_no_route_when_the_goal_is_walled_in() -> None:
    ang = np.linspace(0, 2 * np.pi, 16, endpoint=False)
    ring = Obstacles(4.0 * np.c_[np.cos(ang), np.sin(ang)], np.full(16, 0.8))
    with pytest.raises(InputError, match="no route"):
        route_around_obstacles([-8, 0, 0], [0, 0, 0], 0.5, ring, margin=0.2)


def test_start_or_goal_inside_an_obstacle_is_named() -> None:
    obstacles = obstacles_from_json(
        [{"center": [5, 5], "radius": 1}, {"center": [0, 0], "radius": 0.5}]
    )
    with pytest.raises(InputError, match=r"goal \(0.3, 0\) is inside obstacle 2"):
        route_around_obstacles([-5, 0, 0], [0.3, 0, 0], 0.5, obstacles, margin=0.2)
    poly = obstacles_from_json([{"polygon": [[-3, -3], [3, -3], [3, 3], [-3, 3]]}])
    with pytest.raises(InputError, match=r"start .* is inside obstacle 1"):
        route_around_obstacles([0, 0, 0], [9, 0, 0], 0.5, poly, margin=0.2)


@pytest.mark.parametrize(
    ("doc", "message"),
    [
        ({"a": 1}, "must be a list"),
        ([{"center": [0, 0]}], "obstacle 1: missing field 'radius'"),
        ([{"center": [0, 0], "radius": -1}], "obstacle 1: radius must be > 0"),
        ([{"center": [0, 0], "radius": 1}, {"center": [0, "x"], "radius": 1}], "obstacle 2"),
        ([{"polygon": [[0, 0], [1, 1]]}], "at least three"),
        ([{"polygon": [[0, 0], [1, 1], [2, 2]]}], "zero area"),
        ([{"center": [0, 0], "radius": 1, "color": "red"}], "unknown field 'color'"),
    ],
)
def test_bad_obstacle_files(doc, message: str) -> None:
    with pytest.raises(InputError, match=message):
        obstacles_from_json(json.loads(json.dumps(doc)))


def test_numbering_follows_the_file() -> None:
    obstacles = obstacles_from_json(
        [{"polygon": [[10, 10], [11, 10], [11, 11]]}, {"center": [0, 0], "radius": 1}]
    )
    assert obstacles.names == ["obstacle 2", "obstacle 1"]


# ------------------------------------------------------------------ waypoints among obstacles


@pytest.mark.parametrize("seed", range(6))
def test_waypoints_among_obstacles_pass_each_point_clear_of_every_obstacle(seed: int) -> None:
    from quadwalk.route.plan import plan_route, via_headings

    rng = np.random.default_rng(100 + seed)
    obstacles = random_scene(seed, 5)
    start, goal = np.array([-5.0, -2.0, 0.3]), np.array([5.0, 2.0, -0.4])
    # waypoints where no inflated obstacle is
    centers, radii, _ = inflate(obstacles, MARGIN, RADIUS)
    via = []
    while len(via) < 2:
        p = rng.uniform([-3.5, -2.5], [3.5, 2.5])
        if np.all(np.linalg.norm(centers - p, axis=1) > radii + 0.05):
            via.append(p)
    try:
        plan = plan_route(start, goal, RADIUS, via=via, obstacles=obstacles, margin=MARGIN)
    except InputError as e:  # a waypoint walled in by its neighbours: said, not crashed
        assert "no route" in str(e)
        return
    path = build_path(plan.graph)
    assert path.total_length == pytest.approx(plan.length, abs=1e-9)  # the legs add up
    assert clearance(path, centers, radii) > -1e-9
    # through every waypoint, along the polyline's bisector there
    s, dist = path.nearest(np.array(via))
    assert np.all(dist < 1e-7), dist
    ends = path.evaluate(np.array([0.0, path.total_length]))
    np.testing.assert_allclose(ends.position, [start[:2], goal[:2]], atol=1e-9)
    heading = path.evaluate(s).heading
    want = via_headings(np.vstack([start[:2], via, goal[:2]]))
    np.testing.assert_allclose(np.remainder(heading - want + np.pi, 2 * np.pi) - np.pi, 0,
                               atol=1e-6)  # fmt: skip
    # G1 everywhere, turning no tighter than the radius
    np.testing.assert_allclose(path.end[:-1], path.start[1:], atol=1e-9)
    dh = np.remainder(path.heading1[:-1] - path.heading0[1:] + np.pi, 2 * np.pi) - np.pi
    np.testing.assert_allclose(dh, 0, atol=1e-9)
    assert np.all(np.abs(path.curvature) <= 1 / RADIUS + 1e-12)
    # each leg is the shortest route between its poses: the total is their sum
    poses = [start, *[(*v, h) for v, h in zip(via, want, strict=True)], goal]
    legs = [route_around_obstacles(a, b, RADIUS, obstacles, margin=MARGIN).length
            for a, b in itertools.pairwise(poses)]  # fmt: skip
    assert plan.length == pytest.approx(sum(legs), abs=1e-9)


def test_a_waypoint_inside_an_obstacle_is_named() -> None:
    from quadwalk.route.plan import plan_route

    obstacles = obstacles_from_json([{"center": [3, 0], "radius": 1}])
    with pytest.raises(InputError, match=r"--via #2 \(3.2, 0.1\) is inside obstacle 1"):
        plan_route([0, 0, 0], [8, 0, 0], 0.5, via=[[1.5, 2.0], [3.2, 0.1]], obstacles=obstacles)
    same = r"--start and --via #1 coincide: nothing to route between"
    with pytest.raises(InputError, match=same):
        plan_route([0, 0, 0], [8, 0, 0], 0.5, via=[[0, 0]], obstacles=obstacles)


def test_turns_of_a_graph_chain_back_to_the_graph() -> None:
    from quadwalk.route.chain import chain_to_graph, turns_of_graph
    from quadwalk.route.plan import plan_route

    plan = plan_route([0, 0, 0], [9, 1, 0.5], 0.7, via=[[3, 2], [6, -1]])
    turns, a0, a1 = turns_of_graph(plan.graph)
    again = chain_to_graph(turns, a0, a1)
    p, q = build_path(plan.graph), build_path(again)
    assert q.total_length == pytest.approx(p.total_length, abs=1e-9)
    s = np.linspace(0, p.total_length, 500)
    np.testing.assert_allclose(q.evaluate(s).position, p.evaluate(s).position, atol=1e-9)


# ------------------------------------------------------------------ polygons at scale
# The cases (issue 12): before, 200 thin triangles took minutes and
# gigabytes. The bounds are generous for a loaded CI machine; the benchmark
# (benchmarks/bench_route.py) reports the real times.

FIELD_START, FIELD_GOAL = list(scenes.START), list(scenes.GOAL)
thin_triangles, star_polygons = scenes.thin_triangles, scenes.star_polygons
wiggly_polygon = scenes.wiggly_polygon


def polygon_clearance(points, polygons) -> float:
    """Least distance from points (m, 2) to the edges of the polygons, metres
    (exact for the edges within 1 m of a point; farther ones do not matter)."""
    from scipy.spatial import cKDTree

    a = np.concatenate(polygons)
    b = np.concatenate([np.roll(P, -1, axis=0) for P in polygons])
    e = b - a
    half = 0.5 * float(np.linalg.norm(e, axis=1).max())
    near = cKDTree(0.5 * (a + b)).query_ball_point(points, 1.0 + half)
    i = np.repeat(np.arange(len(points)), [len(n) for n in near])
    if len(i) == 0:
        return np.inf
    k = np.concatenate([np.asarray(n, int) for n in near])
    w = points[i] - a[k]
    t = np.clip((w * e[k]).sum(-1) / (e[k] * e[k]).sum(-1), 0, 1)
    return float(np.linalg.norm(w - t[:, None] * e[k], axis=-1).min())


def assert_clear_of_polygons(route, obstacles: Obstacles, clearance: float) -> None:
    """The route keeps ``clearance`` (< 1 m) from every polygon edge, and starts
    outside them all (so, staying off the edges, never enters one)."""
    path = build_path(route.graph)
    assert abs(path.total_length - route.length) < 1e-9
    p = path.evaluate(np.linspace(0, path.total_length, 50_000)).position
    assert not any(points_in_polygon(p[0], P) for P in obstacles.polygons)
    assert polygon_clearance(p, obstacles.polygons) > clearance * (1 - 1e-6) - 1e-9


@pytest.mark.parametrize(
    ("scene", "radius"),
    [(thin_triangles, 0.5), (thin_triangles, 1.0), (star_polygons, 0.5), (wiggly_polygon, 0.5)],
)
def test_many_or_large_polygons_route_fast_and_clear(scene, radius: float) -> None:
    obstacles = scene()
    t0 = time.monotonic()
    route = route_around_obstacles(FIELD_START, FIELD_GOAL, radius, obstacles, margin=MARGIN)
    elapsed = time.monotonic() - t0
    assert elapsed < 5.0, elapsed  # about 0.2-0.8 s on two cores (was 35-244 s)
    assert route.length > math.dist(FIELD_START[:2], FIELD_GOAL[:2])
    assert_clear_of_polygons(route, obstacles, max(radius, MARGIN))


def _brute_force(monkeypatch) -> None:
    """No cone test, no pair test and one grid cell: every tangent between
    route circles goes to the exact collision tests."""

    def all_pairs(scene, guard):
        i, j = np.triu_indices(scene.n_node, 1)
        return (2 * i[:, None] + [0, 0, 1, 1]).ravel(), (2 * j[:, None] + [0, 1, 0, 1]).ravel()

    monkeypatch.setattr(obstacles_module, "_candidate_tangents", all_pairs)
    monkeypatch.setattr(obstacles_module, "CONE_TOL", np.inf)
    monkeypatch.setattr(obstacles_module, "H_FACTOR", 1e6)


def random_polygon_scene(seed: int) -> tuple[Obstacles, np.random.Generator]:
    rng = np.random.default_rng(seed)
    polys = []
    for _ in range(int(rng.integers(4, 12))):
        c, k = rng.uniform(-5, 5, 2), int(rng.integers(3, 12))
        a = np.sort(rng.uniform(0, 2 * np.pi, k))
        r = rng.uniform(0.3, 2.0) * rng.uniform(0.1, 1, k)
        polys.append(c + np.c_[r * np.cos(a), r * np.sin(a)])
    nc = int(rng.integers(0, 5))
    return Obstacles(rng.uniform(-5, 5, (nc, 2)), rng.uniform(0.1, 0.8, nc), tuple(polys)), rng


@pytest.mark.parametrize("seed", range(6))
def test_pruning_and_broad_phase_change_no_route(seed: int, monkeypatch) -> None:
    """The cone and pair tests and the grid only skip work: the same shortest
    route as testing every tangent exactly, and clear of every polygon."""
    obstacles, rng = random_polygon_scene(seed)
    start = [-7, rng.uniform(-3, 3), rng.uniform(-3, 3)]
    goal = [7, rng.uniform(-3, 3), rng.uniform(-3, 3)]
    radius, margin = float(rng.uniform(0.2, 1.0)), float(rng.uniform(0, 0.4))

    def solve():
        try:
            return route_around_obstacles(start, goal, radius, obstacles, margin=margin)
        except InputError as e:
            return str(e)

    fast = solve()
    with monkeypatch.context() as m:
        _brute_force(m)
        slow = solve()
    if isinstance(fast, str):
        assert fast == slow
        return
    assert fast.length == pytest.approx(slow.length, abs=1e-9)
    assert_clear_of_polygons(fast, obstacles, max(radius, margin))


def test_a_convex_polygon_is_passed_along_its_side() -> None:
    """The flat side is the common tangent of its two corner circles: the
    route runs along it at exactly the clearance (no cover bumps)."""
    box = np.array([[-2.0, -0.5], [2.0, -0.5], [2.0, 0.5], [-2.0, 0.5]])
    route = route_around_obstacles([-5, 1.0, 0], [5, 1.0, 0], 0.3, Obstacles(polygons=(box,)))
    # start and goal 0.5 m above the top side: straight over it at 0.5 m
    assert route.length == pytest.approx(10.0, abs=1e-9)
    obstacles = Obstacles(polygons=(box,))
    route = route_around_obstacles([-5, 0.6, 0], [5, 0.6, 0], 0.3, obstacles, margin=0.2)
    path = build_path(route.graph)
    p = path.evaluate(np.linspace(0, path.total_length, 20000)).position
    assert polygon_clearance(p, [box]) == pytest.approx(0.3, abs=1e-9)


# ------------------------------------------------------------------ work budget


def test_the_budget_refuses_huge_polygons_before_any_work() -> None:
    rng = np.random.default_rng(0)
    a = np.linspace(0, 2 * np.pi, 2000, endpoint=False)
    ring = np.c_[np.cos(a), np.sin(a)]
    obstacles = Obstacles(polygons=tuple(c + ring for c in rng.uniform(-50, 50, (200, 2))))
    t0 = time.monotonic()
    with pytest.raises(WorkLimitError, match=r"400000 polygon vertices: at most 20000"):
        route_around_obstacles([-60, -60, 0], [60, 60, 0], 0.5, obstacles, margin=0.2)
    assert time.monotonic() - t0 < 0.5
    # the same from JSON: refused while reading, before the vertices are checked
    doc = [{"polygon": (c + ring).tolist()} for c in rng.uniform(-50, 50, (20, 2))]
    t0 = time.monotonic()
    with pytest.raises(WorkLimitError, match=r"^the obstacles have 22000 polygon vertices: at"):
        obstacles_from_json(doc)
    assert time.monotonic() - t0 < 0.5


@pytest.mark.parametrize(
    ("make", "message"),
    [
        # 45 regular 100-gons: every vertex convex
        (lambda rng: Obstacles(polygons=tuple(
            c + 0.8 * np.c_[np.cos(t := np.linspace(0, 2 * np.pi, 100, endpoint=False)),
                            np.sin(t)] for c in rng.uniform(-30, 30, (45, 2)))),
         r"^the obstacles make 4500 route circles: at most 4000 \(fewer or simpler obstacles\)$"),
        # 500 circles: 2 * 500 * 499 tangents
        (lambda rng: Obstacles(rng.uniform(-30, 30, (500, 2)), np.full(500, 0.3)),
         r"^the obstacles make 499000 candidate tangents: at most 400000 "),
    ],
)  # fmt: skip
def test_the_budget_names_the_limit_and_the_value(make, message: str) -> None:
    obstacles = make(np.random.default_rng(1))
    t0 = time.monotonic()
    with pytest.raises(WorkLimitError, match=message):
        route_around_obstacles([-40, -40, 0], [40, 40, 0], 0.5, obstacles, margin=0.2)
    assert time.monotonic() - t0 < 1.0


def test_legs_between_waypoints_share_the_budget() -> None:
    from quadwalk.route.plan import plan_route

    # 100 circles spread thin: most of their 19,800 tangents are clear, and
    # each of 49 legs would search them all.
    rng = np.random.default_rng(3)
    obstacles = Obstacles(rng.uniform(-150, 150, (100, 2)), rng.uniform(0.2, 0.8, 100))
    centers, radii, _ = inflate(obstacles, MARGIN, RADIUS)
    via = []
    while len(via) < 48:
        v = rng.uniform(-140, 140, 2)
        if np.all(np.linalg.norm(centers - v, axis=1) > radii + 1):
            via.append(v)
    via.sort(key=lambda v: v[0])
    t0 = time.monotonic()
    with pytest.raises(WorkLimitError, match=r"^the route searches 49 legs of \d+ graph nodes: at"):
        plan_route([-160, 0, 0], [160, 0, 0], RADIUS, via=via, obstacles=obstacles, margin=MARGIN)
    assert time.monotonic() - t0 < 2.0  # refused once the shared graph is built
    # fewer legs pass
    plan = plan_route([-160, 0, 0], [160, 0, 0], RADIUS, via=via[::12], obstacles=obstacles,
                      margin=MARGIN)  # fmt: skip
    assert "through 4 waypoints" in plan.detail


# ------------------------------------------------------------------ cancel and deadline


@pytest.mark.parametrize("n_via", [0, 1])
def test_a_cancel_from_another_thread_stops_planning(n_via: int) -> None:
    from quadwalk.route.plan import plan_route

    obstacles = thin_triangles()
    free = [v for v in np.c_[np.linspace(-5, 5, 41), np.zeros(41)]
            if polygon_clearance(v[None], obstacles.polygons) > 1.0]  # fmt: skip
    via = free[:n_via]
    cancel = threading.Event()
    set_at = []

    def later() -> None:
        time.sleep(0.05)
        set_at.append(time.monotonic())
        cancel.set()

    threading.Thread(target=later, daemon=True).start()
    with pytest.raises(CancelledError, match="cancelled"):
        plan_route(FIELD_START, FIELD_GOAL, 0.5, via=via, obstacles=obstacles, margin=MARGIN,
                   cancel=cancel)  # fmt: skip
    assert set_at and time.monotonic() - set_at[0] < 0.5
    assert not isinstance(CancelledError("x"), InputError)
    # set before: nothing is done
    t0 = time.monotonic()
    with pytest.raises(CancelledError):
        route_around_obstacles(FIELD_START, FIELD_GOAL, 0.5, obstacles, cancel=cancel)
    assert time.monotonic() - t0 < 0.05


def test_a_passed_deadline_is_a_work_limit() -> None:
    from quadwalk.route.plan import plan_route

    t0 = time.monotonic()
    with pytest.raises(WorkLimitError, match=r"^route planning took longer than 0\.0[0-9]* s$"):
        plan_route(FIELD_START, FIELD_GOAL, 0.5, obstacles=thin_triangles(), margin=MARGIN,
                   deadline=time.monotonic() + 0.02)  # fmt: skip
    assert time.monotonic() - t0 < 0.5
    # a deadline far enough changes nothing
    obstacles = random_scene(0, 3)
    a = route_around_obstacles([-4, 0, 0], [4, 0, 0], RADIUS, obstacles, margin=MARGIN)
    b = route_around_obstacles([-4, 0, 0], [4, 0, 0], RADIUS, obstacles, margin=MARGIN,
                               deadline=time.monotonic() + 60)  # fmt: skip
    assert a.graph == b.graph


# ------------------------------------------------------------------ numbers of any size

BIG = 10**400  # what JSON "1000...0" (400 digits) decodes to


@pytest.mark.parametrize(
    ("doc", "message"),
    [
        ([{"center": [0, 0], "radius": BIG}],
         "obstacle 1: radius must be > 0 and at most 10000 m, got 1e+400"),
        ([{"center": [0, 0], "radius": 1}, {"center": [0, 0], "radius": -BIG}],
         "obstacle 2: radius must be > 0 and at most 10000 m, got -1e+400"),
        ([{"center": [BIG, 0], "radius": 1}],
         "obstacle 1: center must be a number in [-1e+06, 1e+06] m, got 1e+400"),
        ([{"center": [0, 2e6], "radius": 1}],
         "obstacle 1: center must be a number in [-1e+06, 1e+06] m, got 2e+06"),
        ([{"polygon": [[0, 0], [1, 0], [0, -3 * BIG]]}],
         "obstacle 1: vertex 3 must be a number in [-1e+06, 1e+06] m, got -3e+400"),
        ([{"center": [0, 0], "radius": 1e5}],
         "obstacle 1: radius must be > 0 and at most 10000 m, got 100000"),
        ([{"center": [0, 0], "radius": float("nan")}],
         "obstacle 1: radius must be > 0 and at most 10000 m, got nan"),
        ([{"center": [float("inf"), 0], "radius": 1}],
         "obstacle 1: center must be a number in [-1e+06, 1e+06] m, got inf"),
    ],
)  # fmt: skip
def test_obstacle_numbers_of_any_size_are_one_line_errors(doc, message: str) -> None:
    with pytest.raises(InputError) as e:
        obstacles_from_json(doc)
    assert str(e.value) == message


def test_huge_numbers_in_python_obstacles_and_poses_are_input_errors() -> None:
    for obstacles in (
        Obstacles(np.array([[1e300, 0.0]]), np.array([1.0])),
        Obstacles(np.array([[0.0, 0.0]]), np.array([np.inf])),
        Obstacles(polygons=(np.array([[0, 0], [1, 0], [0, 1e300]]),)),
    ):
        with pytest.raises(InputError, match="obstacle 1: "):
            route_around_obstacles([-5, 0, 0], [5, 0, 0], 0.5, obstacles)
    with pytest.raises(InputError, match=r"^start: pose must be within 1e"):
        route_around_obstacles([-1e300, 0, 0], [5, 0, 0], 0.5, Obstacles())
    with pytest.raises(InputError, match="minimum turning radius must be a number > 0 and at"):
        route_around_obstacles([-5, 0, 0], [5, 0, 0], 1e300, Obstacles())
