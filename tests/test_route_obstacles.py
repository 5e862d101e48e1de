"""Routes around obstacles: collision-free, equal to exhaustive search on
small scenes, clear errors."""

from __future__ import annotations

import itertools
import json
import math

import numpy as np
import pytest

from quadwalk.errors import InputError
from quadwalk.path import Circle, PathGraph, build_path
from quadwalk.route import Obstacles, obstacles_from_json, route_around_obstacles
from quadwalk.route.obstacles import inflate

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
