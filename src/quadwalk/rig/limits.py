"""A rig's own speed and turning limits: what its legs reach, found by bisection.

The gait's Froude limits come with the plan (speeds scale with the square
root of the rig's hip height); these are the limits of the rig's legs, the
same legs, folds and footholds :func:`quadwalk.rig.drive.drive` uses, on a
straight line and on steady circles.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from quadwalk.animate import plan_walk
from quadwalk.animate.paths import circle_path, line_path
from quadwalk.budget import UNLIMITED
from quadwalk.constants import G
from quadwalk.errors import InputError
from quadwalk.gait.patterns import get_gait
from quadwalk.path.segments import Path
from quadwalk.rig.chains import Chains
from quadwalk.rig.skeleton import Rig
from quadwalk.walkspec import walk_spec


def _reachable(rig: Rig, chains: Chains, path: Path, gait: Any, speed: float) -> bool:
    from quadwalk.rig.drive import LegReachError, measure, pose

    geo = measure(rig, chains)
    try:
        spec = walk_spec(
            path,
            speed=speed,
            gait=gait,
            fps=30.0,
            size=geo.proportions.size,
            start_stop=False,
            budget=UNLIMITED,
            refuse_too_fast=False,
        )
        pose(rig, chains, geo, plan_walk(path, spec, None, proportions=geo.proportions))
    except (LegReachError, InputError):
        return False
    return True


def max_speed(rig: Rig, chains: Chains, gait: Any) -> float:
    """Fastest steady speed of ``gait`` on a straight line for this rig, m/s."""
    from quadwalk.rig.drive import measure

    g = get_gait(gait) if isinstance(gait, str) else gait
    h = measure(rig, chains).proportions.hip_height
    line = line_path(12.0 * h)
    # Froude similarity: the gait's slowest speed scales with the square root of the hip height.
    lo, hi = float(np.sqrt(max(g.min_froude, 0.0025) * G * h)) * 1.001, 12.0 * np.sqrt(h)
    if not _reachable(rig, chains, line, g, lo):
        return 0.0
    for _ in range(14):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if _reachable(rig, chains, line, g, mid) else (lo, mid)
    return float(lo)


def min_turning_radius(rig: Rig, chains: Chains, gait: Any, speed: float) -> float:
    """Tightest steady circle this rig can walk in ``gait`` at ``speed``, metres."""
    from quadwalk.rig.drive import measure

    g = get_gait(gait) if isinstance(gait, str) else gait
    h = measure(rig, chains).proportions.hip_height
    lo, hi = 0.05 * h, 50.0 * h
    if not _reachable(rig, chains, circle_path(hi), g, speed):
        return float("inf")
    for _ in range(14):
        mid = np.sqrt(lo * hi)
        lo, hi = (lo, mid) if _reachable(rig, chains, circle_path(mid), g, speed) else (mid, hi)
    return float(hi)


def max_arc_speed(rig: Rig, chains: Chains, radius: float, gait: Any, top: float) -> float:
    """Fastest speed (<= ``top``) at which this rig keeps to a steady circle of ``radius``
    metres in ``gait`` within its legs' reach, m/s (bisection)."""
    from quadwalk.rig.drive import measure

    circle = circle_path(radius)
    if _reachable(rig, chains, circle, gait, top):
        return float(top)
    lo, hi = 0.05 * np.sqrt(measure(rig, chains).proportions.hip_height), top
    for _ in range(12):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if _reachable(rig, chains, circle, gait, mid) else (lo, mid)
    return float(lo)


def eased_for_arcs(
    rig: Rig, chains: Chains, path: Path, speed: Any, gait: Any, laps: float
) -> Callable[[np.ndarray], np.ndarray]:
    """``speed`` slowed for every arc this rig cannot take at it, as
    :func:`quadwalk.animate.eased_for_arcs` does for the default dog: 5 % below the
    rig's fastest steady circle of that radius and no faster than a lean of
    :data:`~quadwalk.animate.MAX_EASED_LEAN`, held a body length and half the lean's
    smoothing window beyond both ends of the arc."""
    from quadwalk.animate.reach import eased_by_arc_speed
    from quadwalk.rig.drive import measure

    geo = measure(rig, chains)
    body = float(np.ptp(geo.proportions.footprint_x))
    return eased_by_arc_speed(
        path, speed, laps, lambda r, top: max_arc_speed(rig, chains, r, gait, top), body
    )
