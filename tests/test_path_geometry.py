"""Exact geometry of tangents, arcs and the evaluated path (issue 2)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from conftest import EXAMPLES, expected_labels
from quadwalk import InputError
from quadwalk.path import (
    CCW,
    CW,
    Path,
    PathGraph,
    build_path,
    directed_tangents,
    load_path_graph,
    perp,
)

TOL = 1e-9


def unit(h: np.ndarray) -> np.ndarray:
    h = np.asarray(h, float)
    return np.stack([np.cos(h), np.sin(h)], axis=-1)


def line_circles(graph: PathGraph, label: str) -> tuple[int, int]:
    """Indices of the circles a line L(2i) leaves and joins."""
    i = int(label[1:]) // 2 - 1
    return i, (i + 1) % len(graph.circles)


def travel_direction(graph: PathGraph, i: int, p: np.ndarray) -> np.ndarray:
    """Unit direction of travel along circle i (in its sense) at point p on it."""
    c = graph.circles[i]
    return c.sense * perp(np.asarray(p) - np.asarray(c.center)) / c.radius


def check_exact_geometry(graph: PathGraph, path: Path) -> None:
    """Every DESIGN §1 identity for the segments of one path."""
    assert len(path.labels) == len(path.start) == len(path.length)
    scale = max(1.0, float(np.abs(graph.centers).max() + graph.radii.max()))
    tol = TOL * scale
    for j, label in enumerate(path.labels):
        p0, p1 = path.start[j], path.end[j]
        u0, u1 = unit(path.heading0[j]), unit(path.heading1[j])
        assert path.length[j] >= 0.0
        if path.is_arc[j]:
            assert label[0] == "A"
            i = (int(label[1:]) - 1) // 2
            assert path.circle[j] == i
            c = graph.circles[i]
            np.testing.assert_allclose(path.center[j], c.center, atol=0)
            assert path.radius[j] == c.radius
            assert path.curvature[j] == pytest.approx(c.sense / c.radius, rel=1e-15)
            for p in (p0, p1):
                assert math.dist(p, c.center) == pytest.approx(c.radius, abs=tol)
            # Heading at either end is the circle's travel direction there.
            np.testing.assert_allclose(u0, travel_direction(graph, i, p0), atol=tol)
            np.testing.assert_allclose(u1, travel_direction(graph, i, p1), atol=tol)
            sweep = path.sweep[j]
            assert np.sign(sweep) in (0.0, c.sense)
            assert 0.0 <= abs(sweep) < 2 * math.pi
            assert path.length[j] == pytest.approx(c.radius * abs(sweep), rel=1e-12, abs=1e-15)
            # The sweep carries the start point to the end point about the centre.
            a0 = math.atan2(p0[1] - c.center[1], p0[0] - c.center[0]) + sweep
            q = np.asarray(c.center) + c.radius * unit(a0)
            np.testing.assert_allclose(q, p1, atol=tol)
        else:
            assert label[0] == "L"
            a, b = line_circles(graph, label)
            ca, cb = graph.circles[a], graph.circles[b]
            assert path.curvature[j] == 0.0
            assert path.heading0[j] == path.heading1[j]
            # Touches both circles at its end points ...
            assert math.dist(p0, ca.center) == pytest.approx(ca.radius, abs=tol)
            assert math.dist(p1, cb.center) == pytest.approx(cb.radius, abs=tol)
            # ... perpendicular to the radius there ...
            assert abs(np.dot(p0 - ca.center, u0)) <= tol
            assert abs(np.dot(p1 - cb.center, u0)) <= tol
            # ... in the travel direction of both circles (sense-aware) ...
            np.testing.assert_allclose(travel_direction(graph, a, p0), u0, atol=tol)
            np.testing.assert_allclose(travel_direction(graph, b, p1), u0, atol=tol)
            # ... and runs along its heading for its length.
            np.testing.assert_allclose(p0 + path.length[j] * u0, p1, atol=tol)
    assert path.total_length == pytest.approx(float(np.sum(path.length)), rel=1e-14)
    # Stored end points chain up, and headings agree mod 2 pi (exactly, unwrapped).
    np.testing.assert_allclose(path.end[:-1], path.start[1:], atol=tol)
    np.testing.assert_allclose(path.heading1[:-1], path.heading0[1:], atol=TOL)
    if path.closed:
        np.testing.assert_allclose(path.end[-1], path.start[0], atol=tol)
        assert path.turn_per_lap / (2 * math.pi) == pytest.approx(
            round(path.turn_per_lap / (2 * math.pi)), abs=1e-9
        )


def check_evaluate_at_joints(path: Path) -> None:
    """``evaluate`` at segment starts/ends gives the stored end points and headings."""
    L = path.total_length
    scale = max(1.0, float(np.abs(path.start).max()))
    at0 = path.evaluate(path.s0)
    at1 = path.evaluate(path.s1)
    np.testing.assert_allclose(at0.position, path.start, atol=TOL * scale)
    np.testing.assert_allclose(at1.position, path.end, atol=TOL * scale)
    nonzero = path.length > 0
    np.testing.assert_allclose(at0.heading[nonzero], path.heading0[nonzero], atol=TOL)
    np.testing.assert_array_equal(at0.segment[nonzero], np.flatnonzero(nonzero))
    np.testing.assert_array_equal(at0.curvature[nonzero], path.curvature[nonzero])
    # Midpoints: right segment, right curvature, heading between the ends.
    mid = path.evaluate(path.s0 + 0.5 * path.length)
    np.testing.assert_array_equal(mid.segment[nonzero], np.flatnonzero(nonzero))
    np.testing.assert_array_equal(mid.curvature[nonzero], path.curvature[nonzero])
    np.testing.assert_allclose(
        mid.heading[nonzero],
        (path.heading0 + 0.5 * path.curvature * path.length)[nonzero],
        atol=TOL,
    )
    end = path.evaluate(L)
    if path.closed:
        np.testing.assert_allclose(end.position, path.start[0], atol=TOL * scale)
        assert end.heading == pytest.approx(path.heading0[0] + path.turn_per_lap, abs=TOL)
    else:
        np.testing.assert_allclose(end.position, path.end[-1], atol=TOL * scale)
        assert end.heading == pytest.approx(path.heading1[-1], abs=TOL)


# --- known simple cases of the tangent formula ------------------------------


@pytest.mark.parametrize("r", [0.5, 1.0, 2.5])
@pytest.mark.parametrize("D", [6.0, 10.0, 123.4])
def test_external_tangent_of_equal_circles_side_by_side(r: float, D: float) -> None:
    # Two ccw circles on the x axis: travelling left-turning, the tangent from
    # the left circle to the right one is the line y = -r (below), travelling
    # +x; two cw circles use y = +r.
    for sense, y in ((CW, r), (CCW, -r)):
        p_a, p_b, u, ok = directed_tangents([0.0, 0.0], r, sense, [D, 0.0], r, sense)
        assert ok
        np.testing.assert_allclose(p_a, [0.0, y], atol=1e-12)
        np.testing.assert_allclose(p_b, [D, y], atol=1e-12)
        np.testing.assert_allclose(u, [1.0, 0.0], atol=1e-15)
        assert np.linalg.norm(p_b - p_a) == pytest.approx(D, rel=1e-15)


@pytest.mark.parametrize("r", [0.5, 1.0, 2.5])
@pytest.mark.parametrize("D", [6.0, 10.0, 123.4])
def test_internal_tangent_of_equal_circles(r: float, D: float) -> None:
    lam = math.sqrt(D * D - (2 * r) ** 2)
    for sa in (CW, CCW):
        p_a, p_b, u, ok = directed_tangents([1.0, -2.0], r, sa, [1.0 + D, -2.0], r, -sa)
        assert ok
        assert np.linalg.norm(p_b - p_a) == pytest.approx(lam, rel=1e-14)
        # The internal tangent crosses the line of centres at the midpoint.
        mid = 0.5 * (p_a + p_b)
        np.testing.assert_allclose(mid, [1.0 + D / 2, -2.0], atol=1e-12)
        # cw -> ccw leaves the top of C1 heading down-right; ccw -> cw the bottom.
        assert np.sign(u[1]) == sa
        assert u[0] == pytest.approx(lam / D, rel=1e-14)


def test_tangent_formula_unequal_radii() -> None:
    # r_a = 3, r_b = 1, D = 4: external tangent length sqrt(16 - 4) = sqrt(12);
    # internal exists iff D > 4: touching, length 0 at the point (3, 0).
    p_a, p_b, _, ok = directed_tangents([0, 0], 3.0, CW, [4, 0], 1.0, CW)
    assert ok
    assert np.linalg.norm(p_b - p_a) == pytest.approx(math.sqrt(12.0), rel=1e-14)
    p_a, p_b, u, ok = directed_tangents([0, 0], 3.0, CW, [4, 0], 1.0, CCW)
    assert ok
    np.testing.assert_allclose(p_a, [3.0, 0.0], atol=1e-12)
    np.testing.assert_allclose(p_b, [3.0, 0.0], atol=1e-12)
    np.testing.assert_allclose(u, [0.0, -1.0], atol=1e-12)  # cw on C1 at (3, 0) heads -y


def test_tangent_missing_is_reported_not_nan() -> None:
    # Overlapping circles: no internal tangent.
    *_, ok = directed_tangents([0, 0], 1.0, CW, [1.5, 0], 1.0, CCW)
    assert not ok
    # Nested circles: no external tangent.
    *_, ok = directed_tangents([0, 0], 3.0, CW, [0.5, 0], 1.0, CW)
    assert not ok
    # Same centre, same radius.
    *_, ok = directed_tangents([0, 0], 1.0, CW, [0, 0], 1.0, CW)
    assert not ok


def test_tangents_are_vectorised() -> None:
    c_a = np.zeros((3, 2))
    c_b = np.array([[5.0, 0.0], [0.0, 5.0], [-5.0, 0.0]])
    p_a, p_b, u, ok = directed_tangents(c_a, np.ones(3), -np.ones(3), c_b, np.ones(3), np.ones(3))
    assert p_a.shape == p_b.shape == u.shape == (3, 2) and ok.all()
    for k in range(3):
        q_a, q_b, v, _ = directed_tangents(c_a[k], 1.0, -1.0, c_b[k], 1.0, 1.0)
        np.testing.assert_allclose(p_a[k], q_a, atol=1e-15)
        np.testing.assert_allclose(p_b[k], q_b, atol=1e-15)
        np.testing.assert_allclose(u[k], v, atol=1e-15)


# --- two-circle paths with known answers -----------------------------------


def test_open_two_equal_circles_external_is_one_horizontal_line() -> None:
    g = PathGraph.from_tangents([[0, 0], [7, 0]], [1.5, 1.5], ["external"])
    p = build_path(g)
    assert p.labels == ("L2",)
    np.testing.assert_allclose(p.start[0], [0.0, 1.5], atol=1e-12)  # cw: over the top
    np.testing.assert_allclose(p.end[0], [7.0, 1.5], atol=1e-12)
    assert p.total_length == pytest.approx(7.0, rel=1e-15)
    assert p.heading0[0] == pytest.approx(0.0, abs=1e-15)
    check_exact_geometry(g, p)


def test_closed_stadium() -> None:
    # Two equal cw circles, external both ways: a stadium of length 2D + 2 pi r.
    r, D = 2.0, 10.0
    g = PathGraph.from_tangents([[0, 0], [D, 0]], [r, r], ["external"] * 2, closed=True)
    p = build_path(g)
    assert p.labels == ("A1", "L2", "A3", "L4")
    np.testing.assert_allclose(p.length, [math.pi * r, D, math.pi * r, D], rtol=1e-14)
    assert p.total_length == pytest.approx(2 * D + 2 * math.pi * r, rel=1e-14)
    np.testing.assert_allclose(p.sweep, [-math.pi, 0, -math.pi, 0], atol=1e-14)
    assert p.turn_per_lap == pytest.approx(-2 * math.pi, abs=1e-12)
    np.testing.assert_allclose(p.curvature, [-1 / r, 0, -1 / r, 0])
    check_exact_geometry(g, p)
    check_evaluate_at_joints(p)


def test_closed_figure_eight_of_equal_circles() -> None:
    r, D = 2.0, 6.0
    g = PathGraph.from_tangents([[-3, 0], [3, 0]], [r, r], ["internal"] * 2, closed=True)
    p = build_path(g)
    lam = math.sqrt(D * D - 4 * r * r)
    np.testing.assert_allclose(p.length[[1, 3]], [lam, lam], rtol=1e-14)
    # Each arc sweeps pi + 2 asin(2r / D) (the tangents cross at the origin).
    sweep = math.pi + 2 * math.asin(2 * r / D)
    np.testing.assert_allclose(p.sweep[[0, 2]], [-sweep, sweep], rtol=1e-13)
    assert p.turn_per_lap == pytest.approx(0.0, abs=1e-12)
    check_exact_geometry(g, p)
    check_evaluate_at_joints(p)


def test_open_start_and_end_angles_give_first_and_last_arcs() -> None:
    g = PathGraph.from_tangents(
        [[0, 0], [7, 0]], [1.0, 1.0], ["external"], start_angle=math.pi, end_angle=0.0
    )
    p = build_path(g)
    assert p.labels == ("A1", "L2", "A3")
    # cw from the west point over the top: a quarter turn to (0, 1).
    np.testing.assert_allclose(p.start[0], [-1.0, 0.0], atol=1e-15)
    assert p.sweep[0] == pytest.approx(-math.pi / 2, rel=1e-14)
    assert p.heading0[0] == pytest.approx(math.pi / 2, rel=1e-14)
    # From (7, 1) cw a quarter turn down to the east point.
    np.testing.assert_allclose(p.end[-1], [8.0, 0.0], atol=1e-15)
    assert p.sweep[2] == pytest.approx(-math.pi / 2, rel=1e-14)
    assert p.total_length == pytest.approx(7.0 + math.pi, rel=1e-14)
    check_exact_geometry(g, p)
    check_evaluate_at_joints(p)


def test_start_angle_at_the_exit_point_is_a_zero_length_arc() -> None:
    g = PathGraph.from_tangents([[0, 0], [7, 0]], [1.0, 1.0], ["external"], start_angle=math.pi / 2)
    p = build_path(g)
    assert p.labels == ("A1", "L2")
    assert p.length[0] == 0.0
    assert p.total_length == pytest.approx(7.0, rel=1e-15)
    at = p.evaluate([0.0, 3.5, 7.0])
    np.testing.assert_array_equal(at.segment, [1, 1, 1])
    np.testing.assert_allclose(at.position, [[0, 1], [3.5, 1], [7, 1]], atol=1e-14)


def test_senses_follow_tangent_kinds_with_clockwise_default() -> None:
    centers = [[0, 0], [6, 0], [12, 0], [18, 0]]
    g = PathGraph.from_tangents(centers, [1.0] * 4, ["internal", "external", "internal"])
    assert g.senses.tolist() == [CW, CCW, CCW, CW]
    assert g.tangents == ("internal", "external", "internal")
    g = PathGraph.from_tangents(centers, [1.0] * 4, ["internal"] * 3, first_sense=CCW)
    assert g.senses.tolist() == [CCW, CW, CCW, CW]


# --- curvature, headings, evaluation shapes --------------------------------


@pytest.mark.parametrize("name", ["fig2", "open", "figure8"])
def test_examples_exact_geometry(name: str) -> None:
    g = load_path_graph(EXAMPLES / f"{name}.json")
    p = build_path(g)
    check_exact_geometry(g, p)
    check_evaluate_at_joints(p)
    assert list(p.labels) == expected_labels(
        len(g.circles), g.closed, g.start_angle is not None, g.end_angle is not None
    )


def test_fig2_has_sixteen_segments_and_mixed_senses() -> None:
    g = load_path_graph(EXAMPLES / "fig2.json")
    p = build_path(g)
    assert len(g.circles) == 8 and g.closed
    assert p.labels[0] == "A1" and p.labels[-1] == "L16" and len(p) == 16
    assert g.circles[0].sense == CW
    assert set(g.senses.tolist()) == {CW, CCW}
    assert g.tangents.count("internal") % 2 == 0


@pytest.mark.parametrize("name", ["fig2", "open", "figure8"])
def test_curvature_and_heading_along_segments(name: str) -> None:
    p = build_path(load_path_graph(EXAMPLES / f"{name}.json"))
    frac = np.linspace(0.05, 0.95, 19)
    for j in range(len(p)):
        s = p.s0[j] + frac * p.length[j]
        at = p.evaluate(s)
        assert (at.segment == j).all()
        expect_k = p.curvature[j]
        assert (at.curvature == expect_k).all()
        if p.is_arc[j]:
            assert expect_k == pytest.approx(np.sign(p.sweep[j]) / p.radius[j], rel=1e-15)
            # Positions on the circle, headings tangent to it.
            rad = at.position - p.center[j]
            np.testing.assert_allclose(np.linalg.norm(rad, axis=1), p.radius[j], rtol=1e-12)
            np.testing.assert_allclose(
                np.sign(expect_k) * perp(rad) / p.radius[j], unit(at.heading), atol=1e-12
            )
        else:
            assert expect_k == 0.0
            np.testing.assert_allclose(at.heading, p.heading0[j], atol=0)
            np.testing.assert_allclose(
                at.position, p.start[j] + (s - p.s0[j])[:, None] * unit(p.heading0[j]), atol=1e-12
            )
        np.testing.assert_allclose(at.heading, p.heading0[j] + expect_k * (s - p.s0[j]), atol=1e-12)


def test_evaluate_keeps_query_shape() -> None:
    p = build_path(load_path_graph(EXAMPLES / "fig2.json"))
    s = np.linspace(0, p.total_length, 24).reshape(2, 3, 4)
    at = p.evaluate(s)
    assert at.position.shape == (2, 3, 4, 2)
    assert at.heading.shape == at.curvature.shape == at.segment.shape == (2, 3, 4)
    flat = p.evaluate(s.ravel())
    np.testing.assert_array_equal(at.position.reshape(-1, 2), flat.position)


@pytest.mark.parametrize("name", ["fig2", "open"])
def test_evaluate_scalar_matches_array(name: str) -> None:
    p = build_path(load_path_graph(EXAMPLES / f"{name}.json"))
    for s in (0.0, 0.37 * p.total_length, 0.8 * p.total_length, p.total_length):
        one = p.evaluate(s)
        arr = p.evaluate([s])
        assert one.position.shape == (2,)
        np.testing.assert_allclose(one.position, arr.position[0], atol=1e-15)
        assert float(one.heading) == pytest.approx(float(arr.heading[0]), abs=1e-15)
        assert int(one.segment) == int(arr.segment[0])


def test_open_path_clamps_s() -> None:
    p = build_path(load_path_graph(EXAMPLES / "open.json"))
    at = p.evaluate([-5.0, 0.0, p.total_length, p.total_length + 5.0])
    np.testing.assert_allclose(at.position[0], at.position[1], atol=0)
    np.testing.assert_allclose(at.position[2], at.position[3], atol=0)
    np.testing.assert_allclose(at.position[0], p.start[0], atol=1e-12)
    np.testing.assert_allclose(at.position[3], p.end[-1], atol=1e-12)


def test_closed_path_wraps_laps() -> None:
    p = build_path(load_path_graph(EXAMPLES / "fig2.json"))
    L = p.total_length
    s = np.linspace(0.0, L, 101)[:-1]
    base = p.evaluate(s)
    for lap in (-2, -1, 1, 3):
        at = p.evaluate(s + lap * L)
        np.testing.assert_allclose(at.position, base.position, atol=1e-9)
        np.testing.assert_allclose(at.heading, base.heading + lap * p.turn_per_lap, atol=1e-9)
        np.testing.assert_array_equal(at.segment, base.segment)
    # Fig. 2 is a clockwise loop: one lap turns by -2 pi.
    assert p.turn_per_lap == pytest.approx(-2 * math.pi, abs=1e-9)


def test_nearest_on_examples() -> None:
    p = build_path(load_path_graph(EXAMPLES / "open.json"))
    s = np.linspace(0.0, p.total_length, 501)
    q = p.evaluate(s).position
    s_near, dist = p.nearest(q)
    assert s_near.shape == dist.shape == s.shape
    assert dist.max() <= 1e-9
    np.testing.assert_allclose(s_near, s, atol=1e-9)  # open.json does not self-approach
    # Points off the path: offset along the normal of a line by 0.3 m.
    j = 1
    mid = p.s0[j] + 0.5 * p.length[j]
    at = p.evaluate(mid)
    off = at.position + 0.3 * np.array([-math.sin(at.heading), math.cos(at.heading)])
    s1, d1 = p.nearest(off)
    assert float(d1) == pytest.approx(0.3, abs=1e-12)
    assert float(s1) == pytest.approx(mid, abs=1e-12)


def test_nearest_off_arc_point() -> None:
    g = PathGraph.from_tangents([[0, 0], [10, 0]], [2.0, 2.0], ["external"] * 2, closed=True)
    p = build_path(g)
    # The centre of C1 plus a point 5 m west: nearest is the west point of A1.
    s, d = p.nearest([[-5.0, 0.0]])
    assert d[0] == pytest.approx(3.0, abs=1e-12)
    np.testing.assert_allclose(p.evaluate(s).position[0], [-2.0, 0.0], atol=1e-12)
    # A point at the middle of the stadium, between the lines y = +-2.
    s, d = p.nearest([[5.0, 0.5]])
    assert d[0] == pytest.approx(1.5, abs=1e-12)
    np.testing.assert_allclose(p.evaluate(s).position[0], [5.0, 2.0], atol=1e-12)


# --- zero-length segments ---------------------------------------------------


def test_touching_circles_internal_tangent_is_zero_length() -> None:
    # D = r_a + r_b exactly: the internal tangent is the touching point.
    g = PathGraph.from_tangents(
        [[0, 0], [3, 0], [3, 8]],
        [1.0, 2.0, 1.0],
        ["internal", "external"],
        start_angle=math.pi,
        end_angle=0.0,
    )
    p = build_path(g)
    assert p.labels == ("A1", "L2", "A3", "L4", "A5")
    assert p.length[1] == 0.0
    np.testing.assert_allclose(p.start[1], [1.0, 0.0], atol=1e-15)
    np.testing.assert_allclose(p.end[1], [1.0, 0.0], atol=1e-15)
    for arr in (p.start, p.end, p.heading0, p.length):
        assert np.isfinite(arr).all()
    check_exact_geometry(g, p)
    check_evaluate_at_joints(p)
    # Heading through the touching point: cw on C1 at (1, 0) heads -y, and
    # ccw on C2 at its west point heads -y too.
    at = p.evaluate(p.s0[1])
    assert math.cos(at.heading) == pytest.approx(0.0, abs=1e-12)
    assert math.sin(at.heading) == pytest.approx(-1.0, abs=1e-12)


def test_internally_touching_circles_external_tangent_is_zero_length() -> None:
    g = PathGraph.from_tangents(
        [[0, 0], [1, 0], [10, 0]], [3.0, 2.0, 1.0], ["external", "external"], start_angle=0.5
    )
    p = build_path(g)
    assert p.labels == ("A1", "L2", "A3", "L4")
    assert p.length[1] == 0.0
    np.testing.assert_allclose(p.start[1], [3.0, 0.0], atol=1e-12)
    check_exact_geometry(g, p)
    check_evaluate_at_joints(p)


def test_touching_figure_eight_is_finite() -> None:
    # Two touching circles joined both ways by internal tangents: both lines
    # and both arcs have zero length (entry = exit, sweeps live in [0, 2 pi)).
    g = PathGraph.from_tangents([[0, 0], [2, 0]], [1.0, 1.0], ["internal"] * 2, closed=True)
    p = build_path(g)
    assert np.isfinite(p.length).all() and np.isfinite(p.heading0).all()
    np.testing.assert_allclose(p.start, [[1.0, 0.0]] * 4, atol=1e-12)
    at = p.evaluate([0.0, 1.0, -3.0])
    assert np.isfinite(at.position).all() and np.isfinite(at.heading).all()


def test_missing_tangent_messages() -> None:
    g = PathGraph.from_tangents([[0, 0], [1.5, 0]], [1.0, 1.0], ["internal"])
    with pytest.raises(InputError, match=r"^C1 and C2 overlap: no internal tangent between them"):
        build_path(g)
    g = PathGraph.from_tangents([[0, 0], [8, 0], [8.5, 0]], [1.0, 3.0, 1.0], ["internal"] * 2)
    with pytest.raises(InputError, match=r"^C2 and C3 overlap: no internal tangent between them"):
        build_path(g)
    g = PathGraph.from_tangents(
        [[0, 0], [8, 0], [8.5, 0]], [1.0, 3.0, 1.0], ["internal", "external"]
    )
    with pytest.raises(InputError, match=r"^C3 lies inside C2: no external tangent between them$"):
        build_path(g)
    g = PathGraph.from_tangents([[0, 0], [0, 0]], [1.0, 1.0], ["external"])
    with pytest.raises(InputError, match="C1 and C2 coincide"):
        build_path(g)


@pytest.mark.parametrize("delta", [-1e-12, 0.0, 1e-12])
@pytest.mark.parametrize("sense", [CW, CCW])
def test_start_and_end_within_rounding_of_tangent_points_are_not_full_loops(
    delta: float, sense: int
) -> None:
    # Entry and exit a hair apart on either side: a zero-length arc, never a
    # full turn of 2 pi r (sweeps live in [0, 2 pi)).
    centers, radii = [[0, 0], [7, 0]], [1.0, 1.0]
    base = build_path(PathGraph.from_tangents(centers, radii, ["external"], first_sense=sense))
    a0 = math.atan2(base.start[0][1], base.start[0][0])
    a1 = math.atan2(base.end[-1][1], base.end[-1][0] - 7.0)
    g = PathGraph.from_tangents(
        centers,
        radii,
        ["external"],
        first_sense=sense,
        start_angle=a0 + delta,
        end_angle=a1 + delta,
    )
    p = build_path(g)
    assert p.labels == ("A1", "L2", "A3")
    assert p.length[0] <= 1e-9 and p.length[2] <= 1e-9
    assert p.total_length == pytest.approx(7.0, abs=1e-9)
    check_exact_geometry(g, p)
