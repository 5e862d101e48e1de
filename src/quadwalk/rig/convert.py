"""A driven rig in other shapes: quadwalk's Animation (.npz, .bvh) and Blender pose bones.

:func:`motion_to_animation` re-expresses the rig with identity rest
rotations, as quadwalk's own skeleton is: each bone's offset is its rest
head relative to its parent's in quadwalk's world (z up, +x forward), and
its rotation the change of its world rotation since rest, relative to its
parent's, so forward kinematics of the Animation puts every bone head where
the rig's own does. :func:`blender_pose` gives the pose-bone channels Blender
keys: rotation relative to the rest pose (``rest_local^-1 * anim_local``)
and the root's location in its rest frame.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from quadwalk.animate import animation
from quadwalk.animation import Animation
from quadwalk.body.skeleton import Skeleton
from quadwalk.body.transforms import matrices_from_quaternions, quaternions_from_matrices
from quadwalk.rig.drive import RigMotion, world_transforms


def motion_to_animation(motion: RigMotion) -> Animation:
    """The motion as an :class:`~quadwalk.animation.Animation` of the rig's bones."""
    rig, plan = motion.rig, motion.plan
    rest = rig.rest_world
    pos0 = rest[:, :3, 3]
    R0 = rest[:, :3, :3] / np.linalg.norm(rest[:, :3, :3], axis=-2, keepdims=True)
    W = world_transforms(rig, motion.local_rotation, motion.root_translation)
    Rw = W[..., :3, :3] / np.linalg.norm(W[..., :3, :3], axis=-2, keepdims=True)
    G = Rw @ np.swapaxes(R0, -1, -2)[None]  # each bone's turn since rest, world
    par = rig.parents
    offsets = np.where((par >= 0)[:, None], pos0 - pos0[np.maximum(par, 0)], 0.0)
    local = G.copy()
    has = par >= 0
    local[:, has] = np.swapaxes(G[:, par[has]], -1, -2) @ G[:, has]
    Q = quaternions_from_matrices(local).astype(np.float32)
    # Bone sizes relative to the Labrador, for the Animation's size field.
    size = motion.geometry.proportions.size
    return animation(
        plan,
        Q,
        {"size": size, "rig": rig.source, "rig_bones": len(rig)},
        skeleton=Skeleton(names=rig.names, parents=par.copy(), offsets=offsets, size=size),
        root=W[:, int(np.flatnonzero(par < 0)[0]), :3, 3],
        feet=motion.foot_world,
        contact=motion.contact,
    )


def blender_pose(motion: RigMotion) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Pose-bone channels for Blender: rotations (F, B, 4) as (w, x, y, z), relative
    to each bone's rest, and the root bone's location (F, 3) in its rest frame.

    For a rig from :func:`~quadwalk.rig.skeleton.rig_from_rest_matrices` with
    Blender's ``bone.matrix_local``; bones in ``motion.rig.names`` order.
    """
    rig = motion.rig
    R_rest = matrices_from_quaternions(rig.rest_rotation)
    R_anim = matrices_from_quaternions(motion.local_rotation)
    q = quaternions_from_matrices(np.swapaxes(R_rest, -1, -2)[None] @ R_anim)
    wxyz = q[..., [3, 0, 1, 2]]
    root = int(np.flatnonzero(rig.parents < 0)[0])
    d = motion.root_translation - rig.rest_translation[root]
    loc = (d @ R_rest[root]) / rig.rest_scale[root]
    return wxyz, loc
