"""Synthetic obstacle fields for routing: the scenes the route benchmark times and the
route tests check (a 40 x 40 m field crossed corner to corner).

Each function draws a reproducible field from its seed; nothing lies within 3 m of
:data:`START` or :data:`GOAL`.
"""

from __future__ import annotations

import itertools
from collections.abc import Iterator

import numpy as np

from quadwalk.route.obstacles import Obstacles

#: Start and goal poses across the field (x, y metres, heading radians).
START, GOAL = (-21.0, -21.0, 0.0), (21.0, 21.0, 0.5)


def _away(c: np.ndarray) -> bool:
    return min(np.linalg.norm(c - np.array(START[:2])), np.linalg.norm(c - np.array(GOAL[:2]))) > 3


def _centres(rng: np.random.Generator, half: float) -> Iterator[np.ndarray]:
    """Random centres in the square of ``half`` metres about the origin, away from the
    start and goal, drawn one at a time (so a shape's own draws follow its centre's)."""
    while True:
        c = rng.uniform(-half, half, 2)
        if _away(c):
            yield c


def circles(seed: int = 0, n: int = 200) -> Obstacles:
    """``n`` circles of radius 0.2-0.8 m."""
    rng = np.random.default_rng(seed)
    centers = list(itertools.islice(_centres(rng, 20.0), n))
    return Obstacles(np.array(centers), rng.uniform(0.2, 0.8, n))


def thin_triangles(seed: int = 0, n: int = 200) -> Obstacles:
    """``n`` thin triangles: long side 0.5-2 m, apex 0.05-0.25 m off it."""
    rng = np.random.default_rng(seed)
    polys = []
    for c in itertools.islice(_centres(rng, 19.0), n):
        L, th = rng.uniform(0.5, 2.0), rng.uniform(0, 2 * np.pi)
        u = np.array([np.cos(th), np.sin(th)])
        v = np.array([-u[1], u[0]])
        apex = c + rng.uniform(-0.8, 0.8) * u * L / 2 + rng.uniform(0.05, 0.25) * v
        polys.append(np.array([c - u * L / 2, c + u * L / 2, apex]))
    return Obstacles(polygons=tuple(polys))


def star_polygons(seed: int = 0, n: int = 100) -> Obstacles:
    """``n`` star-shaped polygons of 5-20 vertices, up to 1.5 m from their centre."""
    rng = np.random.default_rng(seed)
    polys = []
    for c in itertools.islice(_centres(rng, 19.0), n):
        k = int(rng.integers(5, 21))
        a = np.sort(rng.uniform(0, 2 * np.pi, k))
        r = rng.uniform(0.5, 1.5) * rng.uniform(0.4, 1.0, k)
        polys.append(c + np.c_[r * np.cos(a), r * np.sin(a)])
    return Obstacles(polygons=tuple(polys))


def wiggly_polygon(k: int = 2000) -> Obstacles:
    """One non-convex polygon of ``k`` vertices, radius 8 +- 1.8 m."""
    a = np.linspace(0, 2 * np.pi, k, endpoint=False)
    r = 8 + 1.5 * np.sin(7 * a) + 0.3 * np.sin(97 * a)
    return Obstacles(polygons=(np.c_[r * np.cos(a), r * np.sin(a)],))


__all__ = ["GOAL", "START", "circles", "star_polygons", "thin_triangles", "wiggly_polygon"]
