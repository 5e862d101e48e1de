"""Properties of the path over random valid and invalid graphs (hypothesis)."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from conftest import expected_labels, json_values, touching_graphs, valid_graphs
from quadwalk import InputError
from quadwalk.path import (
    Circle,
    Path,
    PathGraph,
    build_path,
    parse_path_graph,
    path_graph_from_dict,
    path_graph_to_dict,
)
from test_path_geometry import check_evaluate_at_joints, check_exact_geometry

FAST = settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
JOINT_TOL = 1e-9


def joint_limits(path: Path) -> tuple[np.ndarray, ...]:
    """Position and heading just before and at every interior joint."""
    j = np.flatnonzero(path.length[:-1] > 0)  # joints after segments of positive length
    s = path.s1[j]
    eps = 1e-11 * max(1.0, path.total_length)
    left = path.evaluate(s - np.minimum(eps, 0.5 * path.length[j]))
    right = path.evaluate(s)
    return left, right, np.minimum(eps, 0.5 * path.length[j])


def check_continuity(path: Path) -> None:
    left, right, gap = joint_limits(path)
    # 1-Lipschitz from the left limit; curvature at most 1/0.3 for the heading.
    dp = np.linalg.norm(left.position - right.position, axis=-1)
    assert (dp <= gap + JOINT_TOL).all(), dp.max()
    dh = np.abs(left.heading - right.heading)
    assert (dh <= gap / 0.3 + JOINT_TOL).all(), dh.max()
    # The exact stored joints too: end of one is the start of the next.
    np.testing.assert_allclose(path.end[:-1], path.start[1:], atol=JOINT_TOL * 100)
    np.testing.assert_allclose(path.heading1[:-1], path.heading0[1:], atol=JOINT_TOL)


def check_lipschitz(path: Path, s: np.ndarray) -> None:
    s = np.sort(s)
    p = path.evaluate(s).position
    step = np.linalg.norm(np.diff(p, axis=0), axis=-1)
    assert (step <= np.diff(s) + 1e-12).all(), (step - np.diff(s)).max()


def dense_s(path: Path, extra_laps: bool) -> np.ndarray:
    L = path.total_length
    s = np.concatenate([np.linspace(0.0, L, 3001), path.s0, path.s1])
    if extra_laps:
        s = np.concatenate([s, np.linspace(-L, 2 * L, 3001)])
    return s


# --- valid graphs -----------------------------------------------------------


@FAST
@given(valid_graphs())
def test_random_graphs_exact_geometry(graph: PathGraph) -> None:
    path = build_path(graph)
    check_exact_geometry(graph, path)
    check_evaluate_at_joints(path)


@FAST
@given(valid_graphs())
def test_labels_in_paper_order(graph: PathGraph) -> None:
    path = build_path(graph)
    n = len(graph.circles)
    assert list(path.labels) == expected_labels(
        n, graph.closed, graph.start_angle is not None, graph.end_angle is not None
    )
    # Alternation and kind agree with the label letter.
    assert [lab[0] == "A" for lab in path.labels] == path.is_arc.tolist()
    numbers = [int(lab[1:]) for lab in path.labels]
    assert numbers == sorted(numbers) and len(set(numbers)) == len(numbers)


@FAST
@given(valid_graphs())
def test_continuity_at_every_joint(graph: PathGraph) -> None:
    path = build_path(graph)
    assert (path.length >= 0).all()
    assert np.isfinite(path.length).all()
    check_continuity(path)


@FAST
@given(valid_graphs(), st.lists(st.floats(0.0, 1.0), min_size=1, max_size=50))
def test_position_is_one_lipschitz_in_s(graph: PathGraph, fractions: list[float]) -> None:
    path = build_path(graph)
    L = path.total_length
    s = np.concatenate([dense_s(path, graph.closed), L * np.asarray(fractions)])
    check_lipschitz(path, s)
    # Arc length is arc length: fine chords add up to the total length.
    fine = np.linspace(0.0, L, 20001)
    if graph.closed:
        fine[-1] = np.nextafter(L, 0.0)
    chord = np.linalg.norm(np.diff(path.evaluate(fine).position, axis=0), axis=-1).sum()
    assert chord <= L + 1e-9
    assert chord >= L * (1 - 1e-6) - 1e-9


@FAST
@given(valid_graphs())
def test_heading_derivative_is_curvature(graph: PathGraph) -> None:
    path = build_path(graph)
    h = 1e-5
    long = path.length > 4 * h
    frac = np.array([0.25, 0.5, 0.75])
    s = (path.s0[long, None] + frac * path.length[long, None]).ravel()
    dh = (path.evaluate(s + h).heading - path.evaluate(s - h).heading) / (2 * h)
    k = path.evaluate(s).curvature
    np.testing.assert_allclose(dh, k, atol=1e-6)
    # Position derivative is the unit heading vector.
    dp = (path.evaluate(s + h).position - path.evaluate(s - h).position) / (2 * h)
    heading = path.evaluate(s).heading
    np.testing.assert_allclose(dp, np.stack([np.cos(heading), np.sin(heading)], -1), atol=1e-6)


@FAST
@given(valid_graphs(), st.lists(st.floats(0.0, 1.0), min_size=1, max_size=40))
def test_nearest_inverts_evaluate(graph: PathGraph, fractions: list[float]) -> None:
    path = build_path(graph)
    L = path.total_length
    s = L * np.asarray(fractions)
    q = path.evaluate(s).position
    s_near, dist = path.nearest(q)
    assert (dist <= 1e-9).all(), dist.max()
    assert ((s_near >= 0) & (s_near <= L)).all()
    # Whatever s it returns is a point of the path at that spot ...
    np.testing.assert_allclose(path.evaluate(s_near).position, q, atol=1e-9)
    # ... and where the path does not come back near q, it is the original s.
    other = np.linspace(0.0, L, 4001)
    pts = path.evaluate(other).position
    for k in range(len(s)):
        ds = np.abs(other - s[k])
        if graph.closed:
            ds = np.minimum(ds, L - ds)
        far = ds > 0.05
        if not far.any() or np.linalg.norm(pts[far] - q[k], axis=1).min() > 0.05:
            gap = abs(s_near[k] - s[k])
            if graph.closed:
                gap = min(gap, L - gap)
            assert gap <= 1e-9, (s[k], s_near[k])


@FAST
@given(valid_graphs(closed=True), st.integers(-3, 3))
def test_closed_paths_wrap_and_heading_grows_per_lap(graph: PathGraph, lap: int) -> None:
    path = build_path(graph)
    L = path.total_length
    turns = path.turn_per_lap / (2 * math.pi)
    assert abs(turns - round(turns)) <= 1e-9
    s = np.linspace(0.0, L, 257)[:-1]
    base = path.evaluate(s)
    at = path.evaluate(s + lap * L)
    scale = max(1.0, float(np.abs(base.position).max()))
    np.testing.assert_allclose(at.position, base.position, atol=1e-9 * scale * (1 + abs(lap)))
    np.testing.assert_allclose(
        at.heading, base.heading + lap * path.turn_per_lap, atol=1e-9 * (1 + abs(lap))
    )
    # Continuous across the lap boundary: just before L and at L.
    eps = 1e-10 * L
    gap = path.evaluate(np.array([L - eps, L]))
    assert abs(gap.heading[1] - gap.heading[0]) <= eps / 0.3 + 1e-9
    assert np.linalg.norm(gap.position[1] - gap.position[0]) <= eps + 1e-9
    assert gap.heading[1] == np.float64(path.heading0[0] + path.turn_per_lap)


@FAST
@given(valid_graphs())
def test_json_round_trip_keeps_the_path(graph: PathGraph) -> None:
    doc = json.dumps(path_graph_to_dict(graph))
    again = parse_path_graph(doc)
    assert again.senses.tolist() == graph.senses.tolist()
    assert again.closed == graph.closed
    p, q = build_path(graph), build_path(again)
    assert p.labels == q.labels
    np.testing.assert_allclose(q.length, p.length, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(q.start, p.start, atol=1e-9)


# --- zero-length segments ----------------------------------------------------


@FAST
@given(touching_graphs())
def test_touching_circles_give_finite_continuous_paths(graph: PathGraph) -> None:
    path = build_path(graph)
    for arr in (path.start, path.end, path.heading0, path.length, path.curvature):
        assert np.isfinite(arr).all()
    check_exact_geometry(graph, path)
    check_continuity(path)
    L = path.total_length
    check_lipschitz(path, np.concatenate([np.linspace(0.0, L, 2001), path.s0]))
    at = path.evaluate(np.linspace(-1.0, L + 1.0, 501))
    assert np.isfinite(at.position).all() and np.isfinite(at.heading).all()
    assert np.isfinite(path.nearest(at.position)[0]).all()


@FAST
@given(valid_graphs(closed=False), st.booleans())
def test_start_or_end_at_a_tangent_point_gives_zero_length_arc(
    graph: PathGraph, at_start: bool
) -> None:
    base = build_path(PathGraph(graph.circles, False))
    n = len(graph.circles)
    if at_start:
        p, c, i = base.start[0], graph.circles[0].center, 0
    else:
        p, c, i = base.end[-1], graph.circles[-1].center, n - 1
    angle = math.atan2(p[1] - c[1], p[0] - c[0])
    kw = {"start_angle": angle} if at_start else {"end_angle": angle}
    path = build_path(PathGraph(graph.circles, False, **kw))
    j = 0 if at_start else len(path) - 1
    assert path.labels[j] == f"A{2 * i + 1}"
    assert path.length[j] <= 1e-9
    assert path.total_length == np.float64(base.total_length) or math.isclose(
        path.total_length, base.total_length, abs_tol=1e-9
    )
    check_continuity(path)


# --- invalid graphs: always InputError -------------------------------------


def circle_doc(x: float, y: float, r: float) -> dict:
    return {"center": [x, y], "radius": r}


@st.composite
def invalid_docs(draw: st.DrawFn) -> dict:
    """A JSON document with exactly one kind of mistake in it."""
    n = draw(st.integers(2, 5))
    closed = draw(st.booleans())
    circles = [circle_doc(10.0 * i, draw(st.floats(-1, 1)), 1.0) for i in range(n)]
    m = n if closed else n - 1
    tangents = ["external"] * m
    doc = {"circles": circles, "tangents": tangents, "closed": closed}
    i = draw(st.integers(0, n - 1))
    how = draw(
        st.sampled_from(
            [
                "overlap_internal",
                "nested_external",
                "coincide",
                "radius",
                "nonfinite",
                "few_circles",
                "tangent_count",
                "odd_internal",
                "contradiction",
                "first_sense",
                "tangent_kind",
                "field_type",
                "unknown_field",
                "missing_field",
            ]
        )
    )
    j = (i + 1) % n if (closed or i < n - 1) else i - 1
    a, b = min(i, j), max(i, j)
    if closed and {a, b} == {0, n - 1}:
        a, b = n - 1, 0
    if how == "overlap_internal":
        # D in (|r_a - r_b|, r_a + r_b): no internal tangent.
        D = draw(st.floats(0.05, 1.95))
        circles[b]["center"] = [circles[a]["center"][0] + D, circles[a]["center"][1]]
        tangents[a] = "internal"
        if closed:
            tangents[(a + 1) % m] = (
                "internal" if tangents[(a + 1) % m] == "external" else "external"
            )
    elif how == "nested_external":
        circles[b]["radius"] = 3.0
        D = draw(st.floats(0.0, 1.9))
        circles[b]["center"] = [circles[a]["center"][0] + D, circles[a]["center"][1]]
        if D == 0.0:
            circles[b]["center"][1] += 1e-3
    elif how == "coincide":
        circles[b]["center"] = list(circles[a]["center"])
    elif how == "radius":
        circles[i]["radius"] = draw(st.floats(-1e6, 0.0) | st.just(0) | st.just(-1))
    elif how == "nonfinite":
        bad = draw(st.sampled_from([math.nan, math.inf, -math.inf]))
        where = draw(st.sampled_from(["x", "y", "r", "start", "end"]))
        if where == "x":
            circles[i]["center"][0] = bad
        elif where == "y":
            circles[i]["center"][1] = bad
        elif where == "r":
            circles[i]["radius"] = bad
        else:
            doc["closed"] = False
            doc["tangents"] = tangents[: n - 1]
            doc[f"{where}_angle"] = bad
    elif how == "few_circles":
        doc["circles"] = circles[: draw(st.integers(0, 1))]
        doc["tangents"] = []
    elif how == "tangent_count":
        k = draw(st.integers(0, 7).filter(lambda k: k != m))
        doc["tangents"] = ["external"] * k
    elif how == "odd_internal":
        doc["closed"] = True
        doc["tangents"] = ["external"] * n
        doc["tangents"][i] = "internal"
    elif how == "contradiction":
        sense = "cw" if draw(st.booleans()) else "ccw"
        other = "ccw" if sense == "cw" else "cw"
        doc["first_sense"] = sense
        circles[i]["sense"] = other  # every tangent is external: all share C1's sense
    elif how == "first_sense":
        doc["first_sense"] = draw(json_values.filter(lambda v: v not in ("cw", "ccw")))
    elif how == "tangent_kind":
        tangents[draw(st.integers(0, max(0, m - 1)))] = draw(
            json_values.filter(lambda v: v not in ("external", "internal"))
        )
    elif how == "field_type":
        field = draw(
            st.sampled_from(["circles", "tangents", "closed", "center", "radius", "sense"])
        )
        value = draw(json_values)
        if field in ("circles", "tangents", "closed"):
            assume(not isinstance(value, list) or field == "closed")
            assume(not isinstance(value, bool) or field != "closed")
            doc[field] = value
        elif field == "center":
            assume(not (isinstance(value, list) and len(value) == 2))
            circles[i]["center"] = value
        elif field == "radius":
            assume(isinstance(value, str | list | dict | bool | type(None)))
            circles[i]["radius"] = value
        else:
            assume(value not in ("cw", "ccw"))
            circles[i]["sense"] = value
    elif how == "unknown_field":
        if draw(st.booleans()):
            doc["colour"] = draw(json_values)
        else:
            circles[i]["colour"] = draw(json_values)
    elif how == "missing_field":
        key = draw(st.sampled_from(["circles", "center", "radius"]))
        if key == "circles":
            del doc["circles"]
        else:
            del circles[i][key]
    return doc


@settings(max_examples=300, deadline=None)
@given(invalid_docs())
def test_invalid_documents_always_raise_input_error(doc: dict) -> None:
    text = json.dumps(doc)  # NaN/Infinity become the literals Python's parser reads
    try:
        build_path(parse_path_graph(text))
    except InputError as e:
        msg = str(e)
        assert msg and "\n" not in msg and "Traceback" not in msg
    else:
        raise AssertionError(f"accepted {text}")


@settings(max_examples=200, deadline=None)
@given(json_values, st.sampled_from(["top", "circle", "center", "sense", "first", "tangent"]))
def test_garbage_anywhere_is_input_error_or_valid(value: object, where: str) -> None:
    # Any JSON value in any field: either a valid graph or an InputError,
    # never any other exception.
    doc = {
        "circles": [circle_doc(0.0, 0.0, 1.0), circle_doc(6.0, 0.0, 1.5)],
        "tangents": ["internal"],
    }
    if where == "top":
        doc = value
    elif where == "circle":
        doc["circles"][1] = value
    elif where == "center":
        doc["circles"][0]["center"] = value
    elif where == "sense":
        doc["circles"][0]["sense"] = value
    elif where == "first":
        doc["first_sense"] = value
    else:
        doc["tangents"] = [value]
    try:
        path = build_path(path_graph_from_dict(doc))
    except InputError:
        return
    assert np.isfinite(path.length).all()


@settings(max_examples=150, deadline=None)
@given(
    st.lists(
        st.tuples(
            st.floats(allow_nan=True, allow_infinity=True),
            st.floats(allow_nan=True, allow_infinity=True),
            st.floats(allow_nan=True, allow_infinity=True),
        ),
        min_size=0,
        max_size=4,
    ),
    st.lists(st.sampled_from(["external", "internal", "other"]), max_size=5),
    st.booleans(),
)
def test_random_numbers_are_input_error_or_a_finite_path(
    rows: list[tuple[float, float, float]], tangents: list[str], closed: bool
) -> None:
    # Anything at all through the library API: radii <= 0, NaN, huge values,
    # overlapping or nested circles, wrong counts, odd internal counts.
    try:
        graph = PathGraph.from_tangents(
            [(x, y) for x, y, _ in rows], [r for *_, r in rows], tangents, closed=closed
        )
        path = build_path(graph)
    except InputError:
        return
    for arr in (path.start, path.end, path.length, path.heading0):
        assert np.isfinite(arr).all()


@settings(max_examples=100, deadline=None)
@given(
    st.lists(
        st.tuples(st.floats(-1e9, 1e9), st.floats(-1e9, 1e9), st.floats(1e-6, 1e9)),
        min_size=2,
        max_size=4,
    ),
    st.data(),
)
def test_random_layouts_valid_or_named_missing_tangent(
    rows: list[tuple[float, float, float]], data: st.DataObject
) -> None:
    n = len(rows)
    closed = data.draw(st.booleans())
    from conftest import tangent_kinds

    kinds = data.draw(tangent_kinds(n, closed))
    graph = PathGraph.from_tangents(
        [(x, y) for x, y, _ in rows], [r for *_, r in rows], kinds, closed=closed
    )
    try:
        path = build_path(graph)
    except InputError as e:
        assert " no " in str(e) and "C" in str(e)
        return
    assert np.isfinite(path.length).all() and (path.length >= 0).all()


def test_contradictory_circle_senses_in_api() -> None:
    # Circle senses are the source of truth in the API; an invalid one is refused.
    for bad in (0, 2, -2):
        try:
            PathGraph((Circle((0, 0), 1.0, bad), Circle((5, 0), 1.0)))
        except InputError as e:
            assert "C1: sense" in str(e)
        else:
            raise AssertionError(bad)


@pytest.mark.parametrize(
    "rows, tangents, closed",
    [
        # Squares overflow: the closing loop used to die in round(nan).
        ([(0, 0, 1), (1e160, 0, 1), (0, 1e160, 1)], ["external"] * 3, True),
        # Nested circles whose radius squared overflows were taken as touching.
        ([(0, 0, 1), (5, 0, 1e300)], ["external"], False),
        # 1/r overflows to an infinite curvature.
        ([(0, 0, 1e-320), (5, 0, 1)], ["external"] * 2, True),
        ([], [], True),
        ([(0, 0, 1)], [], False),
    ],
)
def test_out_of_range_numbers_are_input_errors(
    rows: list[tuple[float, float, float]], tangents: list[str], closed: bool
) -> None:
    with pytest.raises(InputError) as e:
        graph = PathGraph.from_tangents(
            [(x, y) for x, y, _ in rows], [r for *_, r in rows], tangents, closed=closed
        )
        build_path(graph)
    assert str(e.value).startswith(("C1", "C2", "a path graph needs at least two circles"))
