"""The renderer's scene geometry besides the dog: the path graph's thick line and
faint circles as ground ribbons (widened on screen by the ground vertex shader), and
the scene colours (sky, ground, grid, path).

World frame: x-y ground, z up, metres; colours linear RGB.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from quadwalk.animation import Animation
from quadwalk.errors import InputError

#: Linear-RGB colours of the scene.
SKY = np.array([0.78, 0.85, 0.93])  # sRGB of the background
GROUND = np.array([0.34, 0.335, 0.30])
GRID = np.array([0.25, 0.245, 0.22])
PATH = np.array([0.030, 0.065, 0.20])  # the plots' PATH_COLOR, linearised
CIRCLE = np.array([0.17, 0.18, 0.23])

PATH_WIDTH = 0.05  # metres, the thick line
CIRCLE_WIDTH = 0.018


def scene_path(anim: Animation) -> tuple[Any, Any] | None:
    """(graph, path) the animation walked (``anim.path_graph``, ``anim.path``), or None
    when it has none or it is bad."""
    try:
        return None if anim.path is None else (anim.path_graph, anim.path)
    except InputError:
        return None


def ribbon(
    points: NDArray, width: float, z: float, closed: bool, min_pixels: float = 1.5
) -> tuple[NDArray[np.float32], NDArray[np.uint32]]:
    """A flat band along a 2-D polyline at height z: vertices (2N, 7), triangles (T, 3).

    Each vertex is its centre-line point (3), unit sideways direction (2), half
    width (1, m) and the minimum on-screen width (1, pixels); the vertex shader
    pushes it sideways.
    """
    p = np.asarray(points, float)
    if closed:
        p = np.vstack([p, p[:1]])
    d = np.gradient(p, axis=0)
    if closed:
        d[0] = d[-1] = p[1] - p[-2]
    d /= np.maximum(np.linalg.norm(d, axis=1, keepdims=True), 1e-12)
    n = np.column_stack([-d[:, 1], d[:, 0]])
    m = len(p)
    centre = np.column_stack([p, np.full(m, z)])
    left = np.column_stack([centre, n, np.full(m, width / 2), np.full(m, min_pixels)])
    right = left.copy()
    right[:, 3:5] *= -1.0
    verts = np.empty((2 * m, 7))
    verts[0::2], verts[1::2] = left, right
    i = 2 * np.arange(m - 1)
    tris = np.concatenate([np.stack([i, i + 1, i + 2], 1), np.stack([i + 2, i + 1, i + 3], 1)])
    return verts.astype(np.float32), tris.astype(np.uint32)


def path_triangles(
    anim: Animation,
) -> tuple[NDArray[np.float32], NDArray[np.float32], NDArray[np.uint32]]:
    """The path's thick line and its faint circles as ribbons.

    Returns ribbon vertices (V, 7) (see :func:`ribbon`), their linear colours
    (V, 3) and triangles (T, 3); V may be 0. Circles come first, so the path is
    drawn over them.
    """
    scene = scene_path(anim)
    if scene is None:
        return np.zeros((0, 7), np.float32), np.zeros((0, 3), np.float32), np.zeros((0, 3), "u4")
    graph, path = scene
    size = anim.skeleton.size
    verts, cols, tris = [], [], []
    base = 0

    def add(v: NDArray, t: NDArray, colour: NDArray) -> None:
        nonlocal base
        verts.append(v)
        tris.append(t + base)
        cols.append(np.broadcast_to(colour, (len(v), 3)))
        base += len(v)

    for c, r in zip(graph.centers, graph.radii, strict=True):
        n = int(np.clip(2 * np.pi * r / 0.04, 96, 2000))
        theta = np.linspace(0.0, 2 * np.pi, n + 1)[:-1]
        ring = c + r * np.column_stack([np.cos(theta), np.sin(theta)])
        add(*ribbon(ring, CIRCLE_WIDTH * size, 0.002, closed=True, min_pixels=1.3), CIRCLE)
    L = path.total_length
    s = np.linspace(0.0, L, max(2, int(np.ceil(L / 0.03)) + 1))
    if path.closed:
        s = s[:-1]
    add(*ribbon(path.evaluate(s).position, PATH_WIDTH * size, 0.004, path.closed, 2.0), PATH)
    return (
        np.concatenate(verts).astype(np.float32),
        np.concatenate(cols).astype(np.float32),
        np.concatenate(tris).astype(np.uint32),
    )
