"""Synthetic test paths: a full circle and a straight line, to probe the dog's limits on."""

from __future__ import annotations

import numpy as np

from quadwalk.path.segments import Path


def circle_path(radius: float) -> Path:
    """A closed path that is one full circle (for steady-state probing)."""
    L = 2 * np.pi * radius
    return Path(
        labels=("A1",),
        is_arc=np.array([True]),
        start=np.array([[radius, 0.0]]),
        end=np.array([[radius, 0.0]]),
        heading0=np.array([np.pi / 2]),
        curvature=np.array([1.0 / radius]),
        length=np.array([L]),
        center=np.zeros((1, 2)),
        radius=np.array([radius]),
        circle=np.array([0]),
        closed=True,
    )


def line_path(length: float) -> Path:
    """An open path that is one straight line of ``length`` metres along +x."""
    return Path(
        labels=("L2",),
        is_arc=np.array([False]),
        start=np.zeros((1, 2)),
        end=np.array([[length, 0.0]]),
        heading0=np.zeros(1),
        curvature=np.zeros(1),
        length=np.array([length]),
        center=np.full((1, 2), np.nan),
        radius=np.array([np.inf]),
        circle=np.array([-1]),
        closed=False,
    )
