"""Helpers shared by the walking tests: small path graphs and independent
formulas (stride length, quaternion matrices) written apart from the code under
test, so the expected values do not come from it."""

from __future__ import annotations

from pathlib import Path as FilePath

import numpy as np

from quadwalk.constants import G
from quadwalk.path import CCW, PathGraph, load_path_graph

EXAMPLES = FilePath(__file__).resolve().parents[1] / "examples"

HIP = 0.37  # standing hip height of the size-1 dog, m (stride-length formula)
COEF = {"walk": 2.3, "trot": 1.9, "pace": 2.3}  # Alexander & Jayes lambda/h coefficient


def example(name: str) -> PathGraph:
    return load_path_graph(EXAMPLES / f"{name}.json")


def line_graph(L: float, r: float = 1.0) -> PathGraph:
    """Just the line L2 from (0, -r) to (L, -r), heading +x."""
    return PathGraph.from_tangents(
        [[0.0, 0.0], [L, 0.0]], [r, r], ["external"], closed=False, first_sense=CCW
    )


def stadium(R: float, D: float, sense: int = CCW) -> PathGraph:
    return PathGraph.from_tangents(
        [[0.0, 0.0], [D, 0.0]], [R, R], ["external", "external"], closed=True, first_sense=sense
    )


def stride(V, gait="walk", size=1.0):
    """Alexander & Jayes (1983): lambda = c h (V^2 / (g h))^0.3."""
    h = HIP * size
    return COEF[gait] * h * (np.asarray(V, float) ** 2 / (G * h)) ** 0.3


def wrap(a):
    return (np.asarray(a) + np.pi) % (2 * np.pi) - np.pi


def quat_matrix(q):
    q = np.asarray(q, float)
    q = q / np.linalg.norm(q, axis=-1, keepdims=True)
    x, y, z, w = np.moveaxis(q, -1, 0)
    return np.stack(
        [
            np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)], -1),
            np.stack([2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)], -1),
            np.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], -1),
        ],
        -2,
    )
