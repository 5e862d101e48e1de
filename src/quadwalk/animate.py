"""Path + gait + body -> Animation: the one place where the stages meet.

:func:`walk` makes one dog walk a path graph; :func:`walk_many` makes a batch
of dogs (different paths, speeds, gaits, sizes) in one call, planning each
dog's timeline and footholds on its own path and then posing all frames of
all dogs together in one pass of array work (torso, leg IK, rotations).

Conventions: world x-y is the ground, z up, metres, seconds, radians. The
root joint sits on the ground under the body centre, exactly on the path at
arc length ``s`` (paper eq. 3: on an arc, ``MP = Rot(theta_k) R + CC``), its
rotation is the heading followed by the lean (a roll about the ground line
under the body, so the feet stay planted). Shoulders and pelvis ride the path
ahead of and behind the centre, so the spine bends with the curve; the head
aims at a point further ahead on the path, so it turns first.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Sequence
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from quadwalk.animation import Animation
from quadwalk.body.ik import (
    JOINT_LIMITS,
    MAX_EXTENSION,
    fore_leg_ik,
    hind_leg_ik,
    limit_violations,
)
from quadwalk.body.skeleton import LEGS, Proportions, Skeleton, dog_skeleton
from quadwalk.body.torso import (
    LEAN_RAMP_TIME,
    ballistic_height,
    bob,
    smooth_lean,
    spine_flex,
    wrap_angle,
)
from quadwalk.body.transforms import (
    concatenate_quaternions as qmul,
)
from quadwalk.body.transforms import (
    matrices_from_quaternions,
)
from quadwalk.body.transforms import (
    quaternions_about_axis as qaxis,
)
from quadwalk.budget import UNLIMITED, Budget, resolve
from quadwalk.constants import G
from quadwalk.errors import InputError
from quadwalk.gait.patterns import Gait, froude
from quadwalk.gait.schedule import (
    FootSchedule,
    Timeline,
    along,
    foot_schedule,
    make_timeline,
    speed_profile,
)
from quadwalk.gait.speed import eased
from quadwalk.path.graph import PathGraph, build_path
from quadwalk.path.io import path_graph_to_dict
from quadwalk.path.segments import Path

# The standing start's constants live with the argument checks (which size the
# walk from them); they are the motion model's, so they are named here too.
from quadwalk.walkspec import (  # noqa: F401
    ACCELERATION,
    HIP_HEIGHT,
    STANDING_SPEED,
    ReachError,
    WalkSpec,
    check_frames,
    walk_spec,
)

# Nominal footprints relative to the body centre, size 1, metres (LF RF LH RH):
# fore paws under the shoulder joints, hind paws under the hips, a little
# inside the joints as dogs walk with a narrow track.
FOOTPRINT_X = np.array([0.29, 0.29, -0.28, -0.28])
FOOTPRINT_Y = np.array([0.055, -0.055, 0.06, -0.06])
CLEARANCE = 0.06  # peak swing height, size 1, metres
HEAD_AIM = 0.9  # the head looks at the path this far ahead of itself, size 1, m
NECK_SHARE = (0.35, 0.35, 0.30)  # how neck1, neck2, head split the head's turn
TAIL_LAG = 0.12  # seconds of lag added per tail joint
TAIL_PITCH = (0.55, -0.18, -0.18, -0.15)  # tail carriage, radians (+ raises)
TAIL_WAG = (0.05, 0.08, 0.10, 0.12)  # wag amplitude per tail joint, radians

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
    grid = path.evaluate(body_s, extend=True)
    moving = (tl.s_grid > tl.body_range[0]) & (tl.s_grid < tl.body_range[1])
    V_grid = np.where(moving, np.asarray(V(np.clip(tl.s_grid, -lead, distance + lead))), 0.0)
    ds = tl.s_grid[1] - tl.s_grid[0]
    lean_grid = smooth_lean(V_grid, grid.curvature, ds, LEAN_RAMP_TIME * float(np.mean(spec.probe)))
    lean = np.interp(tl.sigma, tl.s_grid, lean_grid)
    del body_s, grid, moving, V_grid, lean_grid

    names = list(_SPINE_AT)
    at = np.array([_SPINE_AT[n] for n in names]) * size
    spine_yaw = path.evaluate(tl.s[:, None] + at, extend=True).heading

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
    tail_yaw = path.evaluate(tl.s[:, None] + x_tail - lag, extend=True).heading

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


def _f32(q: NDArray[np.float64]) -> NDArray[np.float64]:
    # Round to the stored precision first, so the leg IK works from exactly
    # the girdle poses that forward kinematics of the saved file reproduces.
    return q.astype(np.float32).astype(np.float64)


_CHUNK = 4096  # frames posed at a time: bounds memory and stays cache-friendly


def _pose(
    plans: Sequence[Plan],
) -> tuple[list[NDArray[np.float32]], list[NDArray[np.float64]]]:
    """Joint rotations and leg reach ratios of every frame of every plan, in one batch.

    The frames of all plans are cut into chunks that the same array code
    poses, on as many threads as there are cores (numpy releases the GIL in
    its loops); each chunk writes only its own rows. Returns, per plan, local
    rotations (F, J, 4) float32 and each leg's reach ratio (F, 4): the span
    of its two-link part over the links' length.
    """
    sk = plans[0].skeleton
    Q32 = [np.empty((len(p.heading), len(sk), 4), np.float32) for p in plans]
    ratio = [np.empty((len(p.heading), 4)) for p in plans]
    tasks = [(i, a) for i, p in enumerate(plans) for a in range(0, len(p.heading), _CHUNK)]
    levels = [gait_level(p) for p in plans]  # once a plan, not once a chunk

    def pose_chunk(task: tuple[int, int]) -> None:
        i, a = task
        p, b = plans[i], slice(a, a + _CHUNK)
        part = {
            "heading": p.heading[b],
            "lean": p.lean[b],
            "phase": p.timeline.phase[b],
            "spine": p.spine_yaw[b],
            "head": p.head_turn[b],
            "tail": p.tail_yaw[b],
            "size": np.full(len(p.heading[b]), p.skeleton.size),
            "target": p.feet.position[b],
            "fold": np.sin(np.pi * p.feet.swing[b]) ** 2,
            "root_pos": root_position(p, b),
            "level": levels[i][b],
            "flex": p.flex[b],
        }
        Q32[i][b], ratio[i][b] = _pose_arrays(part, sk)

    if len(tasks) > 1:
        with ThreadPoolExecutor(max_workers=min(len(tasks), os.cpu_count() or 1)) as pool:
            list(pool.map(pose_chunk, tasks))
    else:
        pose_chunk(tasks[0])
    return Q32, ratio


def _pose_arrays(
    x: dict[str, NDArray[np.float64]], sk: Skeleton
) -> tuple[NDArray[np.float32], NDArray[np.float64]]:
    """Pose a block of frames: local rotations (N, J, 4) and reach ratios (N, 4)."""
    heading, lean, phase = x["heading"], x["lean"], x["phase"]
    spine, head, tail, size = x["spine"], x["head"], x["tail"], x["size"]
    target, fold, root_pos = x["target"], x["fold"], x["root_pos"]
    # Dogs of different sizes share the pose: geometry is size-1 and scaled.
    N, J = len(heading), len(sk)
    idx = sk.index

    Q = np.zeros((N, J, 4))
    Q[..., 3] = 1.0
    Q[:, idx("root")] = qmul(qaxis(2, heading), qaxis(0, -lean))
    # The spine flexes (+: back rounded, both ends down) and extends with a bounding
    # stride, the girdles following; the legs below reach from where they are.
    flex = x["flex"]
    yaw = (spine[:, 0] - heading, spine[:, 1] - spine[:, 0], spine[:, 2] - heading,
           spine[:, 3] - spine[:, 2])  # fmt: skip
    for name, z, share in zip(("spine_front", "chest", "spine_rear", "pelvis"), yaw,
                              (0.6, 0.4, -0.6, -0.4), strict=True):  # fmt: skip
        # Walks and trots do not flex: skip the product (a quarter of the torso's cost).
        Q[:, idx(name)] = qmul(qaxis(2, z), qaxis(1, share * flex)) if flex.any() else qaxis(2, z)
    nod = 0.03 * np.sin(4 * np.pi * phase) * x["level"]
    Q[:, idx("neck1")] = qmul(qaxis(2, NECK_SHARE[0] * head), qaxis(1, nod))
    Q[:, idx("neck2")] = qaxis(2, NECK_SHARE[1] * head)
    Q[:, idx("head")] = qmul(qaxis(2, NECK_SHARE[2] * head), qaxis(1, -nod))
    prev = spine[:, 3]
    for k in range(4):
        wag = TAIL_WAG[k] * np.sin(2 * np.pi * phase - 0.7 * k)
        Q[:, idx(f"tail{k + 1}")] = qmul(qaxis(2, tail[:, k] - prev + wag), qaxis(1, TAIL_PITCH[k]))
        prev = tail[:, k]
    Q = _f32(Q)

    # Girdle world frames by forward kinematics of the (rounded) spine.
    girdle = ("root", "spine_front", "chest", "spine_rear", "pelvis")
    Rg = matrices_from_quaternions(Q[:, [idx(n) for n in girdle]])
    R = {n: Rg[:, k] for k, n in enumerate(girdle)}
    off = sk.offsets / sk.size  # size-1 offsets; scaled per frame below
    s3 = size[:, None]
    W_mid = R["root"]  # spine_mid's local rotation is the identity
    p_mid = root_pos + s3 * (W_mid @ off[idx("spine_mid")])
    W_sf = W_mid @ R["spine_front"]
    p_sf = p_mid + s3 * (W_mid @ off[idx("spine_front")])
    W_ch = W_sf @ R["chest"]
    p_ch = p_sf + s3 * (W_sf @ off[idx("chest")])
    W_sr = W_mid @ R["spine_rear"]
    p_sr = p_mid + s3 * (W_mid @ off[idx("spine_rear")])
    W_pe = W_sr @ R["pelvis"]
    p_pe = p_sr + s3 * (W_sr @ off[idx("pelvis")])
    q_ch = qmul(qmul(Q[:, idx("root")], Q[:, idx("spine_front")]), Q[:, idx("chest")])
    q_pe = qmul(qmul(Q[:, idx("root")], Q[:, idx("spine_rear")]), Q[:, idx("pelvis")])

    ratio = np.empty((N, 4))
    for li, leg in enumerate(LEGS):
        fore = leg[1] == "F"
        W, p, qg = (W_ch, p_ch, q_ch) if fore else (W_pe, p_pe, q_pe)
        first = f"{leg}_scapula" if fore else f"{leg}_femur"
        attach = p + s3 * (W @ off[idx(first)])
        d = np.einsum("nji,nj->ni", W, target[:, li] - attach) / s3
        sol = fore_leg_ik(d, fold[:, li]) if fore else hind_leg_ik(d)
        ratio[:, li] = sol.extension
        th = sol.theta
        bones = (
            ("scapula", "humerus", "radius", "metacarpus")
            if fore
            else ("femur", "tibia", "metatarsus")
        )
        Q[:, idx(f"{leg}_{bones[0]}")] = qmul(qaxis(0, sol.alpha), qaxis(1, -th[:, 0]))
        for b in range(1, len(bones)):
            Q[:, idx(f"{leg}_{bones[b]}")] = qaxis(1, -(th[:, b] - th[:, b - 1]))
        # Keep the paw level with the girdle's heading, whatever the lean.
        q_last = qmul(qmul(qg, qaxis(0, sol.alpha)), qaxis(1, -th[:, -1]))
        yaw = np.arctan2(W[:, 1, 0], W[:, 0, 0])
        q_last_inv = q_last * np.array([-1.0, -1.0, -1.0, 1.0])
        Q[:, idx(f"{leg}_paw")] = qmul(q_last_inv, qaxis(2, yaw))

    return Q.astype(np.float32), ratio


def gait_level(plan: Plan) -> NDArray[np.float64]:
    """Body speed over top speed, (F,): the bob and nod fade as the dog slows and stands."""
    return _level(plan.timeline.speed)


def root_position(plan: Plan, frames: slice = slice(None)) -> NDArray[np.float64]:
    """World root position of ``frames``: on the path, raised by the bob or flight, (F, 3)."""
    return np.column_stack([plan.position[frames], plan.height[frames]])


def check_reach(plan: Plan, ratio: NDArray[np.float64]) -> None:
    """Raise :class:`ReachError` if any leg's reach ratio (F, 4) is beyond its limit.

    The message names the segment, its radius, the speed and the limit that
    is broken (the dog's minimum turning radius or its fastest speed).
    """
    bend = np.abs(spine_bend(plan)).max(axis=1)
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
        label = plan.path.labels[int(plan.segment[f])]
        raise ReachError(
            f"speed {V:.3g} m/s on {label} is too fast for a {gait.name} of this dog "
            f"(size {size:g}): {need}; its fastest {gait.name} is {v_max:.2g} m/s"
        )
    # Fast enough for a straight line: blame the tightest arc near the frame.
    near = plan.path.evaluate(plan.timeline.s[f] + np.linspace(-size, size, 101)).segment
    j = int(near[np.argmax(np.abs(plan.path.curvature[near]))])
    r_min = min_turning_radius(size, gait, V)
    raise ReachError(
        f"radius {plan.path.radius[j]:.3g} m on {plan.path.labels[j]} is below this dog's "
        f"minimum turning radius {r_min:.2g} m at {V:.3g} m/s ({gait.name}, size {size:g}): "
        f"{need}"
    )


def spine_bend(plan: Plan) -> NDArray[np.float64]:
    """Lateral bend (local yaw) of spine_front, chest, spine_rear, pelvis, (F, 4), radians."""
    y = plan.spine_yaw
    return np.column_stack(
        [y[:, 0] - plan.heading, y[:, 1] - y[:, 0], y[:, 2] - plan.heading, y[:, 3] - y[:, 2]]
    )


def leg_extension(plan: Plan) -> NDArray[np.float64]:
    """Reach ratio of every leg on every frame, shape (F, 4) (> MAX_EXTENSION: unreachable)."""
    return _pose([plan])[1][0]


def _circle_path(radius: float) -> Path:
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


def _line_path(length: float) -> Path:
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
    Q, ratio = _pose([plan])
    if not spine_ok or ratio[0].max() > MAX_EXTENSION:
        return False
    from quadwalk.metrics import joint_angles

    excess = limit_violations(joint_angles(_animation(plan, Q[0], {})))
    return max(excess.values()) <= 0.0


def min_turning_radius(size: float, gait: Gait, speed: float) -> float:
    """Smallest steady turning radius this dog can walk at ``speed``, metres (bisection)."""
    lo, hi = 0.02 * size, 20.0 * size
    if not _reachable(_circle_path(hi), size, gait, speed):
        return float("inf")
    for _ in range(14):
        mid = np.sqrt(lo * hi)
        if _reachable(_circle_path(mid), size, gait, speed):
            hi = mid
        else:
            lo = mid
    return float(hi)


def max_arc_speed(radius: float, size: float, gait: Gait | str, top: float) -> float:
    """Fastest speed (<= ``top``) at which this dog keeps to a steady circle of ``radius``
    metres in ``gait`` (``auto``: the gait its speed chooses) within reach, spine bend and
    joint limits, m/s (bisection)."""
    circle = _circle_path(radius)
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
                limit[r] = 0.95 * max_arc_speed(r, size, gait, min(1.06 * top, lean_cap))
            if limit[r] < top:
                # The lean is smoothed over a window and the dog is a body long: hold the
                # arc's speed that far beyond both of its ends.
                margin = 0.6 * size + 0.5 * LEAN_RAMP_TIME * top
                arcs.append((s0 - margin, s1 + margin, limit[r]))
    return eased(V, arcs)


def max_speed(size: float, gait: Gait) -> float:
    """Fastest straight-line speed this dog's legs reach in ``gait``, m/s (bisection)."""
    slowest = float(np.sqrt(gait.min_froude * G * HIP_HEIGHT * size)) * 1.001
    lo, hi = max(0.05, slowest), 12.0
    line = _line_path(6.0 * size)
    for _ in range(14):
        mid = 0.5 * (lo + hi)
        if _reachable(line, size, gait, mid):
            lo = mid
        else:
            hi = mid
    return float(lo)


def _animation(plan: Plan, Q: NDArray[np.float32], meta: dict[str, Any]) -> Animation:
    tl = plan.timeline
    path_json = ""
    if plan.graph is not None:
        import json

        path_json = json.dumps(path_graph_to_dict(plan.graph))
    return Animation(
        skeleton=plan.skeleton,
        fps=tl.fps,
        time=tl.time,
        s=tl.s,
        curvature=plan.curvature,
        lean=plan.lean,
        speed=tl.speed,
        phase=tl.phase,
        segment=plan.segment.astype(np.int32),
        segment_labels=plan.path.labels,
        root_position=root_position(plan),
        joint_rotation=Q,
        foot_position=plan.feet.position,
        contact=plan.feet.contact,
        duty_factor=float(tl.duty[0]),
        phase_offsets=np.asarray(
            plan.gait.phase_offsets
            if isinstance(plan.gait, Gait)
            else (tl.phase[0] - plan.feet.leg_phase[0]) % 1.0,
            dtype=float,
        ),
        gait=plan.gait if isinstance(plan.gait, str) else plan.gait.name,
        gait_names=tl.track.names,
        gait_index=tl.gait_index.astype(np.int8),
        frame_duty=tl.duty,
        frame_offsets=tl.phase[:, None] - plan.feet.leg_phase,
        path_json=path_json,
        meta=meta,
    )


def walk(
    graph: PathGraph | Path,
    *,
    speed: float | Sequence[tuple[float, float]] | Callable[[np.ndarray], np.ndarray] = 1.0,
    gait: str | Gait = "auto",
    fps: float = 60.0,
    laps: float = 1.0,
    size: float = 1.0,
    start_stop: bool | None = None,
    budget: Budget | None = None,
    ease_arcs: bool = False,
) -> Animation:
    """Make one dog walk a path graph.

    Parameters
    ----------
    graph : PathGraph or Path
    speed : float, list of (s, V) knots, TimeProfile, or callable V(s)
        Body speed, m/s; a profile in arc length (metres : m/s) or in time
        (:class:`~quadwalk.gait.speed.TimeProfile`). Changes of speed beyond
        what a dog can do (0.6 g) are refused, naming the knots.
    gait : "auto", one of :data:`~quadwalk.gait.patterns.GAITS`, or a Gait
        ``auto`` (the default) chooses walk, trot, canter or gallop along
        the walk by speed (:mod:`quadwalk.gait.select`).
    fps : float
        Frames per second.
    laps : float
        Closed graphs: how many times round.
    size : float
        Dog size, 1 = Labrador (withers 0.57 m).
    start_stop : bool or None
        Start standing, speed up, slow down and stand at the end of the path;
        the default does so for open paths (closed loops run continuously).
    budget : Budget or None
        Frames and memory the walk may take (:mod:`quadwalk.budget`); default
        ``Budget.from_env()``: 1e6 frames / 2 GB unless ``QUADWALK_MAX_FRAMES``
        or ``QUADWALK_MAX_MEMORY`` say otherwise.
    ease_arcs : bool
        Take an arc too tight for the asked speed at the fastest speed the
        dog can, slowing before it and speeding up after it
        (:func:`~quadwalk.gait.speed.eased`), instead of refusing the path.

    Raises
    ------
    InputError
        Bad parameters (fps outside 1..1000, size outside 0.05..20, ...);
        :class:`~quadwalk.budget.BudgetError` when the walk would exceed the
        budget, and :class:`ReachError` when the path is too tight or the
        speed too high for the dog's legs, before anything is generated.
    """
    return walk_many(
        [
            {
                "graph": graph,
                "speed": speed,
                "gait": gait,
                "fps": fps,
                "laps": laps,
                "size": size,
                "start_stop": start_stop,
                "ease_arcs": ease_arcs,
            }
        ],
        budget=budget,
    )[0]


def walk_many(dogs: Sequence[dict[str, Any]], *, budget: Budget | None = None) -> list[Animation]:
    """Make a batch of dogs walk, posing all their frames in one array pass.

    Parameters
    ----------
    dogs : sequence of dict
        Each with ``graph`` (PathGraph or Path) and optionally ``speed``,
        ``gait``, ``fps``, ``laps``, ``size``, ``start_stop``, ``ease_arcs`` as
        for :func:`walk`.
    budget : Budget or None
        As for :func:`walk`, for all the dogs together (they are posed at once).
    """
    budget = resolve(budget)
    specs = []
    for i, d in enumerate(dogs):
        g = d["graph"]
        path = build_path(g) if isinstance(g, PathGraph) else g
        try:
            speed = d.get("speed", 1.0)
            if d.get("ease_arcs"):
                speed = eased_for_arcs(
                    path, speed, d.get("gait", "auto"), d.get("size", 1.0), d.get("laps", 1.0)
                )
            spec = walk_spec(
                path,
                speed=speed,
                gait=d.get("gait", "auto"),
                fps=d.get("fps", 60.0),
                laps=d.get("laps", 1.0),
                size=d.get("size", 1.0),
                start_stop=d.get("start_stop"),
                budget=budget,
            )
        except InputError as e:
            raise type(e)(f"dog {i + 1}: {e}" if len(dogs) > 1 else str(e)) from None
        specs.append((g, path, spec))
    if len(specs) > 1:
        budget.check(
            f"{len(specs)} dogs",
            sum(sp.frames for _, _, sp in specs),
            sum(sp.memory for _, _, sp in specs),
            "together",
            verb="the walks would be",
        )
    plans = []
    for i, (g, path, spec) in enumerate(specs):
        try:
            plans.append(plan_walk(path, spec, g if isinstance(g, PathGraph) else None))
        except InputError as e:
            raise type(e)(f"dog {i + 1}: {e}" if len(dogs) > 1 else str(e)) from None
    # Reach is checked on the same batch pose that generates the motion, and
    # nothing is returned when any dog fails it.
    Qs, ratios = _pose(plans)
    for i, (plan, ratio) in enumerate(zip(plans, ratios, strict=True)):
        try:
            check_reach(plan, ratio)
        except ReachError as e:
            raise ReachError(f"dog {i + 1}: {e}" if len(dogs) > 1 else str(e)) from None
    return [_animation(p, Q, {"size": p.skeleton.size}) for p, Q in zip(plans, Qs, strict=True)]
