"""Shared fixtures and hypothesis strategies; the suite-wide hypothesis profiles."""

from __future__ import annotations

import math
from pathlib import Path as FilePath

import numpy as np
import pytest
from hypothesis import assume, settings
from hypothesis import strategies as st

from quadwalk.path import CCW, CW, PathGraph

# The suite is reproducible: every run draws the same examples (a property
# that fails, fails every time, on every machine). To hunt for new
# counterexamples run `python -m pytest --hypothesis-profile=explore`.
settings.register_profile("default", derandomize=True)
settings.register_profile("explore", derandomize=False, max_examples=2000)
settings.load_profile("default")

#: Tests by kind, from their module's name: ``pytest -m "not blender"`` runs
#: where the bpy wheel is missing, ``-m "not slow"`` skips the minutes-long ones.
#: CI runs everything (and fails, never skips, when a tool is missing).
KIND_OF_MODULE = {
    "test_blender_": "blender",
    "test_batch_ray": "ray",
    "test_readme_commands": "slow",
    "test_blender_rigs": "slow",
}


def pytest_collection_modifyitems(items: list[pytest.Item]) -> None:
    for item in items:
        name = item.path.stem
        for prefix, kind in KIND_OF_MODULE.items():
            if name.startswith(prefix):
                item.add_marker(getattr(pytest.mark, kind))


ROOT = FilePath(__file__).resolve().parents[1]
EXAMPLES = ROOT / "examples"
EXAMPLE_NAMES = ("fig2", "open", "figure8")

#: Clearance between neighbouring circles in generated valid graphs, metres:
#: both tangent kinds exist for every neighbouring pair.
MARGIN = 0.3


def expected_labels(n: int, closed: bool, start: bool, end: bool) -> list[str]:
    """Paper labels: arc on C_i is A(2i-1), tangent leaving C_i is L(2i)."""
    out = []
    for i in range(1, n + 1):
        has_arc = closed or (1 < i < n) or (i == 1 and start) or (i == n and end)
        if has_arc:
            out.append(f"A{2 * i - 1}")
        if closed or i < n:
            out.append(f"L{2 * i}")
    return out


@st.composite
def tangent_kinds(draw: st.DrawFn, n: int, closed: bool) -> list[str]:
    """Random tangent kinds; closed graphs get an even number of internals."""
    m = n if closed else n - 1
    kinds = draw(st.lists(st.sampled_from(["external", "internal"]), min_size=m, max_size=m))
    if closed and kinds.count("internal") % 2:
        j = draw(st.integers(0, m - 1))
        kinds[j] = "internal" if kinds[j] == "external" else "external"
    return kinds


@st.composite
def valid_graphs(
    draw: st.DrawFn,
    closed: bool | None = None,
    min_circles: int = 2,
    max_circles: int = 6,
) -> PathGraph:
    """Random valid path graphs, open or closed, possibly self-crossing.

    Centres are drawn anywhere in a unit square and then scaled up until every
    pair of neighbours is at least ``MARGIN`` apart (so internal and external
    tangents both exist): a constructive strategy, no rejection of layouts.
    """
    if closed is None:
        closed = draw(st.booleans())
    n = draw(st.integers(min_circles, max_circles))
    coord = st.floats(0.0, 1.0, allow_nan=False)
    pts = np.array(draw(st.lists(st.tuples(coord, coord), min_size=n, max_size=n)))
    radii = np.array(draw(st.lists(st.floats(0.3, 3.0), min_size=n, max_size=n)))
    m = n if closed else n - 1
    ia = np.arange(m)
    ib = (ia + 1) % n
    dist = np.linalg.norm(pts[ib] - pts[ia], axis=1)
    assume(dist.min() > 0.15)
    scale = np.max((radii[ia] + radii[ib] + MARGIN) / dist) * draw(st.floats(1.0, 2.0))
    offset = np.array(draw(st.tuples(st.floats(-20, 20), st.floats(-20, 20))))
    centers = pts * scale + offset
    kinds = draw(tangent_kinds(n, closed))
    first = draw(st.sampled_from([CW, CCW]))
    start = end = None
    if not closed:
        angle = st.none() | st.floats(-2 * math.pi, 2 * math.pi)
        start, end = draw(angle), draw(angle)
    return PathGraph.from_tangents(
        centers.tolist(),
        radii.tolist(),
        kinds,
        closed=closed,
        first_sense=first,
        start_angle=start,
        end_angle=end,
    )


@st.composite
def touching_graphs(draw: st.DrawFn) -> PathGraph:
    """Open graphs in which some neighbours touch: zero-length tangents.

    Each step of a random walk either touches the previous circle from
    outside (internal tangent, D = r_a + r_b), touches it from inside or
    around it (external tangent, D = |r_a - r_b|), or keeps clear of it.
    """
    n = draw(st.integers(2, 6))
    radii = [draw(st.floats(0.3, 3.0))]
    centers = [np.array(draw(st.tuples(st.floats(-5, 5), st.floats(-5, 5))))]
    kinds = []
    for _ in range(n - 1):
        how = draw(st.sampled_from(["touch_out", "touch_in", "clear_int", "clear_ext"]))
        r_a = radii[-1]
        r_b = draw(st.floats(0.3, 3.0))
        if how == "touch_in":
            assume(abs(r_a - r_b) > 0.05)
        theta = draw(st.floats(-math.pi, math.pi))
        direction = np.array([math.cos(theta), math.sin(theta)])
        if how == "touch_out":
            D, kind = r_a + r_b, "internal"
        elif how == "touch_in":
            D, kind = abs(r_a - r_b), "external"
        else:
            D = r_a + r_b + MARGIN + draw(st.floats(0.0, 5.0))
            kind = "internal" if how == "clear_int" else "external"
        centers.append(centers[-1] + D * direction)
        radii.append(r_b)
        kinds.append(kind)
    angle = st.none() | st.floats(-2 * math.pi, 2 * math.pi)
    return PathGraph.from_tangents(
        [c.tolist() for c in centers],
        radii,
        kinds,
        closed=False,
        first_sense=draw(st.sampled_from([CW, CCW])),
        start_angle=draw(angle),
        end_angle=draw(angle),
    )


#: Any JSON value, for fuzzing fields with the wrong type.
json_values = st.recursive(
    st.none()
    | st.booleans()
    | st.integers(-(10**400), 10**400)
    | st.floats(allow_nan=True, allow_infinity=True)
    | st.text(max_size=5)
    | st.sampled_from(["cw", "ccw", "external", "internal"]),
    lambda children: (
        st.lists(children, max_size=3) | st.dictionaries(st.text(max_size=5), children, max_size=3)
    ),
    max_leaves=6,
)
