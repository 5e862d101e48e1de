"""The posing step and the foot schedule as they were before the compiled kernels.

Plain numpy over all frames, kept as the reference that :mod:`quadwalk.kernels`
is tested against (``tests/test_walk_kernels.py``): the same torso, neck and
tail rotations, float32 rounding of the girdles, forward kinematics, leg IK
(:func:`quadwalk.body.ik.fore_leg_ik`, :func:`~quadwalk.body.ik.hind_leg_ik`)
and paw rotations, and the same footholds and swings, as whole-array
operations.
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
from quadwalk.gait.patterns import Gait
from quadwalk.gait.schedule import (
    FootSchedule,
    Timeline,
    leg_footprints,
    min_jerk,
    step_phases,
    swing_bump,
)
from quadwalk.path.segments import Path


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


def reference_foot_schedule(
    path: Path,
    timeline: Timeline,
    gait: Gait | None,
    footprint_x: NDArray[np.float64],
    footprint_y: NDArray[np.float64],
    clearance: float,
) -> FootSchedule:
    """Contact flags, footholds and foot trajectories for all frames and legs.

    Steps come from :func:`step_phases` on the timeline's gait track (duty
    factor and phase offsets change through a gait transition); ``gait`` is
    not used and may be None.

    Parameters
    ----------
    footprint_x, footprint_y : array, shape (4,)
        Nominal footprint of each leg relative to the body centre, metres.
    clearance : float
        Peak swing height, metres.
    """
    tl = timeline
    track = tl.track
    phi = tl.phase
    F = len(phi)
    span = (float(phi.min()), float(phi.max()))
    contact = np.empty((F, 4), bool)
    w = np.empty((F, 4))
    leg_phase = np.empty((F, 4))
    position = np.empty((F, 4, 3))
    footholds, foothold_s, firsts, tds, los = [], [], [], [], []
    steady = np.all(track.duty == track.duty[0]) and np.all(track.offsets == track.offsets[0])
    if steady:  # one gait: every step alike, found for all legs at once by a floor
        off, d = track.offsets[0], float(track.duty[0])
        psi = phi[:, None] - off
        step = np.floor(psi).astype(np.intp)
        u = psi - step
        contact = u < d
        w = np.where(contact, 0.0, (u - d) / (1.0 - d))
        leg_phase = psi
        first = step.min(axis=0)
    for leg in range(4):
        if steady:
            ks = np.arange(first[leg], step[:, leg].max() + 2)
            td = ks + off[leg]
            lo = td + d
            i = step[:, leg] - first[leg]
            down, wl = contact[:, leg], w[:, leg]
        else:
            ks, td, lo = step_phases(tl.phase_grid, track.offsets[:, leg], track.duty, span)
            i = np.searchsorted(td, phi, side="right") - 1  # the step under way
            down = phi < lo[i]
            wl = np.where(down, 0.0, (phi - lo[i]) / (td[i + 1] - lo[i]))
            leg_phase[:, leg] = ks[i] + np.where(
                down, phi - td[i], (lo[i] - td[i]) + wl * (1.0 - (lo[i] - td[i]))
            )
        # Each foothold is the leg's nominal footprint at the body position of mid-stance.
        s_mid = tl.s_at_phase(0.5 * (td + lo))
        fh = leg_footprints(path, s_mid, footprint_x[leg], footprint_y[leg])
        a, b = fh[i], fh[i + 1]
        # Where the body stands (a standing start or stop) consecutive
        # footholds coincide: the foot stays down instead of stepping in place.
        still = ~down & np.all(a == b, axis=-1)
        down |= still
        wl = np.where(still, 0.0, wl)
        blend = min_jerk(wl)[:, None]
        position[:, leg, :2] = a + blend * (b - a)
        position[:, leg, 2] = clearance * swing_bump(wl)
        contact[:, leg], w[:, leg] = down, wl
        footholds.append(fh)
        foothold_s.append(s_mid)
        firsts.append(ks[0])
        tds.append(td)
        los.append(lo)
    # Stance feet sit exactly on their foothold (blend = 0 gives a + 0 * (b - a),
    # which is a to the last bit).
    return FootSchedule(
        position, contact, w, footholds, foothold_s, np.asarray(firsts, np.intp), tds, los,
        leg_phase,
    )  # fmt: skip
