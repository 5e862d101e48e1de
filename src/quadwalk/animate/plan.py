"""Animation planning: one dog's timeline, footholds and path samples before posing.

:func:`plan_walk` turns a checked :class:`~quadwalk.walkspec.WalkSpec` into a
:class:`Plan`: the timeline and gait phase, every foothold and swing, and the
path sampled where each part of the body needs it (root, spine joints, head
aim, tail), plus the trunk's bob, flight and spine flexion. No joint rotation
is made here (that is :mod:`quadwalk.animate.posing`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from quadwalk.body.skeleton import Proportions, Skeleton, dog_skeleton
from quadwalk.body.torso import (
    LEAN_RAMP_TIME,
    ballistic_height,
    bob,
    smooth_lean,
    spine_flex,
    wrap_angle,
)
from quadwalk.gait.patterns import Gait, froude
from quadwalk.gait.schedule import FootSchedule, Timeline, along, foot_schedule, make_timeline
from quadwalk.path.graph import PathGraph
from quadwalk.path.segments import Path
from quadwalk.walkspec import WalkSpec, check_frames

# Nominal footprints relative to the body centre, size 1, metres (LF RF LH RH):
# fore paws under the shoulder joints, hind paws under the hips, a little
# inside the joints as dogs walk with a narrow track.
FOOTPRINT_X = np.array([0.29, 0.29, -0.28, -0.28])
FOOTPRINT_Y = np.array([0.055, -0.055, 0.06, -0.06])
CLEARANCE = 0.06  # peak swing height, size 1, metres
HEAD_AIM = 0.9  # the head looks at the path this far ahead of itself, size 1, m
# The tail hangs in the rest pose (body/skeleton.py); it is carried a little raised and
# wags mostly about its base. A long lag made it trail the path far behind and stick
# out sideways after every turn at a trot.
TAIL_LAG = 0.03  # seconds of lag added per tail joint

# Arc-length offsets (size 1) at which each spine joint's bone takes its heading.
_SPINE_AT = {"spine_front": 0.195, "chest": 0.305, "spine_rear": -0.195, "pelvis": -0.30}


@dataclass(frozen=True, eq=False)
class Plan:
    """One dog's walk before posing: timeline, path samples, feet."""

    path: Path
    graph: PathGraph | None
    gait: Gait | str  # a Gait, or "auto"
    skeleton: Skeleton
    timeline: Timeline
    feet: FootSchedule
    heading: NDArray[np.float64]  # (F,)
    position: NDArray[np.float64]  # (F, 2)
    curvature: NDArray[np.float64]  # (F,)
    segment: NDArray[np.intp]  # (F,)
    lean: NDArray[np.float64]  # (F,)
    spine_yaw: NDArray[np.float64]  # (F, 4) spine_front, chest, spine_rear, pelvis
    head_turn: NDArray[np.float64]  # (F,) aim yaw minus chest yaw
    tail_yaw: NDArray[np.float64]  # (F, 4)
    asked_speed: NDArray[np.float64]  # (F,) the speed profile's V(s), before any ramp
    height: NDArray[np.float64]  # (F,) root height: the bob and any flight, metres
    flex: NDArray[np.float64]  # (F,) spine pitch with the stride, radians, + flexed

    def gait_at(self, frame: int) -> Gait:
        """The gait of ``frame`` (the dominant one during a change)."""
        tl = self.timeline
        return tl.track.gaits[int(tl.gait_index[frame])]


def plan_walk(
    path: Path,
    spec: WalkSpec,
    graph: PathGraph | None = None,
    proportions: Proportions | None = None,
) -> Plan:
    """Timeline, footholds and path samples of one dog (no joint rotations yet).

    ``spec`` (from :func:`~quadwalk.walkspec.walk_spec`) holds the checked
    arguments; the exact frame count is checked against its budget before
    anything per-frame beyond the timeline is made. ``proportions`` (a rig's,
    :mod:`quadwalk.rig`) puts the footholds under its own feet and sets its
    swing clearance; default the Labrador's scaled by ``spec.size``.
    """
    g, size, lead, distance = spec.gait, spec.size, spec.lead, spec.distance
    sk = dog_skeleton(size)
    V = spec.speed
    tl = make_timeline(
        distance, V, g, spec.hip_height, spec.fps, spec.pad, lead=lead, grid_step=spec.grid_step
    )
    check_frames(spec, len(tl.time))
    if proportions is None:
        fx, fy, clear = FOOTPRINT_X * size, FOOTPRINT_Y * size, CLEARANCE * size
    else:
        fx, fy, clear = proportions.footprint_x, proportions.footprint_y, proportions.clearance
    feet = foot_schedule(path, tl, g, fx, fy, clear)

    pts = path.evaluate(tl.s, extend=True)
    body_s = np.clip(tl.s_grid, *tl.body_range)
    grid_k = path.curvature_at(body_s, extend=True)
    moving = (tl.s_grid > tl.body_range[0]) & (tl.s_grid < tl.body_range[1])
    V_grid = np.where(moving, np.asarray(V(np.clip(tl.s_grid, -lead, distance + lead))), 0.0)
    ds = tl.s_grid[1] - tl.s_grid[0]
    lean_grid = smooth_lean(V_grid, grid_k, ds, LEAN_RAMP_TIME * float(np.mean(spec.probe)))
    lean = np.interp(tl.sigma, tl.s_grid, lean_grid)
    del body_s, grid_k, moving, V_grid, lean_grid

    names = list(_SPINE_AT)
    at = np.array([_SPINE_AT[n] for n in names]) * size
    spine_yaw = path.heading_at(tl.s[:, None] + at)

    rest = sk.rest_positions
    x_head = rest[sk.index("head"), 0]
    chest_yaw = spine_yaw[:, 1]
    head_pts = path.evaluate(
        tl.s[:, None] + np.array([x_head, x_head + HEAD_AIM * size]), extend=True
    ).position
    aim = head_pts[:, 1] - head_pts[:, 0]
    del head_pts
    head_turn = wrap_angle(np.arctan2(aim[:, 1], aim[:, 0]) - chest_yaw)

    tails = [sk.index(f"tail{k}") for k in range(1, 5)]
    x_tail = rest[tails, 0] - 0.04 * size
    lag = tl.speed[:, None] * TAIL_LAG * np.arange(1, 5)
    tail_yaw = path.heading_at(tl.s[:, None] + x_tail - lag)

    height, flex = _trunk_motion(tl, feet, size)
    return Plan(
        path,
        graph,
        g,
        sk,
        tl,
        feet,
        pts.heading,
        pts.position,
        pts.curvature,
        pts.segment,
        lean,
        spine_yaw,
        head_turn,
        tail_yaw,
        np.asarray(spec.asked(tl.s), dtype=float),
        height,
        flex,
    )


def _trunk_motion(
    tl: Timeline, feet: FootSchedule, size: float
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Root height (bob of the gaits that have one, ballistic flight of those that fly)
    and spine pitch, per frame, shapes (F,), (F,)."""
    level = _level(tl.speed)
    bob_amp = along(tl.sigma, tl.s_grid, tl.track.bob) * size
    crouch = along(tl.sigma, tl.s_grid, tl.track.crouch) * size
    height = bob(tl.phase, 1.0) * bob_amp * level + _flight_height(tl, feet) - crouch
    flex_amp = along(tl.sigma, tl.s_grid, tl.track.spine_flex) * level
    flex = spine_flex(feet.leg_phase[:, 2], flex_amp)  # the left hind's own phase
    return height, flex


#: Samples per stride of the fine time grid the flight is integrated on.
_FLIGHT_SAMPLES = 200
#: Flights shorter than this share of a stride are where two feet swap, not flight.
_MIN_FLIGHT = 0.01


def _flight_height(tl: Timeline, feet: FootSchedule) -> NDArray[np.float64]:
    """Ballistic root height of every frame, metres, shape (F,).

    Flight is found from the steps themselves (touch-down and lift-off
    phases) on a fine, uniform time grid (:data:`_FLIGHT_SAMPLES` a stride),
    not from the frames, so the trunk's arc is the same whatever the frame
    rate and a flight shorter than a frame is not lost.
    """
    if not (tl.track.flight >= 0.5).any():  # no gait of this walk flies
        return np.zeros(len(tl.time))
    rate = np.diff(tl.phase_grid) / np.maximum(np.diff(tl.t_grid), 1e-12)  # strides/s
    period = 1.0 / max(float(np.max(rate)), 1e-3)
    # The frames are samples of the fine grid (m per frame), so the height at a frame
    # is the integrated one, not an interpolation between samples.
    m = max(1, int(np.ceil(_FLIGHT_SAMPLES / (period * tl.fps))))
    dt = 1.0 / (tl.fps * m)
    t = tl.time[0] + np.arange((len(tl.time) - 1) * m + 1) * dt
    phase = np.interp(t, tl.t_grid, tl.phase_grid)
    down = np.zeros(len(t), bool)
    for td, lo in zip(feet.touchdown, feet.liftoff, strict=True):
        i = np.searchsorted(td, phase, side="right") - 1
        down |= phase < lo[np.maximum(i, 0)]
    # A slow gait whose feet part (a trot near standstill) is not flying; nor is any
    # gait below Froude 1 (the standing start of a gallop): no free fall there.
    sigma = np.interp(t, tl.t_grid, tl.s_grid)
    fly = np.interp(sigma, tl.s_grid, tl.track.flight)
    speed = np.interp(t, tl.time, tl.speed)
    fly *= np.clip((froude(speed, tl.hip_height) - 1.0) / 0.5, 0.0, 1.0)
    air = _drop_short_runs(~down & (fly >= 0.5), int(_MIN_FLIGHT * _FLIGHT_SAMPLES))
    if not air.any():
        return np.zeros(len(tl.time))
    z = ballistic_height(air, 1.0 / dt, float(_FLIGHT_SAMPLES)) * fly
    return z[::m]


def _drop_short_runs(mask: NDArray[np.bool_], shortest: int) -> NDArray[np.bool_]:
    """``mask`` without its runs of True shorter than ``shortest`` samples."""
    edges = np.diff(np.concatenate([[0], mask.astype(np.int8), [0]]))
    starts, ends = np.flatnonzero(edges == 1), np.flatnonzero(edges == -1)
    short = ends - starts < shortest
    cut = np.zeros(len(mask) + 1, np.int64)
    np.add.at(cut, starts[short], 1)
    np.add.at(cut, ends[short], -1)
    return mask & (np.cumsum(cut)[:-1] == 0)


def _level(speed: NDArray[np.float64]) -> NDArray[np.float64]:
    top = float(speed.max()) if speed.size else 0.0
    return speed / top if top > 0 else np.zeros_like(speed)


def gait_level(plan: Plan) -> NDArray[np.float64]:
    """Body speed over top speed, (F,): the bob and nod fade as the dog slows and stands."""
    return _level(plan.timeline.speed)


def root_position(plan: Plan, frames: slice = slice(None)) -> NDArray[np.float64]:
    """World root position of ``frames``: on the path, raised by the bob or flight, (F, 3)."""
    return np.column_stack([plan.position[frames], plan.height[frames]])
