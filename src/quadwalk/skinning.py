"""Linear blend skinning: the one implementation of the exporters' checks, the tests and
the renderer.

Vertex ``v`` (rest position ``p``, weights ``w_k`` of joints ``k``) goes to
``sum_k w_k (R_k (p - p0_k) + P_k)`` with ``R_k``, ``P_k`` the world rotation and
position of joint ``k`` in the frame and ``p0_k`` its rest position: the inverse
bind transform is a pure translation because every rest rotation is the
identity (:mod:`quadwalk.body.skeleton`). Normals take the blended linear part,
renormalised. It runs on the CPU with numpy and a sparse (V, J) weight matrix:
on Mesa's llvmpipe that is faster than a skinning vertex shader, and it gives the
renderer exactly the positions the glTF skin describes.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray


def skinning_matrices(anim: Any, frames: ArrayLike) -> NDArray[np.float64]:
    """Per-joint skinning transforms ``[R | P - R p0]``, shape (len(frames), J, 3, 4).

    ``R`` (world rotation) and ``P`` (world position) of each joint in each
    frame; ``p0`` its rest position. Applied to a rest-pose point it gives the
    point's posed world position, metres.
    """
    f = np.atleast_1d(np.asarray(frames, dtype=np.intp))
    R = anim.world_matrices[f]
    P = anim.joint_position[f]
    p0 = anim.skeleton.rest_positions
    t = P - np.einsum("fjab,jb->fja", R, p0)
    return np.concatenate([R, t[..., None]], axis=-1)


def bone_matrices(anim: Any, k: int) -> NDArray[np.float64]:
    """Skinning matrices (J, 4, 4) of frame ``k``: world transform times inverse bind."""
    A = skinning_matrices(anim, [k])[0]
    M = np.zeros((len(A), 4, 4))
    M[:, :3] = A
    M[:, 3, 3] = 1.0
    return M


@dataclass(frozen=True, eq=False)
class Skin:
    """Linear-blend skinning of one mesh on the CPU (numpy, sparse weights).

    ``positions``, ``normals`` (V, 3) float32 bind pose; ``weights`` the sparse
    (V, J) matrix of skin weights, so the blended transforms of all vertices
    are one product with the joints' (J, 12) matrices.
    """

    positions: NDArray[np.float32]
    normals: NDArray[np.float32]
    weights: Any

    @classmethod
    def from_mesh(cls, mesh: Any, n_joints: int | None = None) -> Skin:
        """From a mesh with ``positions``, ``normals``, ``joints``, ``weights`` (V, 4)."""
        from scipy.sparse import csr_matrix

        w = np.asarray(mesh.weights, np.float64)
        w = w / np.maximum(w.sum(axis=1, keepdims=True), 1e-12)
        j = np.asarray(mesh.joints).astype(np.intp)
        V = len(w)
        J = int(j.max()) + 1 if n_joints is None else int(n_joints)
        rows = np.repeat(np.arange(V), j.shape[1])
        W = csr_matrix((w.ravel().astype(np.float32), (rows, j.ravel())), shape=(V, J))
        W.sum_duplicates()
        return cls(
            positions=np.ascontiguousarray(mesh.positions, np.float32),
            normals=np.ascontiguousarray(mesh.normals, np.float32),
            weights=W,
        )

    def skin(self, bones: ArrayLike) -> NDArray[np.float32]:
        """Skinned vertices for skinning matrices ``bones`` (..., J, 3 or 4, 4).

        Returns
        -------
        out : array, shape (..., V, 6), float32
            World position (m) and unit normal (normals by the blended linear
            part, renormalised) per vertex.
        """
        B = np.asarray(bones)
        lead = B.shape[:-3]
        W = self.weights
        J = W.shape[1]
        B = np.ascontiguousarray(B[..., :J, :3, :], dtype=np.float32).reshape(-1, J, 12)
        f = B.shape[0]
        # (V, J) @ (J, f*12): every frame's blended 3x4 per vertex in one product
        M = np.asarray(W @ B.transpose(1, 0, 2).reshape(J, f * 12)).reshape(-1, f, 3, 4)
        # vertex-major (V, f, ...) while computing: every array stays contiguous
        p, n = self.positions[:, None, :], self.normals[:, None, :]
        out = np.empty((len(M), f, 6), np.float32)
        out[..., :3] = M[..., 3]
        out[..., 3:] = 0.0
        for c in range(3):
            out[..., :3] += M[..., c] * p[..., c : c + 1]
            out[..., 3:] += M[..., c] * n[..., c : c + 1]
        out[..., 3:] /= np.maximum(np.linalg.norm(out[..., 3:], axis=-1, keepdims=True), 1e-12)
        out = out[:, 0] if f == 1 else np.ascontiguousarray(out.transpose(1, 0, 2))
        return out.reshape(*lead, len(M), 6)


def _skin_frames(mesh: Any, anim: Any, frames: ArrayLike) -> NDArray[np.float32]:
    A = skinning_matrices(anim, frames)
    skin = Skin.from_mesh(mesh, A.shape[1])
    out = np.empty((len(A), mesh.n_vertices, 6), np.float32)
    for i in range(0, len(A), 16):  # bounded memory: 16 frames at a time
        out[i : i + 16] = skin.skin(A[i : i + 16])
    return out


def skin_vertices(mesh: Any, anim: Any, frames: ArrayLike) -> NDArray[np.float32]:
    """Posed vertex positions by linear blend skinning (:class:`Skin`).

    Parameters
    ----------
    mesh : DogMesh
        Or anything with ``positions``, ``normals``, ``joints``, ``weights``.
    anim : Animation
        Its skeleton must be the one the mesh was built from.
    frames : array of int, shape (f,)
        Frame indices.

    Returns
    -------
    positions : array, shape (f, V, 3), float32
        World metres.
    """
    return _skin_frames(mesh, anim, frames)[..., :3]


def skin_normals(mesh: Any, anim: Any, frames: ArrayLike) -> NDArray[np.float32]:
    """Posed unit vertex normals (blended rotations applied to the rest normals).

    Returns
    -------
    normals : array, shape (f, V, 3), float32
    """
    return _skin_frames(mesh, anim, frames)[..., 3:]
