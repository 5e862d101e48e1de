"""Blender pose keys from a driven rig: rest-relative quaternions and the root's location.

No ``bpy`` here: the add-on hands in plain arrays read from the armature and
gets back whole per-channel arrays to write with ``foreach_set``.

Blender's pose convention. A pose bone's armature-space matrix is
``P_parent · L_rest · B`` with ``L_rest = matrix_local_parent⁻¹ ·
matrix_local`` (the rest pose relative to the parent, Blender's bones point
along their local +Y) and ``B`` the bone's channels ``T(location) ·
R(rotation_quaternion)``. A motion that gives each bone's local matrix ``L(t)``
in the same parent frames is therefore keyed as ``B(t) = L_rest⁻¹ · L(t)``:
``rotation_quaternion = q_rest⁻¹ q(t)`` and, for the root only (the others
keep their rest offsets), ``location = R_rest⁻¹ (p(t) − p_rest)``. Blender
quaternions are (w, x, y, z); quadwalk's are (x, y, z, w).
"""

from __future__ import annotations

import os
from collections.abc import Iterator, Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy.spatial.transform import Rotation

from quadwalk.errors import InputError


@dataclass(frozen=True)
class ArmatureKeys:
    """Keys for Blender pose bones, frames ``0..frames-1`` at ``fps``.

    Attributes
    ----------
    names : tuple of str, shape (B,)
        Bone names, in the armature's order.
    rotation : array, shape (F, B, 4)
        Pose ``rotation_quaternion`` (w, x, y, z) relative to the rest pose,
        sign-continuous along frames.
    root : int
        Index of the bone that carries the walk's translation.
    location : array, shape (F, 3)
        Pose ``location`` of the root bone, metres, in its rest frame.
    fps : float
        Frames per second.
    contact : array, shape (F, 4) bool
        Stance flags of the legs (LF, RF, LH, RH), from the planner.
    """

    names: tuple[str, ...]
    rotation: NDArray[np.float64]
    root: int
    location: NDArray[np.float64]
    fps: float
    contact: NDArray[np.bool_]

    @property
    def frames(self) -> int:
        return int(self.rotation.shape[0])

    def channels(self) -> Iterator[tuple[str, str, int, NDArray[np.float64]]]:
        """(bone, data path, array index, values (F,)) of every F-curve to write.

        Bones that never leave their rest pose get no curves.
        """
        moved = np.abs(self.rotation - [1.0, 0.0, 0.0, 0.0]).max(axis=(0, 2)) > 1e-9
        for b, name in enumerate(self.names):
            if moved[b] or b == self.root:
                for i in range(4):
                    yield name, "rotation_quaternion", i, self.rotation[:, b, i]
        for i in range(3):
            yield self.names[self.root], "location", i, self.location[:, i]


def _continuous(q: NDArray) -> NDArray:
    """Flip quaternions (F, B, 4) so consecutive frames are in the same hemisphere."""
    dots = np.sum(q[1:] * q[:-1], axis=-1)
    flips = np.cumprod(np.where(dots < 0.0, -1.0, 1.0), axis=0)
    out = q.copy()
    out[1:] *= flips[..., None]
    return out


def pose_keys(
    matrix_local: NDArray,
    parents: NDArray,
    local_rotation: NDArray,
    root_translation: NDArray,
    root: int,
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Blender pose channels from a motion given in the armature's own bone frames.

    Parameters
    ----------
    matrix_local : array, shape (B, 4, 4)
        ``bone.matrix_local``: each bone's rest matrix in armature space.
    parents : array, shape (B,)
        Parent index of each bone, -1 for roots.
    local_rotation : array, shape (F, B, 4)
        Each bone's rotation relative to its parent's frame, (x, y, z, w),
        in the frames ``matrix_local`` defines.
    root_translation : array, shape (F, 3)
        The root bone's head in armature space, metres.
    root : int
        The bone that carries ``root_translation``.

    Returns
    -------
    rotation : array, shape (F, B, 4)
        ``rotation_quaternion`` (w, x, y, z) of every pose bone.
    location : array, shape (F, 3)
        ``location`` of the root pose bone.
    """
    M = np.asarray(matrix_local, dtype=float)
    parents = np.asarray(parents)
    B = len(M)
    rest = M.copy()
    has = parents >= 0
    rest[has] = np.linalg.solve(M[parents[has]], M[has])
    R_rest = Rotation.from_matrix(rest[:, :3, :3])
    q = np.asarray(local_rotation, dtype=float)
    F = q.shape[0]
    anim = Rotation.from_quat(q.reshape(-1, 4))
    rest_inv = Rotation.from_quat(np.tile(R_rest.inv().as_quat(), (F, 1)))
    pose = (rest_inv * anim).as_quat().reshape(F, B, 4)
    wxyz = _continuous(np.roll(pose, 1, axis=-1))
    # a positive w on the first frame: rest-like poses read (1, 0, 0, 0)
    wxyz *= np.where(wxyz[:1, :, :1] < 0.0, -1.0, 1.0)
    t = np.asarray(root_translation, dtype=float) - rest[root, :3, 3]
    location = t @ rest[root, :3, :3]
    return wxyz, location


def bake_armature_keys(
    names: Sequence[str],
    parents: Sequence[str | None],
    matrix_local: NDArray,
    path_graph: str | os.PathLike[str],
    *,
    speed: float,
    gait: str,
    fps: float,
    laps: float = 1.0,
) -> ArmatureKeys:
    """Plan a walk for a Blender armature and return its pose keys.

    Parameters
    ----------
    names : sequence of str, shape (B,)
        ``armature.data.bones`` names, parents before children.
    parents : sequence of str or None, shape (B,)
        Each bone's parent name (None for roots).
    matrix_local : array, shape (B, 4, 4)
        ``bone.matrix_local`` of every bone (armature space, Z up, a Rigify
        meta-rig facing −Y), metres.
    path_graph : path
        The path graph JSON to walk.
    speed : float
        Body speed, m/s.
    gait : str
        A quadwalk gait name, or "auto".
    fps : float
        Frames per second.
    laps : float
        Laps of a closed graph.

    Raises
    ------
    InputError
        One line naming what is wrong: a chain the bones do not have, a path
        the rig cannot walk at that speed, a bad file.
    """
    from quadwalk.path import load_path_graph
    from quadwalk.rig import drive, find_chains, rig_from_rest_matrices

    index = {n: i for i, n in enumerate(names)}
    try:
        parent_idx = np.array([-1 if p is None else index[p] for p in parents])
    except KeyError as e:
        raise InputError(f"armature: bone parent {e.args[0]!r} is not one of its bones") from None
    rig = rig_from_rest_matrices(list(names), parent_idx, np.asarray(matrix_local), up="z")
    chains = find_chains(rig)
    graph = load_path_graph(path_graph)
    motion = drive(rig, chains, graph, speed=speed, gait=gait, fps=fps, laps=laps)
    root = int(np.flatnonzero(parent_idx < 0)[0])
    rotation, location = pose_keys(
        matrix_local, parent_idx, motion.local_rotation, motion.root_translation, root
    )
    return ArmatureKeys(
        names=tuple(names),
        rotation=rotation,
        root=root,
        location=location,
        fps=float(fps),
        contact=np.asarray(motion.contact, dtype=bool),
    )
