"""Posing: every joint rotation and leg reach ratio of planned walks, and their Animations.

:func:`pose` turns each :class:`~quadwalk.animate.plan.Plan`'s arrays into
joint rotations: the compiled kernels of :mod:`quadwalk.kernels` for the
torso, neck, tail, girdles and the legs' quaternions, and the leg IK of
:mod:`quadwalk.body.ik` on whole arrays between them; :func:`animation`
packs a plan and its rotations into an :class:`~quadwalk.animation.Animation`.
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

from quadwalk.animate.plan import Plan, gait_level, root_position
from quadwalk.animation import Animation
from quadwalk.body import ik
from quadwalk.body.ik import fore_leg_ik, hind_leg_ik
from quadwalk.body.skeleton import LEGS, Skeleton
from quadwalk.body.transforms import concatenate_quaternions as qmul
from quadwalk.body.transforms import matrices_from_quaternions
from quadwalk.body.transforms import quaternions_about_axis as qaxis
from quadwalk.compiled import kernels
from quadwalk.path.io import path_graph_to_dict

NECK_SHARE = (0.35, 0.35, 0.30)  # how neck1, neck2, head split the head's turn
TAIL_PITCH = (0.35, 0.10, 0.05, 0.0)  # tail carriage, radians (+ raises)
TAIL_WAG = (0.12, 0.04, 0.04, 0.04)  # wag amplitude per tail joint, radians


def _layout(sk: Skeleton) -> tuple[NDArray[np.intp], NDArray[np.intp], NDArray[np.intp]]:
    """The kernels' joint indices: the axial joints (13,), each leg's chain (4, 5)
    and the joints that stay at the identity (S,)."""
    from quadwalk.kernels import AXIAL, FORE_CHAIN, HIND_CHAIN

    axial = np.array([sk.index(n) for n in AXIAL], np.intp)
    legs = np.full((4, 5), -1, np.intp)
    for li, leg in enumerate(LEGS):
        chain = FORE_CHAIN if leg[1] == "F" else HIND_CHAIN
        legs[li, : len(chain)] = [sk.index(f"{leg}_{b}") for b in chain]
    # spine_mid (its local rotation is the identity) and any joint outside both lists.
    turned = set(axial.tolist()) - {sk.index("spine_mid")} | set(legs[legs >= 0].tolist())
    still = np.array([j for j in range(len(sk)) if j not in turned], np.intp)
    return axial, legs, still


def _carriage() -> NDArray[np.float64]:
    """The kernel's ``shape`` constants (see :func:`~quadwalk.kernels.pose_torso`)."""
    return np.array([*NECK_SHARE, *TAIL_WAG, *TAIL_PITCH], float)


def pose(plans: Sequence[Plan]) -> tuple[list[NDArray[np.float32]], list[NDArray[np.float64]]]:
    """Joint rotations and leg reach ratios of every frame of every plan.

    Returns, per plan, local rotations (F, J, 4) float32, quaternions
    (x, y, z, w), and each leg's reach ratio (F, 4): the span of its
    two-link part over the links' length (> ``MAX_EXTENSION``: out of reach).
    All on the calling thread: :func:`pose_compiled` for batches of at least
    :data:`~quadwalk.compiled.COMPILE_FROM` frames, else :func:`pose_numpy`
    (the same numbers).
    """
    compiled = kernels(sum(len(p.heading) for p in plans)) is not None
    out = [pose_compiled(p) if compiled else pose_numpy(p) for p in plans]
    return [q for q, _ in out], [r for _, r in out]


#: Frames posed at a time by :func:`pose_compiled`: the IK's temporaries and the
#: block's rows of the rotations stay in the cache between the three passes.
BLOCK = 4096


def pose_compiled(p: Plan) -> tuple[NDArray[np.float32], NDArray[np.float64]]:
    """:func:`pose` of one plan by the compiled kernels, in three passes a block of frames.

    The compiled :func:`~quadwalk.kernels.pose_torso` (axial joints, girdle
    forward kinematics, foot targets in the girdle frames), the leg IK of
    :mod:`quadwalk.body.ik` on whole arrays (numpy's vectorised ``arctan2``
    and ``arccos`` are many times faster than the C library's, which a
    compiled loop calls), and the compiled :func:`~quadwalk.kernels.pose_legs`;
    every step is per frame, so :data:`BLOCK` frames at a time give the same numbers.
    """
    from quadwalk.kernels import pose_legs, pose_torso  # imports numba

    sk = p.skeleton
    axial, legs, still = _layout(sk)
    F = len(p.heading)
    Q = np.empty((F, len(sk), 4), np.float32)
    ratio = np.empty((F, 4))
    girdle = np.empty((F, 2, 4))
    spine, tail = np.ascontiguousarray(p.spine_yaw), np.ascontiguousarray(p.tail_yaw)
    level, root, offsets = gait_level(p), root_position(p), sk.offsets / sk.size
    carriage = _carriage()
    swing = p.feet.swing.T
    for lo in range(0, F, BLOCK):
        b = slice(lo, min(F, lo + BLOCK))
        n = b.stop - lo
        d = np.empty((3, 4, n))
        heading_of = np.empty((2, 2, n))
        pose_torso(
            p.heading[b],
            p.lean[b],
            p.timeline.phase[b],
            spine[b],
            p.head_turn[b],
            tail[b],
            level[b],
            p.flex[b],
            p.feet.position[b],
            root[b],
            float(sk.size),
            offsets,  # size-1 offsets; the kernel scales them
            axial,
            legs,
            carriage,
            still,
            Q[b],
            d,
            girdle[b],
            heading_of,
        )
        # The IK on (leg, frame) arrays whose components are contiguous blocks.
        fore = ik.fore_leg_ik(np.moveaxis(d[:, :2], 0, -1), np.sin(np.pi * swing[:2, b]) ** 2)
        hind = ik.hind_leg_ik(np.moveaxis(d[:, 2:], 0, -1))
        yaw = np.arctan2(heading_of[:, 0], heading_of[:, 1])
        pose_legs(fore.alpha, fore.theta, hind.alpha, hind.theta, yaw, girdle[b], legs, Q[b])
        ratio[b, :2] = fore.extension.T
        ratio[b, 2:] = hind.extension.T
    return Q, ratio


def pose_numpy(plan: Plan) -> tuple[NDArray[np.float32], NDArray[np.float64]]:
    """:func:`pose` of one plan in numpy on whole arrays (the code before the kernels)."""
    p = plan
    part = {
        "heading": p.heading,
        "lean": p.lean,
        "phase": p.timeline.phase,
        "spine": p.spine_yaw,
        "head": p.head_turn,
        "tail": p.tail_yaw,
        "size": np.full(len(p.heading), p.skeleton.size),
        "target": p.feet.position,
        "fold": np.sin(np.pi * p.feet.swing) ** 2,
        "root_pos": root_position(p),
        "level": gait_level(p),
        "flex": p.flex,
    }
    return _pose_arrays(part, p.skeleton)


def _f32(q: NDArray[np.float64]) -> NDArray[np.float64]:
    # Round to the stored precision first, so the leg IK works from exactly
    # the girdle poses that forward kinematics of the saved file reproduces.
    return q.astype(np.float32).astype(np.float64)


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


def animation(
    plan: Plan,
    Q: NDArray[np.float32],
    meta: dict[str, Any],
    *,
    skeleton: Skeleton | None = None,
    root: NDArray[np.float64] | None = None,
    feet: NDArray[np.float64] | None = None,
    contact: NDArray[np.bool_] | None = None,
) -> Animation:
    """The :class:`~quadwalk.animation.Animation` of a plan posed with rotations ``Q``.

    ``skeleton``, ``root`` (F, 3), ``feet`` (F, 4, 3) and ``contact`` (F, 4) replace the
    plan's dog when another skeleton walked the plan (a rig, :mod:`quadwalk.rig`).
    """
    tl = plan.timeline
    path_json = ""
    if plan.graph is not None:
        path_json = json.dumps(path_graph_to_dict(plan.graph))
    return Animation(
        skeleton=plan.skeleton if skeleton is None else skeleton,
        fps=tl.fps,
        time=tl.time,
        s=tl.s,
        curvature=plan.curvature,
        lean=plan.lean,
        speed=tl.speed,
        phase=tl.phase,
        segment=plan.segment.astype(np.int32),
        segment_labels=plan.path.labels,
        root_position=root_position(plan) if root is None else root,
        joint_rotation=Q,
        foot_position=plan.feet.position if feet is None else feet,
        contact=plan.feet.contact if contact is None else contact,
        duty_factor=float(tl.duty[0]),
        # The first frame's planned offsets, each in [0, 1) (an `auto` walk's used to be
        # derived from the phases, which could round to 1.000 for 0).
        phase_offsets=np.asarray(tl.track.offsets[0], dtype=float),
        gait=plan.gait if isinstance(plan.gait, str) else plan.gait.name,
        gait_names=tl.track.names,
        gait_index=tl.gait_index.astype(np.int8),
        frame_duty=tl.duty,
        frame_offsets=tl.phase[:, None] - plan.feet.leg_phase,
        path_json=path_json,
        meta=meta,
    )
