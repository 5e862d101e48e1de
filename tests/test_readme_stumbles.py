"""The first hour's stumbles (issue 13), each pinned by a test that fails without its fix."""

from __future__ import annotations

import math
from pathlib import Path as FilePath

import numpy as np
import pytest

from quadwalk.animate import walk
from quadwalk.animation import Animation
from quadwalk.body.skeleton import LEGS
from quadwalk.path import build_path, load_path_graph
from quadwalk.render import plots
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


@pytest.fixture(scope="module")
def fig2_lap() -> Animation:
    return walk(load_path_graph(ROOT / "examples" / "fig2.json"), fps=30.0, laps=1.0)


def test_stride_plot_has_every_legs_bar_on_every_segment(fig2_lap: Animation) -> None:
    """Stumble 10: A3 (0.29 m, shorter than a stride) had no RF/RH bars."""
    ax = plots.plot_stride(fig2_lap)
    bars = {c.get_label(): c for c in ax.containers}
    assert sorted(bars) == sorted(LEGS)
    M = len(fig2_lap.segment_labels)
    bottom = ax.get_ylim()[0]
    for leg in LEGS:
        heights = np.array([r.get_height() for r in bars[leg]])
        assert len(heights) == M and np.all(np.isfinite(heights)), (leg, heights)
        assert np.all(heights > bottom), (leg, heights)  # above the axis: visible
    # A3 is counter-clockwise: the left legs are inside and step shorter there.
    a3 = fig2_lap.segment_labels.index("A3")
    h = {leg: bars[leg][a3].get_height() for leg in LEGS}
    assert max(h["LF"], h["LH"]) < min(h["RF"], h["RH"])


def test_footprints_legend_shows_the_lines_as_drawn(fig2_lap: Animation) -> None:
    """Stumble 10: the legend's body centre was dotted while the plot showed it
    solid (the path line drawn over it)."""
    ax = plots.plot_footprints(fig2_lap)
    root = fig2_lap.root_position[:: max(1, fig2_lap.n_frames // 300), :2]
    on_root = []  # the lines drawn along the body centre's track
    for line in ax.get_lines():
        xy = np.asarray(line.get_xydata(), float)
        d = np.linalg.norm(root[:, None] - xy[None], axis=-1).min(axis=1)
        if np.percentile(d, 90) < 0.02:
            on_root.append(line)
    assert on_root
    top = max(on_root, key=lambda ln: ln.get_zorder())  # the one a reader sees
    leg = ax.get_legend()
    legend = {t.get_text(): h for t, h in zip(leg.get_texts(), leg.legend_handles, strict=True)}
    assert top.get_label() in legend, top.get_label()
    shown = legend[top.get_label()]
    assert shown.get_linestyle() == top.get_linestyle()
    assert shown.get_color() == top.get_color()
