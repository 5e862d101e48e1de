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
from quadwalk.body.skeleton import LEGS, Skeleton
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
    """The kernel's ``shape`` constants (see :func:`~quadwalk.kernels.pose_torso`)."""
    return np.array([*NECK_SHARE, *TAIL_WAG, *TAIL_PITCH], float)


def pose(plans: Sequence[Plan]) -> tuple[list[NDArray[np.float32]], list[NDArray[np.float64]]]:
    """Joint rotations and leg reach ratios of every frame of every plan.

    Returns, per plan, local rotations (F, J, 4) float32, quaternions
    (x, y, z, w), and each leg's reach ratio (F, 4): the span of its
    two-link part over the links' length (> ``MAX_EXTENSION``: out of reach).

    Three passes a plan, on the calling thread: the compiled
    :func:`~quadwalk.kernels.pose_torso` (axial joints, girdle forward
    kinematics, foot targets in the girdle frames), the leg IK of
    :mod:`quadwalk.body.ik` on whole arrays (numpy's vectorised ``arctan2``
    and ``arccos`` are many times faster than the C library's, which a
    compiled loop calls), and the compiled :func:`~quadwalk.kernels.pose_legs`.
    """
    from quadwalk.kernels import pose_legs, pose_torso  # imports numba: only when posing

    shape = _carriage()
    Qs, ratios = [], []
    for p in plans:
        sk = p.skeleton
        axial, legs = _layout(sk)
        F = len(p.heading)
        Q = np.empty((F, len(sk), 4), np.float32)
        d = np.empty((3, 4, F))
        girdle = np.empty((F, 2, 4))
        heading_of = np.empty((2, 2, F))
        pose_torso(
            p.heading,
            p.lean,
            p.timeline.phase,
            np.ascontiguousarray(p.spine_yaw),
            p.head_turn,
            np.ascontiguousarray(p.tail_yaw),
            gait_level(p),
            p.flex,
            p.feet.position,
            root_position(p),
            float(sk.size),
            sk.offsets / sk.size,  # size-1 offsets; the kernel scales them
            axial,
            legs,
            shape,
            Q,
            d,
            girdle,
            heading_of,
        )
        # The IK on (leg, frame) arrays whose components are contiguous blocks.
        swing = np.ascontiguousarray(p.feet.swing.T)
        fore = ik.fore_leg_ik(np.moveaxis(d[:, :2], 0, -1), np.sin(np.pi * swing[:2]) ** 2)
        hind = ik.hind_leg_ik(np.moveaxis(d[:, 2:], 0, -1))
        alpha = np.concatenate([fore.alpha, hind.alpha])
        theta = np.zeros((4, F, 4))
        theta[:2] = fore.theta
        theta[2:, :, :3] = hind.theta
        yaw = np.arctan2(heading_of[:, 0], heading_of[:, 1])
        pose_legs(alpha, theta, yaw, girdle, legs, Q)
        Qs.append(Q)
        ratios.append(np.concatenate([fore.extension, hind.extension]).T)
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
