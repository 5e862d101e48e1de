"""Pose-to-pose routes: the vectorised Dubins solver against OMPL, and its
path graphs (G1, ending exactly at the goal, same length)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from quadwalk.errors import InputError
from quadwalk.path import build_path
from quadwalk.route import WORDS, dubins_path_graph, dubins_words, shortest_dubins


def random_pairs(n: int, seed: int, spread: float = 6.0) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    a = np.c_[rng.uniform(-spread, spread, (n, 2)), rng.uniform(-math.pi, math.pi, n)]
    b = np.c_[rng.uniform(-spread, spread, (n, 2)), rng.uniform(-math.pi, math.pi, n)]
    return a, b


def ompl_lengths(a: np.ndarray, b: np.ndarray, radius: float) -> np.ndarray:
    from ompl import base as ob  # the reference implementation (pytest -m 'not ompl' without it)

    space = ob.DubinsStateSpace(radius)
    s0, s1 = space.allocState(), space.allocState()
    out = np.empty(len(a))
    for i, (p, q) in enumerate(zip(a, b, strict=True)):
        s0.setX(p[0]), s0.setY(p[1]), s0.setYaw(p[2])
        s1.setX(q[0]), s1.setY(q[1]), s1.setYaw(q[2])
        out[i] = space.distance(s0, s1)
    return out


@pytest.mark.ompl
@pytest.mark.parametrize(
    ("radius", "spread", "seed"), [(1.0, 6.0, 0), (0.4, 2.0, 1), (2.5, 3.0, 2)]
)
def test_lengths_match_ompl(radius: float, spread: float, seed: int) -> None:
    a, b = random_pairs(3000, seed, spread)
    sol = shortest_dubins(a, b, radius)
    ref = ompl_lengths(a, b, radius)
    np.testing.assert_allclose(sol.length, ref, rtol=0, atol=1e-9)
    # Close pairs exercise the arc-arc-arc words too.
    assert np.isin([4, 5], sol.word).all()


def test_segments_add_up_and_every_word_reaches_the_goal() -> None:
    a, b = random_pairs(500, 3, 3.0)
    seg = dubins_words(a, b, 1.0)
    assert seg.shape == (500, 6, 3)
    sol = shortest_dubins(a, b, 1.0)
    np.testing.assert_allclose(sol.segments.sum(axis=-1), sol.length, atol=1e-12)
    total = np.nansum(seg, axis=-1)
    exists = ~np.isnan(seg).any(axis=-1)
    assert np.all(sol.length[:, None] <= np.where(exists, total, np.inf) + 1e-12)
    # LSL and RSR always exist.
    assert exists[:, [0, 3]].all()


def assert_g1_and_radius(path, radius: float) -> None:
    np.testing.assert_allclose(path.end[:-1], path.start[1:], atol=1e-9)
    np.testing.assert_allclose(path.heading1[:-1], path.heading0[1:], atol=1e-9)
    assert np.all(np.abs(path.curvature) <= 1 / radius + 1e-12)


def assert_reaches(path, pose: np.ndarray) -> None:
    end = path.evaluate(path.total_length)
    assert np.linalg.norm(end.position - pose[:2]) < 1e-9
    assert abs(math.remainder(float(end.heading) - pose[2], 2 * math.pi)) < 1e-9


def test_path_graphs_are_g1_and_end_at_the_goal() -> None:
    a, b = random_pairs(400, 4, 3.0)
    radius = 0.8
    sol = shortest_dubins(a, b, radius)
    seen = set()
    for i in range(len(a)):
        graph = dubins_path_graph(a[i], b[i], radius)
        path = build_path(graph)
        start = path.evaluate(0.0)
        assert np.linalg.norm(start.position - a[i, :2]) < 1e-12
        assert abs(math.remainder(float(start.heading) - a[i, 2], 2 * math.pi)) < 1e-12
        assert_reaches(path, b[i])
        assert_g1_and_radius(path, radius)
        assert abs(path.total_length - sol.length[i]) < 1e-9
        seen.add(int(sol.word[i]))
        n = 3 if sol.word[i] >= 4 else 2
        assert len(graph.circles) == n
    assert seen == set(range(6))


angles = st.floats(-10.0, 10.0)
coords = st.floats(-20.0, 20.0)


@settings(max_examples=300, deadline=None)
@given(coords, coords, angles, coords, coords, angles, st.floats(0.05, 5.0))
def test_any_pose_pair_builds_exactly(x0, y0, h0, x1, y1, h1, radius) -> None:
    a = np.array([x0, y0, h0])
    b = np.array([x1, y1, h1])
    # Poses closer than 10 um are degenerate: a line that short fixes the end
    # heading only to (coordinate rounding) / (its length), above 1e-9 rad
    # (see test_nearly_coincident_poses_give_no_spurious_full_circles).
    if math.dist((x0, y0), (x1, y1)) < 1e-5:
        return
    sol = shortest_dubins(a, b, radius)
    path = build_path(dubins_path_graph(a, b, radius))
    assert_reaches(path, b)
    assert abs(path.total_length - float(sol.length)) < 1e-9 * max(1.0, float(sol.length))


def test_known_cases() -> None:
    # Straight ahead: zero arcs and a line.
    sol = shortest_dubins([0, 0, 0], [5, 0, 0], 1.0)
    assert sol.length == pytest.approx(5.0, abs=1e-12)
    assert WORDS[int(sol.word)] in ("LSL", "RSR", "LSR", "RSL")
    # Half a turn to the left on one circle: pi r.
    sol = shortest_dubins([0, 0, 0], [0, 2, math.pi], 1.0)
    assert sol.length == pytest.approx(math.pi, abs=1e-12)
    path = build_path(dubins_path_graph([0, 0, 0], [0, 2, math.pi], 1.0))
    assert path.total_length == pytest.approx(math.pi, abs=1e-12)
    # Radius scales lengths.
    a, b = random_pairs(50, 5)
    np.testing.assert_allclose(
        shortest_dubins(a * [2, 2, 1], b * [2, 2, 1], 2.0).length,
        2 * shortest_dubins(a, b, 1.0).length,
        atol=1e-12,
    )


@pytest.mark.parametrize("radius", [0.0, -1.0, math.nan, math.inf])
def test_bad_radius(radius: float) -> None:
    with pytest.raises(InputError, match="turning radius"):
        shortest_dubins([0, 0, 0], [1, 0, 0], radius)


def test_bad_shape() -> None:
    with pytest.raises(InputError, match="shape"):
        shortest_dubins([0, 0], [1, 0, 0], 1.0)


def test_nearly_coincident_poses_give_no_spurious_full_circles() -> None:
    # Found by hypothesis in CI: centres 1.1 um apart made the zero arcs at
    # both ends of an LSL come out as two full turns (0.63 m instead of 1 um).
    a = np.array([-1.1403901998487694e-06, 9.0, 0.0])
    b = np.array([-6.29592814084375e-14, 9.0, 2.220446049250313e-16])
    sol = shortest_dubins(a, b, 0.05)
    path = build_path(dubins_path_graph(a, b, 0.05))
    assert float(sol.length) == pytest.approx(1.1403901595e-06, rel=1e-9)
    assert abs(path.total_length - float(sol.length)) < 1e-9
    assert path.length[path.is_arc].max() < 1e-9
    end = path.evaluate(path.total_length)
    assert np.linalg.norm(end.position - b[:2]) < 1e-9
