"""A user's rig as quadwalk sees it: bones, hierarchy, rest pose and the file's frame.

A :class:`Rig` keeps each bone's rest transform exactly as its file has it
(translation, rotation (x, y, z, w), scale in the parent bone's frame) and
one similarity ``base`` from the root bones' parent space to the frame the
walk is planned in: quadwalk's axes (x forward, y left, z up, metres) with
the rig turned to face +x at rest. Animation is written back in the file's
own convention (local rotations in each bone's parent frame, a translation
of the root bones in their parent's space) through ``placed``, the same map
without that turn: the file's world axes as quadwalk's (``world``), so a path
point (x, y) lands at the file's own world (x, y) whichever way the rig faces
at rest, where the default dog's .glb puts it.

Frames handled by :func:`rig_from_rest_matrices` and :func:`frame_rotation`:
glTF is +Y up (quadwalk (x, y, z) = glTF (x, -z, y), as
:mod:`quadwalk.export.gltf` writes) and faces +Z by convention; a Blender
armature is Z up (its axes are quadwalk's) and a Rigify meta-rig faces -Y.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from functools import cached_property

import numpy as np
from numpy.typing import ArrayLike, NDArray

from quadwalk.body.transforms import matrices_from_quaternions, quaternions_from_matrices
from quadwalk.errors import InputError

_AXES = {
    "x": (1.0, 0.0, 0.0),
    "-x": (-1.0, 0.0, 0.0),
    "y": (0.0, 1.0, 0.0),
    "-y": (0.0, -1.0, 0.0),
    "z": (0.0, 0.0, 1.0),
    "-z": (0.0, 0.0, -1.0),
}


def axis_vector(axis: str | ArrayLike, what: str = "axis") -> NDArray[np.float64]:
    """A unit vector from ``"x"``, ``"-y"``, ... or three numbers."""
    if isinstance(axis, str):
        key = axis.strip().lower().lstrip("+")
        if key not in _AXES:
            raise InputError(f"{what} must be one of x, -x, y, -y, z, -z, got {axis!r}")
        return np.array(_AXES[key])
    v = np.asarray(axis, dtype=float).reshape(3)
    n = float(np.linalg.norm(v))
    if not np.isfinite(n) or n == 0:
        raise InputError(f"{what} must be a non-zero vector, got {axis!r}")
    return v / n


def frame_rotation(up: str | ArrayLike, forward: str | ArrayLike) -> NDArray[np.float64]:
    """Rotation, shape (3, 3), taking a file's ``up`` to +z and ``forward`` to +x.

    ``forward`` is made perpendicular to ``up`` first.
    """
    u = axis_vector(up, "up")
    f = axis_vector(forward, "forward")
    f = f - (f @ u) * u
    n = float(np.linalg.norm(f))
    if n < 1e-9:
        raise InputError("forward must not be parallel to up")
    f /= n
    left = np.cross(u, f)
    # Rows are the file's axes expressed in the new frame: new = R @ old.
    return np.stack([f, left, u])


def compose(
    t: NDArray[np.float64], q: NDArray[np.float64], s: NDArray[np.float64]
) -> NDArray[np.float64]:
    """4x4 matrices from translation (..., 3), rotation xyzw (..., 4), scale (..., 3)."""
    M = np.zeros((*t.shape[:-1], 4, 4))
    M[..., :3, :3] = matrices_from_quaternions(q) * s[..., None, :]
    M[..., :3, 3] = t
    M[..., 3, 3] = 1.0
    return M


def decompose(
    M: NDArray[np.float64],
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """Translation, rotation xyzw and (positive) scale of affine matrices (..., 4, 4)."""
    A = M[..., :3, :3]
    s = np.linalg.norm(A, axis=-2)
    R = A / s[..., None, :]
    flip = np.linalg.det(R) < 0
    if np.any(flip):
        raise InputError("a bone's rest transform is a reflection (negative scale)")
    return M[..., :3, 3].copy(), quaternions_from_matrices(R), s


@dataclass(frozen=True, eq=False)
class Rig:
    """A skeleton in its file's convention plus the map to quadwalk's world.

    Parameters
    ----------
    names : tuple of str, length B
        Bone (joint) names, parents before children.
    parents : array of int, shape (B,)
        Parent bone index, -1 for a root bone.
    rest_translation : array, shape (B, 3)
        Rest translation in the parent bone's frame (a root bone: in the
        root space), file units (metres).
    rest_rotation : array, shape (B, 4)
        Rest rotation (x, y, z, w) in the parent bone's frame.
    rest_scale : array, shape (B, 3)
    base : array, shape (4, 4)
        Root space -> the planning frame: quadwalk's axes (z up, metres), the
        rig turned to face +x at rest.
    nodes : tuple of int, length B
        glTF node index of each bone (-1 when not from a glTF file).
    source : str
        Where the rig came from (for messages).
    frame : array, shape (3, 3) or None
        The file's world axes -> the planning frame (the facing turn
        included); default ``base``'s rotation.
    world : array, shape (3, 3) or None
        The file's world axes -> quadwalk's world, without the facing turn:
        where the walk is written (``placed``; ``foot_target`` and other world
        outputs are given back in the file's world with it). Default ``frame``.
    """

    names: tuple[str, ...]
    parents: NDArray[np.intp]
    rest_translation: NDArray[np.float64]
    rest_rotation: NDArray[np.float64]
    rest_scale: NDArray[np.float64]
    base: NDArray[np.float64]
    nodes: tuple[int, ...] = ()
    source: str = "rig"
    frame: NDArray[np.float64] | None = None
    world: NDArray[np.float64] | None = None

    def __post_init__(self) -> None:
        if self.frame is None:
            A = self.base[:3, :3]
            object.__setattr__(self, "frame", A / np.cbrt(np.linalg.det(A)))
        if self.world is None:
            object.__setattr__(self, "world", self.frame)
        B = len(self.names)
        if B == 0:
            raise InputError(f"{self.source}: the rig has no bones")
        par = np.asarray(self.parents)
        if par.shape != (B,) or np.any(par >= np.arange(B)):
            raise InputError(f"{self.source}: bone parents must come before their children")
        if len(set(self.names)) != B:
            dup = sorted({n for n in self.names if self.names.count(n) > 1})
            raise InputError(f"{self.source}: bone names must be unique, repeated: {dup[:5]}")

    def __len__(self) -> int:
        return len(self.names)

    def index(self, name: str) -> int:
        """Index of a bone by name."""
        return self.names.index(name)

    @cached_property
    def rest_local(self) -> NDArray[np.float64]:
        """Rest transforms in the parent's frame, shape (B, 4, 4)."""
        return compose(self.rest_translation, self.rest_rotation, self.rest_scale)

    @cached_property
    def placed(self) -> NDArray[np.float64]:
        """Root space -> quadwalk's world as the file places it, shape (4, 4).

        ``base`` with its facing turn undone, ``world @ frame.T`` (a turn about
        z) after it: the map the motion is written back through, so the planned
        path coordinates are the file's own world coordinates.
        """
        assert self.world is not None and self.frame is not None
        E = np.eye(4)
        E[:3, :3] = self.world @ self.frame.T
        return E @ self.base

    @cached_property
    def rest_world(self) -> NDArray[np.float64]:
        """Rest transforms in the planning frame (``base`` applied), shape (B, 4, 4)."""
        W = np.empty((len(self), 4, 4))
        for b, p in enumerate(self.parents):
            W[b] = (self.base if p < 0 else W[p]) @ self.rest_local[b]
        return W

    @property
    def rest_positions(self) -> NDArray[np.float64]:
        """Bone heads at rest in the planning frame, shape (B, 3), metres."""
        return self.rest_world[:, :3, 3]

    @cached_property
    def children(self) -> tuple[tuple[int, ...], ...]:
        """Child bone indices of every bone."""
        kids: list[list[int]] = [[] for _ in self.names]
        for b, p in enumerate(self.parents):
            if p >= 0:
                kids[p].append(b)
        return tuple(tuple(k) for k in kids)

    @cached_property
    def depth(self) -> NDArray[np.intp]:
        """Number of ancestors of each bone, shape (B,)."""
        d = np.zeros(len(self), np.intp)
        for b, p in enumerate(self.parents):
            if p >= 0:
                d[b] = d[p] + 1
        return d

    def ancestors(self, b: int) -> list[int]:
        """``b``'s ancestors, nearest first."""
        out = []
        p = int(self.parents[b])
        while p >= 0:
            out.append(p)
            p = int(self.parents[p])
        return out

    def turned(self, rotation: NDArray[np.float64]) -> Rig:
        """The same rig planned with ``rotation`` (3, 3) applied after ``base``.

        ``world`` (and so where the walk lands in the file) does not change.
        """
        R = np.eye(4)
        R[:3, :3] = rotation
        return replace(self, base=R @ self.base, frame=rotation @ self.frame)


def rig_from_rest_matrices(
    names: tuple[str, ...] | list[str],
    parents: ArrayLike,
    rest_matrices: ArrayLike,
    *,
    up: str | ArrayLike = "z",
    forward: str | ArrayLike | None = "-y",
    world: ArrayLike | None = None,
    source: str = "armature",
) -> Rig:
    """A rig from bones' rest matrices in one common (armature) space.

    For Blender: ``bone.matrix_local`` of every bone (armature space, the
    bone's Y axis along it) with ``up="z"`` and, for Rigify meta-rigs,
    ``forward="-y"``. The rest transform of each bone in its parent's frame
    is then ``parent.matrix_local^-1 @ bone.matrix_local``, the pose-bone
    convention Blender animates relative to.

    Parameters
    ----------
    names : sequence of str, length B
    parents : array of int, shape (B,)
        Parent index, -1 for a root; any order (bones are reordered parents
        first when needed, names keep their bones).
    rest_matrices : array, shape (B, 4, 4)
        Rest transform of each bone in the armature space, metres.
    up, forward : str or array, shape (3,)
        The armature space's up and the rig's facing direction (None: found
        from the legs, :func:`quadwalk.rig.chains.facing`).
    world : array, shape (3, 3), optional
        Armature space axes -> quadwalk's world (where the walk is written);
        default :func:`frame_rotation` ``(up, "x")`` (``(up, "y")`` when up
        is along x): the identity for Blender's Z up, whatever the facing.
    """
    names = tuple(str(n) for n in names)
    par = np.asarray(parents, dtype=np.intp).reshape(-1)
    M = np.asarray(rest_matrices, dtype=float)
    B = len(names)
    if par.shape != (B,) or M.shape != (B, 4, 4):
        raise InputError(
            f"{source}: need one parent and one 4x4 matrix per bone, got {B} names, "
            f"{par.shape[0]} parents and matrices of shape {M.shape}"
        )
    order = _parents_first(par, source)
    new = np.empty(B, np.intp)
    new[order] = np.arange(B)
    par = np.where(par[order] >= 0, new[np.maximum(par[order], 0)], -1)
    M = M[order]
    names = tuple(names[i] for i in order)
    local = M.copy()
    has = par >= 0
    local[has] = np.linalg.inv(M[par[has]]) @ M[has]
    t, q, s = decompose(local)
    base = np.eye(4)
    u = axis_vector(up, "up")
    probe = forward if forward is not None else (np.eye(3)[np.argmin(np.abs(u))])
    base[:3, :3] = frame_rotation(u, probe)
    if world is None:
        W = frame_rotation(u, "y" if abs(u[0]) > 0.9 else "x")
    else:
        W = np.asarray(world, dtype=float).reshape(3, 3)
        if not np.allclose(W @ W.T, np.eye(3), atol=1e-6) or np.linalg.det(W) < 0:
            raise InputError(f"{source}: world must be a rotation matrix, got {W.tolist()}")
        if not np.allclose(W @ u, [0.0, 0.0, 1.0], atol=1e-6):
            raise InputError(f"{source}: world must take up {u.tolist()} to +z")
    rig = Rig(names, par, t, q, s, base, tuple([-1] * B), source, world=W)
    if forward is None:
        from quadwalk.rig.chains import facing

        yaw = facing(rig)
        c, s_ = np.cos(-yaw), np.sin(-yaw)
        rig = rig.turned(np.array([[c, -s_, 0.0], [s_, c, 0.0], [0.0, 0.0, 1.0]]))
    return rig


def _parents_first(parents: NDArray[np.intp], source: str) -> NDArray[np.intp]:
    """An order of bones with every parent before its children."""
    B = len(parents)
    depth = np.full(B, -1)
    for b in range(B):
        chain = []
        j = b
        while j >= 0 and depth[j] < 0:
            chain.append(j)
            if len(chain) > B:
                raise InputError(f"{source}: the bone hierarchy has a cycle")
            j = int(parents[j])
            if j >= B:
                raise InputError(f"{source}: parent index {j} is out of range")
        d = -1 if j < 0 else depth[j]
        for k in reversed(chain):
            d += 1
            depth[k] = d
    return np.argsort(depth, kind="stable")
