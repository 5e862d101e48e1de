"""Posing: every joint rotation and leg reach ratio of planned walks, and their Animations.

:func:`pose` hands each :class:`~quadwalk.animate.plan.Plan`'s arrays to the
compiled kernel :func:`quadwalk.kernels.pose_frames` (torso, neck, tail,
girdle forward kinematics, leg IK, paws in one pass over the frames, on the
calling thread); :func:`animation` packs a plan and its rotations into an
:class:`~quadwalk.animation.Animation`.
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
from quadwalk.body.skeleton import FORE_LENGTHS, HIND_LENGTHS, LEGS, Skeleton
from quadwalk.gait.patterns import Gait
from quadwalk.path.io import path_graph_to_dict

NECK_SHARE = (0.35, 0.35, 0.30)  # how neck1, neck2, head split the head's turn
TAIL_PITCH = (0.55, -0.18, -0.18, -0.15)  # tail carriage, radians (+ raises)
TAIL_WAG = (0.05, 0.08, 0.10, 0.12)  # wag amplitude per tail joint, radians


def _layout(sk: Skeleton) -> tuple[NDArray[np.intp], NDArray[np.intp]]:
    """The kernel's joint indices: its axial joints (13,) and each leg's chain (4, 5)."""
    from quadwalk.kernels import AXIAL, FORE_CHAIN, HIND_CHAIN

    axial = np.array([sk.index(n) for n in AXIAL], np.intp)
    legs = np.full((4, 5), -1, np.intp)
    for li, leg in enumerate(LEGS):
        chain = FORE_CHAIN if leg[1] == "F" else HIND_CHAIN
        legs[li, : len(chain)] = [sk.index(f"{leg}_{b}") for b in chain]
    return axial, legs


def _carriage() -> NDArray[np.float64]:
    """The kernel's ``shape`` constants (see :func:`~quadwalk.kernels.pose_frames`)."""
    legs = (ik.SCAPULA_SLOPE, ik.SCAPULA_FOLLOW, ik.PASTERN_SLOPE, ik.PASTERN_FOLD)
    return np.array([*NECK_SHARE, *TAIL_WAG, *TAIL_PITCH, *legs, ik.MAX_EXTENSION], float)


def pose(plans: Sequence[Plan]) -> tuple[list[NDArray[np.float32]], list[NDArray[np.float64]]]:
    """Joint rotations and leg reach ratios of every frame of every plan.

    Returns, per plan, local rotations (F, J, 4) float32, quaternions
    (x, y, z, w), and each leg's reach ratio (F, 4): the span of its
    two-link part over the links' length (> ``MAX_EXTENSION``: out of reach).
    One thread does all the work (the kernel costs well under a microsecond a
    frame); callers that want more cores run dogs in parallel themselves.
    """
    from quadwalk.kernels import pose_frames  # imports numba: only when posing

    shape = _carriage()
    fore = np.array([FORE_LENGTHS[b] for b in ("scapula", "humerus", "radius", "metacarpus")])
    hind = np.array([HIND_LENGTHS[b] for b in ("femur", "tibia", "metatarsus")])
    Qs, ratios = [], []
    for p in plans:
        sk = p.skeleton
        axial, legs = _layout(sk)
        F = len(p.heading)
        Q = np.empty((F, len(sk), 4), np.float32)
        ratio = np.empty((F, 4))
        pose_frames(
            p.heading,
            p.lean,
            p.timeline.phase,
            np.ascontiguousarray(p.spine_yaw),
            p.head_turn,
            np.ascontiguousarray(p.tail_yaw),
            gait_level(p),
            p.flex,
            p.feet.position,
            np.ascontiguousarray(p.feet.swing),
            root_position(p),
            float(sk.size),
            sk.offsets / sk.size,  # size-1 offsets; the kernel scales them
            axial,
            legs,
            fore,
            hind,
            shape,
            Q,
            ratio,
        )
        Qs.append(Q)
        ratios.append(ratio)
    return Qs, ratios


def animation(plan: Plan, Q: NDArray[np.float32], meta: dict[str, Any]) -> Animation:
    """The :class:`~quadwalk.animation.Animation` of a plan posed with rotations ``Q``."""
    tl = plan.timeline
    path_json = ""
    if plan.graph is not None:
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
