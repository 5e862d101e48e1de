"""Reach and limits: refusing walks beyond the legs' reach and the spine's bend, and the
dog's fastest speed, tightest turn and fastest arc (bisections over probe walks).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
from numpy.typing import NDArray

from quadwalk.animate.paths import circle_path, line_path
from quadwalk.animate.plan import Plan, plan_walk
from quadwalk.animate.posing import animation, pose
from quadwalk.body.ik import JOINT_LIMITS, MAX_EXTENSION, limit_violations
from quadwalk.body.skeleton import LEGS
from quadwalk.body.torso import LEAN_RAMP_TIME
from quadwalk.budget import UNLIMITED
from quadwalk.constants import G
from quadwalk.errors import InputError
from quadwalk.gait.patterns import Gait
from quadwalk.gait.schedule import speed_profile
from quadwalk.gait.speed import eased
from quadwalk.path.segments import Path
from quadwalk.walkspec import HIP_HEIGHT, ReachError, walk_spec


def check_reach(plan: Plan, ratio: NDArray[np.float64]) -> None:
    """Raise :class:`ReachError` if any leg's reach ratio (F, 4) is beyond its limit.

    The message names the segment, its radius, the speed and the limit that
    is broken (the dog's minimum turning radius or its fastest speed).
    """
    bend = _largest_bend(plan)
    hi = JOINT_LIMITS["spine"][1]
    if not (ratio > MAX_EXTENSION).any() and not (bend > hi).any():
        return
    size = plan.skeleton.size
    if (ratio > MAX_EXTENSION).any():
        f, leg = np.unravel_index(np.argmax(ratio), ratio.shape)
        need = f"the {LEGS[leg]} leg would need {ratio[f, leg]:.0%} of its length"
    else:
        f = int(np.argmax(bend))
        need = (
            f"its spine would bend {np.degrees(bend[f]):.0f}° at one joint "
            f"(limit {np.degrees(hi):.0f}°)"
        )
    V = float(plan.timeline.speed[f])
    gait = plan.gait_at(int(f))
    v_max = max_speed(size, gait)
    if V > v_max:
        # Name the speed asked for, not the one the dog had reached when
        # speeding up from a standing start.
        V = float(plan.asked_speed[f])
        seg = int(plan.segment[f])
        raise ReachError(
            f"speed {V:.3g} m/s on {plan.path.labels[seg]} is too fast for a {gait.name} of this "
            f"dog (size {size:g}): {need}; its fastest {gait.name} is {v_max:.2g} m/s",
            field="speed", objects=plan.path.refs(seg),
        )  # fmt: skip
    # Fast enough for a straight line: blame the tightest arc near the frame.
    near = plan.path.evaluate(plan.timeline.s[f] + np.linspace(-size, size, 101)).segment
    j = int(near[np.argmax(np.abs(plan.path.curvature[near]))])
    r_min = min_turning_radius(size, gait, V)
    raise ReachError(
        f"radius {plan.path.radius[j]:.3g} m on {plan.path.labels[j]} is below this dog's "
        f"minimum turning radius {r_min:.2g} m at {V:.3g} m/s ({gait.name}, size {size:g}): "
        f"{need}", objects=plan.path.refs(j),
    )  # fmt: skip


def spine_bend(plan: Plan) -> NDArray[np.float64]:
    """Lateral bend (local yaw) of spine_front, chest, spine_rear, pelvis, (F, 4), radians."""
    y = plan.spine_yaw
    return np.column_stack(
        [y[:, 0] - plan.heading, y[:, 1] - y[:, 0], y[:, 2] - plan.heading, y[:, 3] - y[:, 2]]
    )


def _largest_bend(plan: Plan) -> NDArray[np.float64]:
    """``abs(spine_bend(plan)).max(axis=1)``, (F,), without the (F, 4) arrays."""
    y, h = plan.spine_yaw, plan.heading
    bend = np.abs(y[:, 0] - h)
    for d in (y[:, 1] - y[:, 0], y[:, 2] - h, y[:, 3] - y[:, 2]):
        np.maximum(bend, np.abs(d, out=d), out=bend)
    return bend


def leg_extension(plan: Plan) -> NDArray[np.float64]:
    """Reach ratio of every leg on every frame, shape (F, 4) (> MAX_EXTENSION: unreachable)."""
    return pose([plan])[1][0]


def _reachable(
    path: Path, size: float, gait: Gait | str, speed: float, joints: bool = False
) -> bool:
    """Whether the dog walks ``path`` at ``speed`` within its legs' reach and its spine's
    bend (and, with ``joints``, every joint's anatomical range)."""
    laps = max(1.0, np.ceil(4.0 / path.total_length)) if path.closed else 1.0
    try:
        spec = walk_spec(
            path,
            speed=speed,
            gait=gait,
            fps=60.0,
            laps=laps,
            size=size,
            start_stop=False,
            budget=UNLIMITED,
            refuse_too_fast=False,
        )
    except InputError:  # below the gait's range (a gallop asked to crawl)
        return False
    plan = plan_walk(path, spec)
    spine_ok = np.abs(spine_bend(plan)).max() <= JOINT_LIMITS["spine"][1]
    if not joints:
        return bool(spine_ok and leg_extension(plan).max() <= MAX_EXTENSION)
    Q, ratio = pose([plan])
    if not spine_ok or ratio[0].max() > MAX_EXTENSION:
        return False
    from quadwalk.metrics import joint_angles

    excess = limit_violations(joint_angles(animation(plan, Q[0], {})))
    return max(excess.values()) <= 0.0


def min_turning_radius(size: float, gait: Gait, speed: float) -> float:
    """Smallest steady turning radius this dog can walk at ``speed``, metres (bisection)."""
    lo, hi = 0.02 * size, 20.0 * size
    if not _reachable(circle_path(hi), size, gait, speed):
        return float("inf")
    for _ in range(14):
        mid = np.sqrt(lo * hi)
        if _reachable(circle_path(mid), size, gait, speed):
            hi = mid
        else:
            lo = mid
    return float(hi)


def max_arc_speed(radius: float, size: float, gait: Gait | str, top: float) -> float:
    """Fastest speed (<= ``top``) at which this dog keeps to a steady circle of ``radius``
    metres in ``gait`` (``auto``: the gait its speed chooses) within reach, spine bend and
    joint limits, m/s (bisection)."""
    circle = circle_path(radius)
    lo, hi = 0.05 * np.sqrt(size), top
    if _reachable(circle, size, gait, hi, joints=True):
        return float(hi)
    for _ in range(12):
        mid = 0.5 * (lo + hi)
        if _reachable(circle, size, gait, mid, joints=True):
            lo = mid
        else:
            hi = mid
    return float(lo)


#: Steepest lean (eq. 5) an eased walk takes an arc with: 30 degrees, V^2 = g R tan 30.
MAX_EASED_LEAN = np.radians(30.0)


def eased_for_arcs(
    path: Path, speed: Any, gait: Gait | str, size: float, laps: float
) -> Callable[[np.ndarray], np.ndarray]:
    """``speed`` slowed for every arc the dog cannot take at it (see
    :func:`~quadwalk.gait.speed.eased`): the fastest speed its legs and spine
    keep to a steady circle of that radius, and no faster than a lean of
    :data:`MAX_EASED_LEAN`; 5 % below that, as the ramp onto the arc asks a
    little more than the steady circle."""
    return eased_by_arc_speed(
        path, speed, laps, lambda r, top: max_arc_speed(r, size, gait, top), 0.6 * size
    )


def eased_by_arc_speed(
    path: Path,
    speed: Any,
    laps: float,
    arc_speed: Callable[[float, float], float],
    body: float,
) -> Callable[[np.ndarray], np.ndarray]:
    """``speed`` slowed for every arc faster than ``arc_speed(radius, top)`` (m/s, the
    fastest steady circle of that radius up to ``top``) allows, 5 % below it and no
    faster than a lean of :data:`MAX_EASED_LEAN`, held ``body`` metres and half the
    lean's smoothing window beyond both ends of the arc (:func:`eased_for_arcs` for the
    default dog, :func:`quadwalk.rig.limits.eased_for_arcs` for a rig)."""
    V = speed_profile(speed)
    laps_n = int(np.ceil(laps)) if path.closed else 1
    distance = path.total_length * (laps if path.closed else 1.0)
    limit: dict[float, float] = {}
    arcs = []
    starts = np.concatenate([[0.0], np.cumsum(path.length)[:-1]])
    for lap in range(laps_n):
        for j in np.flatnonzero(path.is_arc):
            s0 = lap * path.total_length + starts[j]
            s1 = s0 + path.length[j]
            if s0 >= distance:
                continue
            top = float(np.max(V(np.linspace(s0, min(s1, distance), 64))))
            r = float(path.radius[j])
            if r not in limit:
                lean_cap = float(np.sqrt(np.tan(MAX_EASED_LEAN) * G * r))
                limit[r] = 0.95 * arc_speed(r, min(1.06 * top, lean_cap))
            if limit[r] < top:
                # The lean is smoothed over a window and the dog is a body long: hold the
                # arc's speed that far beyond both of its ends.
                margin = body + 0.5 * LEAN_RAMP_TIME * top
                arcs.append((s0 - margin, s1 + margin, limit[r]))
    return eased(V, arcs)


def max_speed(size: float, gait: Gait) -> float:
    """Fastest straight-line speed this dog's legs reach in ``gait``, m/s (bisection)."""
    slowest = float(np.sqrt(gait.min_froude * G * HIP_HEIGHT * size)) * 1.001
    lo, hi = max(0.05, slowest), 12.0
    line = line_path(6.0 * size)
    for _ in range(14):
        mid = 0.5 * (lo + hi)
        if _reachable(line, size, gait, mid):
            lo = mid
        else:
            hi = mid
    return float(lo)
