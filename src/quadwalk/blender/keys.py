"""The add-on's plan: a walk for a Blender armature's bones, as per-channel key arrays.

No ``bpy`` here: the add-on hands in plain arrays read from the armature
(names, parents, ``bone.matrix_local``) and gets back whole per-channel arrays
to write with ``foreach_set``. The rig is built with
:func:`quadwalk.rig.rig_from_rest_matrices` and driven with
:func:`quadwalk.rig.drive`; :func:`quadwalk.rig.blender_pose` turns the motion
into Blender's pose convention (a pose bone's armature-space matrix is
``P_parent · matrix_local_parent⁻¹ · matrix_local · T(location) ·
R(rotation_quaternion)``, so rotations are relative to the rest pose and only
the root is translated). Blender quaternions are (w, x, y, z).

Where the walk lands: the path graph's (x, y) in the armature space (Z up,
its axes quadwalk's, ``Rig.world`` the identity), whichever way the rig faces
at rest; at frame 0 it faces along the path's start heading. The armature
object's own transform carries that, so an armature at the origin, unrotated,
walks the path where it was designed in Blender's world.
"""

from __future__ import annotations

import os
from collections.abc import Iterator, Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from quadwalk.errors import InputError


@dataclass(frozen=True)
class ArmatureKeys:
    """Keys for Blender pose bones, frames ``0..frames-1`` at ``fps``.

    Attributes
    ----------
    names : tuple of str, shape (B,)
        Bone names, parents before children (the armature's order may differ).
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
    """Flip quaternions (F, B, 4) so consecutive frames are in the same hemisphere
    (Blender interpolates the components: q and -q between keys would swing)."""
    dots = np.sum(q[1:] * q[:-1], axis=-1)
    flips = np.cumprod(np.where(dots < 0.0, -1.0, 1.0), axis=0)
    out = q.copy()
    out[1:] *= flips[..., None]
    return out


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
    forward: str | None = "-y",
    source: str = "armature",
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
    forward : str or None
        The way the rig faces in armature space: ``"-y"`` (Blender's and
        Rigify's convention), ``"y"``, ``"x"``, ``"-x"``, or None to tell from
        the legs (fore legs ahead of hind legs).
    source : str
        What messages call the rig (the armature object's name).

    Raises
    ------
    InputError
        One line naming what is wrong: a chain the bones do not have, a path
        the rig cannot walk at that speed, a bad file.
    """
    from quadwalk.path import load_path_graph
    from quadwalk.rig import blender_pose, drive, find_chains, rig_from_rest_matrices

    index = {n: i for i, n in enumerate(names)}
    try:
        parent_idx = np.array([-1 if p is None else index[p] for p in parents])
    except KeyError as e:
        raise InputError(f"{source}: bone parent {e.args[0]!r} is not one of its bones") from None
    rig = rig_from_rest_matrices(
        list(names), parent_idx, np.asarray(matrix_local), up="z", forward=forward, source=source
    )
    chains = find_chains(rig)
    graph = load_path_graph(path_graph)
    motion = drive(rig, chains, graph, speed=speed, gait=gait, fps=fps, laps=laps)
    rotation, location = blender_pose(motion)
    return ArmatureKeys(
        names=motion.rig.names,
        rotation=_continuous(rotation),
        root=int(np.flatnonzero(motion.rig.parents < 0)[0]),
        location=location,
        fps=float(fps),
        contact=np.asarray(motion.contact, dtype=bool),
    )
