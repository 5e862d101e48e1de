"""Driving a rig along a path: its proportions, the walk planned for them, IK on its own chains.

:func:`measure` takes hip and shoulder height and width, leg chain lengths
and the rest foot contact points from the rest pose; :func:`drive` plans the
walk for them (timeline and Froude-scaled strides by the rig's hip height,
footholds under its own feet, clearance in proportion; the planner of
:func:`quadwalk.animate.plan_walk`), then poses every frame at once:

* the root bone rides the path at its own arc length, with the lean of
  eq. 5 (a roll about the ground line) and the body's bob;
* every spine bone takes the path's heading at its own arc length, so the
  spine follows the curve and the forelegs enter a turn first; the neck and
  head turn toward a point ahead on the path (the head leads); the tail
  trails with a lag and wags;
* each leg is solved in its parent bone's frame: every joint keeps the sign
  of its rest bend and all bends scale by one common factor (the redundant
  degrees of freedom of a three- or four-segment leg follow the rest pose's
  ratios, from plantigrade to unguligrade), found by bisection so that the
  foot reaches its target exactly; the chain then swings and abducts onto
  the target keeping its plane as upright as the body. The foot (last) bone
  keeps its rest attitude, turned to the path's heading at its foothold for
  the whole stance, so its contact point — the point that stands — is the IK
  target itself and the whole foot stays still in stance.

A leg's bends stay between :data:`FOLD_MIN` and its ``fold_max`` times the
rest bends (the rig's joint limits); a target beyond them is refused before
anything is written, naming the rig's own speed or turning limit.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from quadwalk.animate import HEAD_AIM, TAIL_LAG, Plan, plan_walk
from quadwalk.body.skeleton import LEGS, Proportions
from quadwalk.body.torso import wrap_angle
from quadwalk.body.transforms import quaternions_from_matrices, rot_x, rot_y, rot_z
from quadwalk.budget import Budget
from quadwalk.errors import InputError
from quadwalk.path.graph import PathGraph, build_path
from quadwalk.path.segments import Path
from quadwalk.rig.chains import LEG_NAMES, Chains, Leg
from quadwalk.rig.skeleton import Rig, compose
from quadwalk.walkspec import HIP_HEIGHT, ReachError, walk_spec

#: Least share of its rest bends a leg keeps (it never straightens fully or overextends).
FOLD_MIN = 0.05
#: Most share of its rest bends a leg takes, capped so no joint folds past 165 degrees.
FOLD_MAX = 3.0
_FOLD_CAP = np.radians(165.0)
#: A last leg segment flatter than this at rest is a sole (plantigrade), part of the foot.
SOLE_SLOPE = np.radians(30.0)
#: Peak swing height over hip height (the Labrador's 0.06 m over 0.37 m).
CLEARANCE_SHARE = 0.06 / HIP_HEIGHT
TAIL_WAG = 0.1  # radians at the tip, per stride
NOD = 0.03  # head nod, radians (the default dog's)
#: The trunk walks this share of the hip height lower than the rest pose stands,
#: so legs modelled straight-ish at rest have room to reach fore and aft.
STANCE_DROP = 0.04
#: The most it sinks to let the legs reach a long stride (a crouch beyond looks wrong).
MAX_DROP = 0.15
DROP_HOLD = 0.25  # seconds the body holds a lower height around a long step
_BISECT = 48
#: Peak bytes per frame and bone of posing (world rotations and positions, quaternions).
BYTES_PER_FRAME_BONE = 200
_BENT = 1.0  # radians of rest bends (summed) from which a leg folds by its own alone

# Bends (radians, about the body's left axis, + turns the next bone backward)
# given to a leg whose rest pose is nearly straight, by segment count.
_DEFAULT_BENDS = {
    ("H", 2): (0.0, 0.6),
    ("H", 3): (0.0, 0.8, -0.8),
    ("H", 4): (0.0, 0.4, 0.8, -0.8),
    ("F", 2): (0.0, -0.5),
    ("F", 3): (0.0, -0.5, 0.3),
    ("F", 4): (0.0, 0.8, -0.6, 0.3),
}


@dataclass(frozen=True, eq=False)
class LegModel:
    """One leg's rest geometry in quadwalk's world (see :func:`leg_model`)."""

    leg: Leg
    segments: NDArray[np.float64]  # (n, 3) rest joint-to-joint vectors, top to foot
    rest_bend: NDArray[np.float64]  # (n,) signed rest bend at each joint (first 0)
    bend: NDArray[np.float64]  # (n,) the bends the fold factor scales
    fold_max: float
    length: float  # sum of segment lengths, metres
    #: Bones of the rigid foot (the last bone, and a flat sole before it): they keep
    #: their rest attitude turned to the foothold's heading; the IK ends at the first.
    foot: tuple[int, ...] = ()
    #: The contact point minus the IK's end (the foot's first head), rest world, (3,).
    sole: NDArray[np.float64] = field(default_factory=lambda: np.zeros(3))

    def reach(self, fold: NDArray[np.float64]) -> NDArray[np.float64]:
        """Top-to-foot vectors in the rest frame at fold factors ``fold`` (...,) -> (..., 3)."""
        phi = np.cumsum(fold[..., None] * self.bend - self.rest_bend, axis=-1)
        c, s = np.cos(phi), np.sin(phi)
        x, y, z = self.segments.T
        return np.stack(
            [np.sum(c * x + s * z, -1), np.broadcast_to(np.sum(y), c.shape[:-1]),
             np.sum(c * z - s * x, -1)],
            axis=-1,
        )  # fmt: skip


def _bends(seg: NDArray[np.float64]) -> NDArray[np.float64]:
    """Signed angles from each segment to the next about +y (the body's left)."""
    a, b = seg[:-1], seg[1:]
    # Rotation about +y takes (x, z) toward (x cos + z sin, z cos - x sin).
    cross = a[:, 2] * b[:, 0] - a[:, 0] * b[:, 2]
    dot = a[:, 0] * b[:, 0] + a[:, 2] * b[:, 2]
    return np.concatenate([[0.0], np.arctan2(cross, dot)])


def leg_model(rig: Rig, leg: Leg) -> LegModel:
    """Segments, rest bends and fold range of a leg.

    A plantigrade sole (a last segment within :data:`SOLE_SLOPE` of the ground at
    rest, ankle to ball) joins the rigid foot, so the heel never swings into the
    ground; a leg keeps at least two IK segments.
    """
    pos = rig.rest_positions[list(leg.bones)]
    seg = np.diff(pos, axis=0)
    n_ik = len(seg)
    while n_ik > 2:
        d = seg[n_ik - 1]
        if abs(d[2]) > np.tan(SOLE_SLOPE) * float(np.hypot(d[0], d[1])):
            break
        n_ik -= 1
    sole = pos[-1] - pos[n_ik]
    seg = seg[:n_ik]
    rest = _bends(seg)
    n = len(seg)
    # A leg modelled nearly straight cannot fold by scaling its own small bends:
    # blend in a typical quadruped's (stifle forward, hock and elbow back).
    pattern = np.resize(np.array(_DEFAULT_BENDS[(leg.name[1], min(max(n, 2), 4))]), n)
    pattern[0] = 0.0
    weight = max(0.0, 1.0 - float(np.sum(np.abs(rest))) / _BENT)
    bend = rest + weight * pattern
    nz = np.abs(bend) > 1e-6
    cap = float(np.min(_FOLD_CAP / np.abs(bend[nz]))) if np.any(nz) else FOLD_MAX
    length = float(np.sum(np.linalg.norm(seg, axis=1)))
    foot = tuple(leg.bones[n_ik:])
    return LegModel(leg, seg, rest, bend, min(FOLD_MAX, cap), length, foot, sole)


@dataclass(frozen=True, eq=False)
class RigGeometry:
    """What :func:`drive` measures of a rig (quadwalk world, metres)."""

    proportions: Proportions
    centre: NDArray[np.float64]  # (2,) body centre over the ground at rest
    contact: NDArray[np.float64]  # (4, 3) rest foot contact points
    legs: tuple[LegModel, ...]


def measure(rig: Rig, chains: Chains) -> RigGeometry:
    """Hip and shoulder height and width, leg lengths and foot contact points at rest."""
    pos = rig.rest_positions
    tops = pos[[leg.top for leg in chains.legs]]
    contact = pos[[leg.foot for leg in chains.legs]]
    ground = contact[:, 2]
    centre = np.array([tops[:, 0].mean(), tops[:, 1].mean()])
    hip_h = float(np.mean(tops[2:, 2] - ground[2:]))
    sh_h = float(np.mean(tops[:2, 2] - ground[:2]))
    if hip_h <= 0 or sh_h <= 0:
        raise InputError(
            f"{rig.source}: the legs do not stand on the ground at rest (hip height "
            f"{hip_h:.3g} m, shoulder height {sh_h:.3g} m); is the rig upright?"
        )
    models = tuple(leg_model(rig, leg) for leg in chains.legs)
    if tops[0, 0] <= tops[2, 0]:
        raise InputError(f"{rig.source}: the fore legs are not ahead of the hind legs")
    prop = Proportions(
        hip_height=hip_h,
        shoulder_height=sh_h,
        hip_width=float(abs(tops[2, 1] - tops[3, 1])),
        shoulder_width=float(abs(tops[0, 1] - tops[1, 1])),
        footprint_x=contact[:, 0] - centre[0],
        footprint_y=contact[:, 1] - centre[1],
        fore_length=float(np.mean([m.length for m in models[:2]])),
        hind_length=float(np.mean([m.length for m in models[2:]])),
        clearance=CLEARANCE_SHARE * hip_h,
    )
    return RigGeometry(prop, centre, contact, models)


@dataclass(frozen=True, eq=False)
class RigMotion:
    """A rig driven along a path: F frames of B bones.

    Attributes
    ----------
    rig, chains : the rig and its chains
    time : array, shape (F,)
        Seconds from the start.
    local_rotation : array, shape (F, B, 4)
        Every bone's rotation (x, y, z, w) in its parent bone's frame, the
        file's own convention (a root bone: in the root space).
    root_translation : array, shape (F, 3)
        The root bone's translation in the root space (file units).
    contact : array of bool, shape (F, 4)
        Foot down, LF RF LH RH.
    foot_target : array, shape (F, 4, 3)
        Foot contact points in the file's world frame.
    foot_world : array, shape (F, 4, 3)
        The same in quadwalk's world (z up).
    fold : array, shape (F, 4)
        Each leg's fold factor (share of its rest bends).
    plan : Plan
        The walk plan (timeline, path samples, footholds).
    geometry : RigGeometry
    """

    rig: Rig
    chains: Chains
    time: NDArray[np.float64]
    local_rotation: NDArray[np.float64]
    root_translation: NDArray[np.float64]
    contact: NDArray[np.bool_]
    foot_target: NDArray[np.float64]
    foot_world: NDArray[np.float64]
    fold: NDArray[np.float64]
    plan: Plan
    geometry: RigGeometry

    @property
    def fps(self) -> float:
        """Frames per second."""
        return float(self.plan.timeline.fps)


def world_transforms(
    rig: Rig, local_rotation: NDArray[np.float64], root_translation: NDArray[np.float64]
) -> NDArray[np.float64]:
    """Forward kinematics in quadwalk's world as the file places it (``rig.placed``):
    (F, B, 4) rotations and (F, 3) root translation -> (F, B, 4, 4) bone transforms."""
    F, B = local_rotation.shape[:2]
    t = np.broadcast_to(rig.rest_translation, (F, B, 3)).copy()
    roots = rig.parents < 0
    t[:, roots] = root_translation[:, None]
    L = compose(t, local_rotation, np.broadcast_to(rig.rest_scale, (F, B, 3)))
    W = np.empty_like(L)
    for b, p in enumerate(rig.parents):
        W[:, b] = (rig.placed if p < 0 else W[:, p]) @ L[:, b]
    return W


def _unit_rotation(A: NDArray[np.float64]) -> NDArray[np.float64]:
    return A / np.linalg.norm(A, axis=-2, keepdims=True)


def _frame(u: NDArray[np.float64], n0: NDArray[np.float64]) -> NDArray[np.float64]:
    """Orthonormal frames (..., 3, 3) with columns u, n0 made perpendicular to u, u x n."""
    n = n0 - np.sum(n0 * u, -1, keepdims=True) * u
    n /= np.linalg.norm(n, axis=-1, keepdims=True)
    return np.stack([u, n, np.cross(u, n)], axis=-1)


def solve_leg(
    model: LegModel, v: NDArray[np.float64]
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.bool_]]:
    """Fold factor and swing for top-to-foot vectors ``v`` (F, 3) in the leg parent's
    rest frame: (fold (F,), swing rotations (F, 3, 3), reachable (F,))."""
    d = np.linalg.norm(v, axis=-1)
    lo = np.full(len(v), FOLD_MIN)
    hi = np.full(len(v), model.fold_max)
    d_lo = np.linalg.norm(model.reach(lo[:1]), axis=-1)[0]
    d_hi = np.linalg.norm(model.reach(hi[:1]), axis=-1)[0]
    ok = (d <= d_lo * (1 + 1e-9)) & (d >= d_hi * (1 - 1e-9))
    # More fold, a shorter leg: bisect on the fold factor.
    for _ in range(_BISECT):
        mid = 0.5 * (lo + hi)
        longer = np.linalg.norm(model.reach(mid), axis=-1) > d
        lo = np.where(longer, mid, lo)
        hi = np.where(longer, hi, mid)
    fold = 0.5 * (lo + hi)
    P = model.reach(fold)
    left = np.array([0.0, 1.0, 0.0])
    u = P / np.linalg.norm(P, axis=-1, keepdims=True)
    w = v / np.maximum(d, 1e-12)[:, None]
    swing = _frame(w, left) @ np.swapaxes(_frame(u, left), -1, -2)
    return fold, swing, ok


def _heading(path: Path, s: NDArray[np.float64]) -> NDArray[np.float64]:
    return path.evaluate(s, extend=True).heading


def drive(
    rig: Rig,
    chains: Chains,
    path_graph_or_path: PathGraph | Path | str | os.PathLike[str],
    *,
    speed: Any = 1.0,
    gait: str = "auto",
    fps: float = 60.0,
    laps: float = 1.0,
    start_stop: bool | None = None,
    budget: Budget | None = None,
    names: dict[str, str] | None = None,
    ease_arcs: bool = False,
) -> RigMotion:
    """Walk ``rig`` along a path graph, planned for its own proportions.

    Parameters
    ----------
    rig, chains : from :func:`~quadwalk.rig.gltf.read_rig` and
        :func:`~quadwalk.rig.chains.find_chains`
    path_graph_or_path : PathGraph, Path, or the path of a path graph JSON file
    speed, gait, fps, laps, start_stop, budget
        As for :func:`quadwalk.animate.walk`; speeds and gaits are
        Froude-scaled by the rig's hip height.
    names : dict
        How messages call the arguments (command-line names).
    ease_arcs : bool
        Take every arc this rig cannot take at the asked speed as fast as its
        legs can, slowing before it and speeding up after it
        (:func:`quadwalk.rig.limits.eased_for_arcs`), instead of refusing.

    Raises
    ------
    InputError, ReachError
        Bad arguments, or a walk beyond this rig's legs (too fast, a turn
        too tight), naming the rig's own limit; nothing is made.
    """
    path = path_graph_or_path
    if isinstance(path, str | os.PathLike):
        from quadwalk.path.io import load_path_graph

        path = load_path_graph(path)
    graph = None
    if isinstance(path, PathGraph):
        graph, path = path, build_path(path)
    geo = measure(rig, chains)
    if ease_arcs:
        from quadwalk.rig.limits import eased_for_arcs

        speed = eased_for_arcs(rig, chains, path, speed, gait, laps)
    spec = walk_spec(
        path,
        speed=speed,
        gait=gait,
        fps=fps,
        laps=laps,
        size=geo.proportions.size,
        start_stop=start_stop,
        budget=budget,
        names=names,
        refuse_too_fast=False,
    )
    # The dog's estimate knows its 27 joints; a rig's pose arrays grow with its bones.
    driven = len(chains.trunk) + len(chains.spine) + len(chains.neck) + len(chains.tail)
    driven += sum(len(leg.bones) for leg in chains.legs)
    memory = spec.memory + spec.frames * (BYTES_PER_FRAME_BONE * len(rig) + 144 * driven)
    spec.budget.check(spec.blame, spec.frames, memory, spec.detail)
    plan = plan_walk(path, spec, graph, proportions=geo.proportions)
    try:
        return pose(rig, chains, geo, plan)
    except LegReachError as e:
        _refuse(rig, chains, geo, plan, e.leg, e.frame, e.far)
        raise  # not reached: _refuse raises


def _refuse(
    rig: Rig, chains: Chains, geo: RigGeometry, plan: Plan, leg: int, frame: int, far: bool
) -> None:
    """Word a leg's failure to reach as the rig's own speed or turning limit."""
    from quadwalk.rig.limits import max_speed, min_turning_radius

    tl = plan.timeline
    V = float(tl.speed[frame])
    g = plan.gait_at(frame)
    prop = geo.proportions
    what = (
        f"{rig.source} (hip height {prop.hip_height:.3g} m, legs {prop.fore_length:.3g} and "
        f"{prop.hind_length:.3g} m)"
    )
    v_max = max_speed(rig, chains, g)
    label = plan.path.labels[int(plan.segment[frame])]
    if V > 0.98 * v_max:
        raise ReachError(
            f"speed {V:.3g} m/s on {label} is too fast for a {g.name} of {what}; "
            f"its fastest {g.name} is {v_max:.3g} m/s"
        )
    # The tightest arc within a second either side: the body is long, the turn
    # reaches the legs before and after the arc itself.
    near = slice(max(0, frame - int(tl.fps)), frame + int(tl.fps) + 1)
    k = np.abs(plan.curvature[near])
    if np.any(k > 1e-9):
        i = int(np.argmax(k))
        label = plan.path.labels[int(plan.segment[near][i])]
        r_min = min_turning_radius(rig, chains, g, V)
        if 1 / k[i] < r_min:
            raise ReachError(
                f"radius {1 / k[i]:.3g} m on {label} is below the minimum turning radius "
                f"{r_min:.3g} m of {what} at {V:.3g} m/s ({g.name})"
            )
        # A steady circle of this radius is fine: the change of curve is not.
        raise ReachError(
            f"at {V:.3g} m/s near {label} (radius {1 / k[i]:.3g} m) the "
            f"{LEG_NAMES[LEGS[leg]]} leg of {what} would {'stretch' if far else 'fold'} "
            f"beyond its reach where the path changes curve; slow down there (its fastest "
            f"{g.name} is {v_max:.3g} m/s on a line, its tightest steady turn at {V:.3g} m/s "
            f"a radius of {r_min:.3g} m)"
        )
    how = "stretch" if far else "fold"
    raise ReachError(
        f"at {V:.3g} m/s on {label} the {LEG_NAMES[LEGS[leg]]} leg of {what} would {how} "
        f"beyond its reach ({g.name}; its fastest {g.name} is {v_max:.3g} m/s)"
    )


def leg_targets(
    rig: Rig, geo: RigGeometry, plan: Plan
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Foot contact targets (F, 4, 3) and foot bone yaws (F, 4) in quadwalk's world.

    A foot keeps the path's heading at its foothold for the whole stance (the
    whole foot stands still, not only its contact point) and turns to the next
    foothold's over the swing, on the same minimum-jerk curve as its position.
    """
    from quadwalk.gait.schedule import min_jerk

    feet = plan.feet
    target = feet.position.copy()
    target[..., 2] += geo.contact[:, 2]
    yaw = np.empty(feet.contact.shape)
    for leg in range(4):
        held = plan.path.evaluate(feet.foothold_s[leg], extend=True).heading
        assert feet.leg_phase is not None
        i = np.floor(feet.leg_phase[:, leg]).astype(np.intp) - feet.first_step[leg]
        i = np.clip(i, 0, len(held) - 2)
        a, b = held[i], held[i + 1]
        yaw[:, leg] = a + min_jerk(feet.swing[:, leg]) * wrap_angle(b - a)
    return target, yaw


def pose(
    rig: Rig,
    chains: Chains,
    geo: RigGeometry,
    plan: Plan,
) -> RigMotion:
    """Every frame's bone rotations for a planned walk (see the module docstring).

    Raises :class:`LegReachError` (leg, frame) when a foot target is beyond its leg.
    """
    tl = plan.timeline
    path = plan.path
    F, B = len(tl.s), len(rig)
    s = tl.s
    lean = plan.lean
    rest = rig.rest_world
    R0 = _unit_rotation(rest[:, :3, :3])
    pos0 = rest[:, :3, 3]
    scale0 = np.linalg.norm(rest[:, :3, :3], axis=-2)
    if np.any(np.abs(scale0 / scale0[:, :1] - 1.0) > 1e-4):
        bad = int(np.argmax(np.max(np.abs(scale0 / scale0[:, :1] - 1.0), axis=1)))
        raise InputError(f"{rig.source}: bone {rig.names[bad]} has a non-uniform scale")
    cx, cy = geo.centre
    Rlean = rot_x(lean)

    # Desired world rotations of the axial bones.
    want: dict[int, NDArray[np.float64]] = {}
    axial = list(chains.trunk) + list(chains.spine)
    # The bounding gaits' spine flex (+: back rounded): each bone pitches in
    # proportion to how far ahead of (+) or behind (-) the body centre it is.
    half = 0.5 * float(pos0[chains.legs[0].top, 0] - pos0[chains.legs[2].top, 0])
    for i, b in enumerate(axial):
        nxt = axial[i + 1] if i + 1 < len(axial) else (chains.neck[0] if chains.neck else b)
        x = 0.5 * (pos0[b, 0] + pos0[nxt, 0])
        R = rot_z(_heading(path, s + x - cx)) @ Rlean
        if np.any(plan.flex):
            R = R @ rot_y(plan.flex * float(np.clip((x - cx) / half, -1.0, 1.0)))
        want[b] = R @ R0[b]
    chest = chains.spine[-1]
    x_chest = 0.5 * (pos0[chest, 0] + pos0[chains.neck[0] if chains.neck else chest, 0])
    chest_yaw = _heading(path, s + x_chest - cx)
    if chains.neck:
        x_head = float(pos0[chains.neck[-1], 0]) - cx
        aim_at = HEAD_AIM * geo.proportions.size
        pts = path.evaluate(s[:, None] + np.array([x_head, x_head + aim_at]), extend=True).position
        aim = pts[:, 1] - pts[:, 0]
        turn = wrap_angle(np.arctan2(aim[:, 1], aim[:, 0]) - chest_yaw)
        n = len(chains.neck)
        # The head nods twice a stride (fading out when the body stands): the neck's
        # base dips and its last bone pitches back, so the head stays level.
        top = float(tl.speed.max()) if len(tl.speed) else 0.0
        nod = NOD * np.sin(4 * np.pi * tl.phase) * (tl.speed / top if top > 0 else 0.0)
        for k, b in enumerate(chains.neck):
            pitch = nod * (1.0 if k == 0 else -1.0 if k == n - 1 else 0.0)
            want[b] = rot_z(chest_yaw + (k + 1) / n * turn) @ Rlean @ rot_y(pitch) @ R0[b]
    if chains.tail:
        n = len(chains.tail)
        wag = TAIL_WAG * np.sin(2 * np.pi * tl.phase)
        for k, b in enumerate(chains.tail):
            lag = tl.speed * TAIL_LAG * (k + 1)
            yaw = _heading(path, s + pos0[b, 0] - cx - lag) + wag * (k + 1) / n
            want[b] = rot_z(yaw) @ Rlean @ R0[b]

    target, foot_yaw = leg_targets(rig, geo, plan)
    # Where each leg's IK ends: the contact point less the rigid foot's sole, turned.
    sole = np.stack([m.sole for m in geo.legs])
    effector = target - np.einsum("flij,lj->fli", rot_z(foot_yaw), sole)
    leg_at = {leg.top: i for i, leg in enumerate(chains.legs)}
    fold = np.zeros((F, 4))

    root = int(np.flatnonzero(rig.parents < 0)[0])
    if np.count_nonzero(rig.parents < 0) != 1:
        raise InputError(f"{rig.source}: the rig has several root bones; one is needed")
    d = pos0[root, 0] - cx
    at = path.evaluate(s + d, extend=True)
    z = pos0[root, 2] + plan.height
    off = np.stack([np.zeros(F), np.full(F, pos0[root, 1] - cy), z], -1)
    root_pos = np.concatenate([at.position, np.zeros((F, 1))], -1)
    root_pos += np.einsum("fij,fjk,fk->fi", rot_z(at.heading), Rlean, off)
    if root not in want:
        want[root] = rot_z(at.heading) @ Rlean @ R0[root]

    # Bone-major, so each bone's frames are contiguous for the per-bone products.
    Rw = np.empty((B, F, 3, 3))
    Pw = np.empty((B, F, 3))
    Q = np.empty((B, F, 4))
    # The root is written through ``placed``, not ``base``: the planned coordinates are
    # the path's own, which the file's world must keep (no turn back by the rig's facing).
    base_R = _unit_rotation(rig.placed[:3, :3])
    local_R0 = _unit_rotation(rig.rest_local[:, :3, :3])

    def fk(solve: bool) -> None:
        # The first pass only places the leg tops: their ancestors, no quaternions.
        todo = range(B) if solve else sorted(top_and_above)
        for b in todo:
            p = int(rig.parents[b])
            if solve and b in leg_at:
                i = leg_at[b]
                _solve_into(
                    rig, geo, i, p, Rw, Pw, R0, scale0, effector[:, i], foot_yaw[:, i], want, fold
                )
            if p < 0:
                Pw[b] = root_pos
                Rw[b] = want[b]
                if solve:
                    Q[b] = quaternions_from_matrices(base_R.T @ want[b])
                continue
            Pw[b] = Pw[p] + scale0[p, 0] * np.einsum("fij,j->fi", Rw[p], rig.rest_translation[b])
            if b in want:
                Rw[b] = want[b]
                if solve:
                    Q[b] = quaternions_from_matrices(np.swapaxes(Rw[p], -1, -2) @ want[b])
            else:
                Rw[b] = Rw[p] @ local_R0[b]
                Q[b] = rig.rest_rotation[b]

    top_and_above = {b for leg in chains.legs for b in (leg.top, *rig.ancestors(leg.top))}

    # The trunk's rotations do not depend on its height: place it once at the rest
    # height, then lower it (along its own up axis, rolled with the lean) as far as
    # the legs need to reach their targets, never less than STANCE_DROP.
    fk(solve=False)
    up = np.einsum("fij,fjk,k->fi", rot_z(at.heading), Rlean, np.array([0.0, 0.0, 1.0]))
    tops = np.swapaxes(Pw[[leg.top for leg in chains.legs]], 0, 1)
    drop = trunk_drop(geo, effector - tops, up, tl.fps)
    root_pos -= drop[:, None] * up
    fk(solve=True)
    # Root space translation: undo placed (a similarity) on the root's world position.
    inv = np.linalg.inv(rig.placed)
    root_t = root_pos @ inv[:3, :3].T + inv[:3, 3]
    world = rig.world
    assert world is not None
    return RigMotion(
        rig,
        chains,
        np.asarray(tl.time, float),
        np.ascontiguousarray(np.swapaxes(Q, 0, 1)),
        root_t,
        plan.feet.contact.copy(),
        target @ world,  # quadwalk -> file: world^T v
        target,
        fold,
        plan,
        geo,
    )


def trunk_drop(
    geo: RigGeometry, v: NDArray[np.float64], up: NDArray[np.float64], fps: float
) -> NDArray[np.float64]:
    """How far the trunk walks below its rest height, per frame, shape (F,), metres.

    ``v`` (F, 4, 3) are the legs' top-to-target vectors with the trunk at rest
    height, ``up`` (F, 3) the trunk's up axis. Each leg needs ``delta`` with
    ``|v + delta up| <= reach``; the drop is the most any leg needs (at least
    :data:`STANCE_DROP`, at most :data:`MAX_DROP` of the hip height), held for
    :data:`DROP_HOLD` seconds around each need and smoothed, so the body sinks
    ahead of a long step and rises after it instead of bobbing with every foot.
    """
    h = geo.proportions.hip_height
    reach = np.array([np.linalg.norm(m.reach(np.array([FOLD_MIN]))[0]) for m in geo.legs])
    reach *= 1.0 - 1e-6
    vu = np.einsum("fli,fi->fl", v, up)
    disc = vu**2 - np.einsum("fli,fli->fl", v, v) + reach**2
    need = -vu - np.sqrt(np.maximum(disc, 0.0))
    need = np.where(disc < 0, np.inf, need)
    d = np.clip(need.max(axis=1), STANCE_DROP * h, MAX_DROP * h)
    n = max(1, round(DROP_HOLD * fps))
    if len(d) > 1 and n > 1:
        from scipy.ndimage import maximum_filter1d, uniform_filter1d

        # A running maximum then a mean no wider than it: never below the need.
        d = uniform_filter1d(maximum_filter1d(d, 2 * n + 1, mode="nearest"), n, mode="nearest")
    return d


def _solve_into(
    rig: Rig,
    geo: RigGeometry,
    i: int,
    parent: int,
    Rw: NDArray[np.float64],
    Pw: NDArray[np.float64],
    R0: NDArray[np.float64],
    scale0: NDArray[np.float64],
    target: NDArray[np.float64],
    foot_yaw: NDArray[np.float64],
    want: dict[int, NDArray[np.float64]],
    fold: NDArray[np.float64],
) -> None:
    """IK of leg ``i`` once its parent's world transform is known: fills ``want``."""
    model = geo.legs[i]
    bones = model.leg.bones
    top = Pw[parent] + scale0[parent, 0] * np.einsum(
        "fij,j->fi", Rw[parent], rig.rest_translation[bones[0]]
    )
    rel = Rw[parent] @ R0[parent].T  # the parent's turn since rest
    v = np.einsum("fji,fj->fi", rel, target - top)
    f, swing, ok = solve_leg(model, v)
    if not np.all(ok):
        bad = int(np.argmin(ok))
        far = bool(np.linalg.norm(v[bad]) > np.linalg.norm(model.reach(np.array([1.0]))))
        raise LegReachError(i, bad, far)
    fold[:, i] = f
    phi = np.cumsum(f[:, None] * model.bend - model.rest_bend, axis=-1)
    turn = rel @ swing
    for k, b in enumerate(bones[: len(bones) - len(model.foot)]):
        want[b] = turn @ rot_y(phi[:, k]) @ R0[b]
    yaw = rot_z(foot_yaw)
    for b in model.foot:
        want[b] = yaw @ R0[b]


class LegReachError(Exception):
    """A foot target out of its leg's reach (internal: :func:`drive` words the refusal)."""

    def __init__(self, leg: int, frame: int, far: bool) -> None:
        super().__init__(leg, frame, far)
        self.leg, self.frame, self.far = leg, frame, far
