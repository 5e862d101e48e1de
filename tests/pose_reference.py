"""The posing step as it was before the compiled kernel: plain numpy over all frames.

Kept as the reference that :mod:`quadwalk.kernels` is tested against
(``tests/test_walk_kernels.py``): the same torso, neck and tail rotations,
float32 rounding of the girdles, forward kinematics, leg IK
(:func:`quadwalk.body.ik.fore_leg_ik`, :func:`~quadwalk.body.ik.hind_leg_ik`)
and paw rotations, written as whole-array operations.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from quadwalk.animate import NECK_SHARE, TAIL_PITCH, TAIL_WAG, Plan, gait_level, root_position
from quadwalk.body.ik import fore_leg_ik, hind_leg_ik
from quadwalk.body.skeleton import LEGS, Skeleton
from quadwalk.body.transforms import concatenate_quaternions as qmul
from quadwalk.body.transforms import matrices_from_quaternions
from quadwalk.body.transforms import quaternions_about_axis as qaxis


def reference_pose(plan: Plan) -> tuple[NDArray[np.float32], NDArray[np.float64]]:
    """Local rotations (F, J, 4) float32 and reach ratios (F, 4) of one plan, in numpy."""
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
