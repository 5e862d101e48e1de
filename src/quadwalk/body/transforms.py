"""Rotations on whole arrays: quaternions (x, y, z, w) and 3x3 matrices.

Conventions follow scipy's ``Rotation`` (and glTF): quaternions are scalar-last
``(x, y, z, w)`` — pytransform3d, whose array-oriented style this module
follows otherwise, is scalar-first ``(w, x, y, z)`` — rotation matrices act on
column vectors (``v' = R v``), and batch axes lead (``R : array, shape (..., 3, 3)``).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray


def matrices_from_quaternions(Q: ArrayLike) -> NDArray[np.float64]:
    """Rotation matrices from quaternions (normalised on the way).

    Parameters
    ----------
    Q : array, shape (..., 4)
        Quaternions (x, y, z, w), any non-zero norm.

    Returns
    -------
    R : array, shape (..., 3, 3)
    """
    Q = np.asarray(Q, dtype=float)
    x, y, z, w = np.moveaxis(Q, -1, 0)
    n = 2.0 / np.einsum("...i,...i->...", Q, Q)
    xx, yy, zz = x * x * n, y * y * n, z * z * n
    xy, xz, yz = x * y * n, x * z * n, y * z * n
    wx, wy, wz = w * x * n, w * y * n, w * z * n
    R = np.empty((*Q.shape[:-1], 3, 3))
    R[..., 0, 0] = 1.0 - yy - zz
    R[..., 0, 1] = xy - wz
    R[..., 0, 2] = xz + wy
    R[..., 1, 0] = xy + wz
    R[..., 1, 1] = 1.0 - xx - zz
    R[..., 1, 2] = yz - wx
    R[..., 2, 0] = xz - wy
    R[..., 2, 1] = yz + wx
    R[..., 2, 2] = 1.0 - xx - yy
    return R


def quaternions_from_matrices(R: ArrayLike) -> NDArray[np.float64]:
    """Unit quaternions (x, y, z, w) with w >= 0 from rotation matrices.

    Parameters
    ----------
    R : array, shape (..., 3, 3)

    Returns
    -------
    Q : array, shape (..., 4)
    """
    R = np.asarray(R, dtype=float)
    m00, m11, m22 = R[..., 0, 0], R[..., 1, 1], R[..., 2, 2]
    # Each of the four candidate formulas is well conditioned where its
    # diagonal combination is largest (Shepperd's method).
    t = np.stack(
        [1 + m00 - m11 - m22, 1 - m00 + m11 - m22, 1 - m00 - m11 + m22, 1 + m00 + m11 + m22],
        axis=-1,
    )
    k = np.argmax(t, axis=-1)
    q = np.empty((*R.shape[:-2], 4, 4))
    q[..., 0, :] = np.stack(
        [
            t[..., 0],
            R[..., 0, 1] + R[..., 1, 0],
            R[..., 0, 2] + R[..., 2, 0],
            R[..., 2, 1] - R[..., 1, 2],
        ],
        axis=-1,
    )
    q[..., 1, :] = np.stack(
        [
            R[..., 0, 1] + R[..., 1, 0],
            t[..., 1],
            R[..., 1, 2] + R[..., 2, 1],
            R[..., 0, 2] - R[..., 2, 0],
        ],
        axis=-1,
    )
    q[..., 2, :] = np.stack(
        [
            R[..., 0, 2] + R[..., 2, 0],
            R[..., 1, 2] + R[..., 2, 1],
            t[..., 2],
            R[..., 1, 0] - R[..., 0, 1],
        ],
        axis=-1,
    )
    q[..., 3, :] = np.stack(
        [
            R[..., 2, 1] - R[..., 1, 2],
            R[..., 0, 2] - R[..., 2, 0],
            R[..., 1, 0] - R[..., 0, 1],
            t[..., 3],
        ],
        axis=-1,
    )
    Q = np.take_along_axis(q, k[..., None, None], axis=-2)[..., 0, :]
    Q /= np.linalg.norm(Q, axis=-1, keepdims=True)
    return np.where(Q[..., 3:4] < 0, -Q, Q)


def matrices_from_axis_angles(axis: ArrayLike, angle: ArrayLike) -> NDArray[np.float64]:
    """Rotation matrices about unit axes by angles (Rodrigues).

    Parameters
    ----------
    axis : array, shape (..., 3)
        Unit axes.
    angle : array, shape (...)
        Radians, right-handed.

    Returns
    -------
    R : array, shape (..., 3, 3)
    """
    a = np.asarray(axis, dtype=float)
    th = np.asarray(angle, dtype=float)
    a, th = np.broadcast_arrays(a, th[..., None])
    th = th[..., 0]
    c, s = np.cos(th), np.sin(th)
    C = 1.0 - c
    x, y, z = a[..., 0], a[..., 1], a[..., 2]
    R = np.empty((*th.shape, 3, 3))
    R[..., 0, 0] = c + x * x * C
    R[..., 0, 1] = x * y * C - z * s
    R[..., 0, 2] = x * z * C + y * s
    R[..., 1, 0] = y * x * C + z * s
    R[..., 1, 1] = c + y * y * C
    R[..., 1, 2] = y * z * C - x * s
    R[..., 2, 0] = z * x * C - y * s
    R[..., 2, 1] = z * y * C + x * s
    R[..., 2, 2] = c + z * z * C
    return R


def rot_x(angle: ArrayLike) -> NDArray[np.float64]:
    """Rotations about +x, shape (..., 3, 3)."""
    return matrices_from_axis_angles([1.0, 0.0, 0.0], angle)


def rot_y(angle: ArrayLike) -> NDArray[np.float64]:
    """Rotations about +y, shape (..., 3, 3)."""
    return matrices_from_axis_angles([0.0, 1.0, 0.0], angle)


def rot_z(angle: ArrayLike) -> NDArray[np.float64]:
    """Rotations about +z, shape (..., 3, 3)."""
    return matrices_from_axis_angles([0.0, 0.0, 1.0], angle)


def quaternions_about_axis(axis: int, angle: ArrayLike) -> NDArray[np.float64]:
    """Quaternions (x, y, z, w) of rotations about coordinate axis 0, 1 or 2.

    Parameters
    ----------
    axis : {0, 1, 2}
        x, y or z.
    angle : array, shape (...)
        Radians, right-handed.

    Returns
    -------
    Q : array, shape (..., 4)
    """
    a = 0.5 * np.asarray(angle, dtype=float)
    Q = np.zeros((*a.shape, 4))
    Q[..., axis] = np.sin(a)
    Q[..., 3] = np.cos(a)
    return Q


def concatenate_quaternions(Q1: ArrayLike, Q2: ArrayLike) -> NDArray[np.float64]:
    """Hamilton products ``Q1 Q2`` (apply Q2 first, then Q1), shape (..., 4)."""
    Q1 = np.asarray(Q1, dtype=float)
    Q2 = np.asarray(Q2, dtype=float)
    x1, y1, z1, w1 = np.moveaxis(Q1, -1, 0)
    x2, y2, z2, w2 = np.moveaxis(Q2, -1, 0)
    return np.stack(
        [
            w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
            w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2,
            w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2,
            w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2,
        ],
        axis=-1,
    )
