"""The first hour's stumbles (issue 13), each pinned by a test that fails without its fix."""

from __future__ import annotations

import math
from pathlib import Path as FilePath

import numpy as np

from quadwalk.path import build_path
from quadwalk.route.obstacles import load_obstacles, points_in_polygon
from quadwalk.route.plan import plan_route

ROOT = FilePath(__file__).resolve().parents[1]


def test_the_obstacle_example_route_has_no_empty_arcs() -> None:
    """Stumble 7: the README's obstacle route ran straight past a polygon corner
    circle as an arc of 0° (A7)."""
    obstacles = load_obstacles(ROOT / "examples" / "obstacles.json")
    margin = 0.15 + 0.05  # the CLI's default --half-width + --clearance
    plan = plan_route((0, 0, 0), (12, 1, 0), 0.8, obstacles=obstacles, margin=margin)
    path = build_path(plan.graph)
    sweeps = np.abs(path.sweep[path.is_arc])
    assert len(sweeps) >= 4 and sweeps.min() >= 1e-6, np.degrees(sweeps)
    # Still the same route: from the start pose to the goal pose, as long as planned.
    assert math.isclose(path.total_length, plan.length, rel_tol=1e-9)
    ends = path.evaluate(np.array([0.0, path.total_length]))
    np.testing.assert_allclose(ends.position, [[0, 0], [12, 1]], atol=1e-9)
    np.testing.assert_allclose(np.cos(ends.heading), [1, 1], atol=1e-9)
    # ... and still clear of every obstacle by the margin.
    s = np.linspace(0.0, path.total_length, 20001)
    p = path.evaluate(s).position
    gap = np.linalg.norm(p[:, None] - obstacles.centers[None], axis=-1) - obstacles.radii
    assert gap.min() >= margin - 1e-9
    for poly in obstacles.polygons:
        assert not points_in_polygon(p, poly).any()


def test_a_straight_dubins_route_is_one_line() -> None:
    plan = plan_route((0, 0, 0), (10, 0, 0), 1.0)
    path = build_path(plan.graph)
    assert path.labels == ("L2",) and math.isclose(path.total_length, 10.0)
