"""Routes through waypoints: free headings by dynamic programming, and
rounded polyline corners."""

from __future__ import annotations

import math

import numpy as np
import pytest

from quadwalk.errors import InputError
from quadwalk.path import build_path
from quadwalk.route import corner_route, shortest_dubins, waypoint_route
from quadwalk.route.waypoints import optimal_headings


def route_length(points: np.ndarray, headings: np.ndarray, radius: float) -> float:
    start = np.c_[points[:-1], headings[:-1]]
    goal = np.c_[points[1:], headings[1:]]
    return float(shortest_dubins(start, goal, radius).length.sum())


def assert_g1(path) -> None:
    np.testing.assert_allclose(path.end[:-1], path.start[1:], atol=1e-9)
    np.testing.assert_allclose(path.heading1[:-1], path.heading0[1:], atol=1e-9)


def scene(seed: int, m: int = 4):
    rng = np.random.default_rng(seed)
    via = rng.uniform(-5, 5, (m, 2))
    start = np.array([-7.0, rng.uniform(-2, 2), rng.uniform(-math.pi, math.pi)])
    goal = np.array([7.0, rng.uniform(-2, 2), rng.uniform(-math.pi, math.pi)])
    return start, goal, via, rng


@pytest.mark.parametrize("seed", range(6))
def test_route_passes_every_waypoint_and_beats_random_headings(seed: int) -> None:
    start, goal, via, rng = scene(seed)
    radius = 0.9
    graph, length, headings = waypoint_route(start, goal, via, radius)
    path = build_path(graph)
    assert abs(path.total_length - length) < 1e-9
    assert_g1(path)
    assert np.all(np.abs(path.curvature) <= 1 / radius + 1e-12)
    s, dist = path.nearest(via)
    assert dist.max() < 1e-9
    assert np.all(np.diff(s) > 0)  # in order
    # The heading there is the one chosen.
    h = path.evaluate(s).heading
    np.testing.assert_allclose(np.cos(h - headings[1:-1]), 1.0, atol=1e-12)
    end = path.evaluate(path.total_length)
    assert np.linalg.norm(end.position - goal[:2]) < 1e-9
    assert abs(math.remainder(float(end.heading) - goal[2], 2 * math.pi)) < 1e-9
    P = np.vstack([start[:2], via, goal[:2]])
    assert route_length(P, headings, radius) == pytest.approx(length, abs=1e-9)
    for _ in range(300):
        h = np.r_[start[2], rng.uniform(0, 2 * math.pi, len(via)), goal[2]]
        assert length <= route_length(P, h, radius) + 1e-9
    # Perturbing any single chosen heading never helps (a local optimum).
    for i in range(1, len(via) + 1):
        for dh in (-1e-3, 1e-3, -0.05, 0.05):
            h = headings.copy()
            h[i] += dh
            assert length <= route_length(P, h, radius) + 1e-9


@pytest.mark.parametrize("seed", range(4))
def test_gap_to_a_finer_grid(seed: int) -> None:
    """The documented gap: 72 headings + refinement vs 576 headings + refinement."""
    start, goal, via, _ = scene(seed + 10, 3)
    P = np.vstack([start[:2], via, goal[:2]])
    _, coarse = optimal_headings(P, start[2], goal[2], 1.0, n_headings=72)
    _, fine = optimal_headings(P, start[2], goal[2], 1.0, n_headings=576, n_starts=12)
    _, grid_only = optimal_headings(P, start[2], goal[2], 1.0, n_headings=72, refine=False)
    assert coarse <= grid_only + 1e-12
    assert coarse - fine < 1e-3 * fine


def test_no_waypoints_is_dubins() -> None:
    graph, length, _ = waypoint_route([0, 0, 0], [4, 3, 1.0], np.zeros((0, 2)), 1.0)
    assert length == pytest.approx(float(shortest_dubins([0, 0, 0], [4, 3, 1.0], 1.0).length))
    assert build_path(graph).total_length == pytest.approx(length, abs=1e-9)


def test_waypoint_on_a_straight_line_merges_nothing_it_should_not() -> None:
    graph, length, headings = waypoint_route([0, 0, 0], [10, 0, 0], [[5, 0]], 1.0)
    assert length == pytest.approx(10.0, abs=1e-9)
    assert headings[1] == pytest.approx(0.0, abs=1e-9)
    assert build_path(graph).total_length == pytest.approx(10.0, abs=1e-9)


def test_coincident_waypoints_are_refused() -> None:
    with pytest.raises(InputError, match="via 1 and via 2 coincide"):
        waypoint_route([0, 0, 0], [5, 0, 0], [[1, 1], [1, 1]], 1.0)


def test_corners_follow_the_polyline() -> None:
    pts = np.array([[0, 0], [5, 0], [5, 5], [10, 6], [14, 2]], float)
    radius = 0.8
    graph = corner_route(pts, radius)
    path = build_path(graph)
    assert_g1(path)
    assert len(graph.circles) == 5  # start, three corners, goal
    assert graph.radii.tolist() == [radius] * 5
    np.testing.assert_allclose(path.start[0], pts[0], atol=1e-12)
    np.testing.assert_allclose(path.end[-1], pts[-1], atol=1e-9)
    # Every line lies on its polyline edge; every corner arc is tangent to both edges.
    lines = np.flatnonzero(~path.is_arc & (path.length > 1e-12))
    assert len(lines) == 4
    for j, e in zip(lines, range(4), strict=True):
        a, b = pts[e], pts[e + 1]
        u = (b - a) / np.linalg.norm(b - a)
        for p in (path.start[j], path.end[j]):
            assert abs((p - a)[0] * u[1] - (p - a)[1] * u[0]) < 1e-9
    # Corner circles sit at distance R from both edges around each waypoint.
    for i, c in enumerate(graph.circles[1:-1], 1):
        for a, b in ((pts[i - 1], pts[i]), (pts[i], pts[i + 1])):
            u = (b - a) / np.linalg.norm(b - a)
            d = abs((np.array(c.center) - a) @ np.array([-u[1], u[0]]))
            assert d == pytest.approx(radius, abs=1e-9)
    # The rounded route is shorter than the polyline by the known corner savings.
    turn = []
    for i in range(1, 4):
        u0 = pts[i] - pts[i - 1]
        u1 = pts[i + 1] - pts[i]
        turn.append(abs(math.atan2(u0[0] * u1[1] - u0[1] * u1[0], u0 @ u1)))
    poly = np.linalg.norm(np.diff(pts, axis=0), axis=1).sum()
    saving = sum(2 * radius * math.tan(t / 2) - radius * t for t in turn)
    assert path.total_length == pytest.approx(poly - saving, abs=1e-9)


def test_corners_with_a_start_heading_off_the_edge() -> None:
    graph = corner_route([[0, 0], [6, 0], [6, 6]], 1.0, heading0=math.pi / 2)
    path = build_path(graph)
    assert_g1(path)
    assert abs(math.remainder(float(path.evaluate(0.0).heading) - math.pi / 2, 2 * math.pi)) < 1e-12


def test_corners_too_tight_name_the_waypoints() -> None:
    with pytest.raises(InputError, match="via 1 and via 2"):
        corner_route([[0, 0], [5, 0], [5, 1], [10, 1]], 1.0)
    with pytest.raises(InputError, match="via 1: the polyline doubles back"):
        corner_route([[0, 0], [5, 0], [0, 0.0000001]], 1.0)
