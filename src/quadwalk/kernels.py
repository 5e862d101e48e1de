"""Compiled kernels (numba): the per-frame loops of posing, feet and path sampling.

The per-frame loops of the walk, fused here from whole-array numpy code where
numpy spent most of the time on temporaries of a few floats per frame:

- :func:`pose_torso`: the axial joints' rotations (torso, neck, tail), their
  rounding to the stored float32, forward kinematics of the girdles and the
  foot targets in the girdle frames; :func:`pose_legs`: the legs' rotations
  from their IK solution (the IK itself, :mod:`quadwalk.body.ik`, runs on
  whole arrays in between: numpy's vectorised ``arctan2``, ``arccos`` and
  ``hypot`` are many times faster than the C library's that a compiled loop
  calls). Both for :mod:`quadwalk.animate.posing`;
- :func:`swing_feet`: one leg's foot positions between footholds, for
  :func:`quadwalk.gait.schedule.foot_schedule`;
- :func:`path_locate`, :func:`path_headings`, :func:`path_points`: large
  path queries, for :class:`quadwalk.path.segments.Path`.

Each does the same operations in the same order as the array code it
replaces (kept as the reference in ``tests/pose_reference.py``), with the
same C library sines and cosines numpy uses, so the results agree to the
last bits of float64; ``tests/test_walk_kernels.py`` holds them to 1e-9 m
and float32 rounding. Where numpy's own SIMD routines round differently
from the C library (``arctan2``, ``arccos``, ``** 3``), that step stays in
numpy.

Conventions: quaternions (x, y, z, w) (:mod:`quadwalk.body.transforms`),
matrices act on column vectors, size-1 metres (positions are divided by the
dog's size), radians.

Importing this module imports numba (about a quarter of a second): the
callers import it on first use, so ``import quadwalk`` stays light. Each
kernel is compiled on its first call and cached on disk (``cache=True``:
``__pycache__`` beside this file, else numba's user cache directory or
``NUMBA_CACHE_DIR``); where no cache directory can be written it is
compiled in memory instead, once per process, with a warning.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Callable
from typing import Any

import numba
import numpy as np
from numpy.typing import NDArray

#: The joints the kernel writes, in the order of its ``axial`` index array.
AXIAL = (
    "root",
    "spine_mid",
    "spine_front",
    "chest",
    "spine_rear",
    "pelvis",
    "neck1",
    "neck2",
    "head",
    "tail1",
    "tail2",
    "tail3",
    "tail4",
)
#: Each leg's joints, in the order of its row of the ``legs`` index array.
FORE_CHAIN = ("scapula", "humerus", "radius", "metacarpus", "paw")
HIND_CHAIN = ("femur", "tibia", "metatarsus", "paw")


def jit(fn: Callable[..., Any]) -> Callable[..., Any]:
    """``numba.njit(cache=True, nogil=True)``, in memory when no cache dir is writable."""
    try:
        return numba.njit(cache=True, nogil=True)(fn)
    except RuntimeError:  # numba: "cannot cache function ...: no locator available"
        warnings.warn(
            f"numba cannot cache {fn.__name__} (no writable cache directory): it is "
            "compiled on each run; set NUMBA_CACHE_DIR to keep it",
            RuntimeWarning,
            stacklevel=2,
        )
        return numba.njit(nogil=True)(fn)


@jit
def _qmul(a: tuple, b: tuple) -> tuple:
    x1, y1, z1, w1 = a
    x2, y2, z2, w2 = b
    return (
        w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
        w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2,
        w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2,
        w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2,
    )


@jit
def _qx(angle: float) -> tuple:
    a = 0.5 * angle
    return (math.sin(a), 0.0, 0.0, math.cos(a))


@jit
def _qy(angle: float) -> tuple:
    a = 0.5 * angle
    return (0.0, math.sin(a), 0.0, math.cos(a))


@jit
def _qz(angle: float) -> tuple:
    a = 0.5 * angle
    return (0.0, 0.0, math.sin(a), math.cos(a))


@jit
def _put(Q: NDArray, f: int, j: int, q: tuple) -> None:
    Q[f, j, 0] = q[0]
    Q[f, j, 1] = q[1]
    Q[f, j, 2] = q[2]
    Q[f, j, 3] = q[3]


@jit
def _f32(q: tuple) -> tuple:
    # The stored precision: the girdles' forward kinematics must start from the
    # rotations a reader of the saved file gets back. (float() of a float32 stays
    # a float32 in numba: the cast back must say float64.)
    return (
        np.float64(np.float32(q[0])),
        np.float64(np.float32(q[1])),
        np.float64(np.float32(q[2])),
        np.float64(np.float32(q[3])),
    )


@jit
def _matrix(q: tuple, R: NDArray) -> None:
    x, y, z, w = q
    n = 2.0 / (x * x + y * y + z * z + w * w)
    xx, yy, zz = x * x * n, y * y * n, z * z * n
    xy, xz, yz = x * y * n, x * z * n, y * z * n
    wx, wy, wz = w * x * n, w * y * n, w * z * n
    R[0, 0] = 1.0 - yy - zz
    R[0, 1] = xy - wz
    R[0, 2] = xz + wy
    R[1, 0] = xy + wz
    R[1, 1] = 1.0 - xx - zz
    R[1, 2] = yz - wx
    R[2, 0] = xz - wy
    R[2, 1] = yz + wx
    R[2, 2] = 1.0 - xx - yy


@jit
def _matmul(A: NDArray, B: NDArray, C: NDArray) -> None:
    for i in range(3):
        for j in range(3):
            C[i, j] = A[i, 0] * B[0, j] + A[i, 1] * B[1, j] + A[i, 2] * B[2, j]


@jit
def _along(p: NDArray, W: NDArray, v: NDArray, s: float, out: NDArray) -> None:
    """out = p + s (W v)."""
    for i in range(3):
        out[i] = p[i] + s * (W[i, 0] * v[0] + W[i, 1] * v[1] + W[i, 2] * v[2])


@jit
def _spine_joint(yaw: float, pitch: float) -> tuple:
    # Walks and trots do not flex: the product with an identity is skipped (it is exact).
    q = _qz(yaw)
    if pitch != 0.0:
        q = _qmul(q, _qy(pitch))
    return _f32(q)


@jit
def pose_torso(
    heading: NDArray[np.float64],
    lean: NDArray[np.float64],
    phase: NDArray[np.float64],
    spine: NDArray[np.float64],
    head: NDArray[np.float64],
    tail: NDArray[np.float64],
    level: NDArray[np.float64],
    flex: NDArray[np.float64],
    target: NDArray[np.float64],
    root_pos: NDArray[np.float64],
    size: float,
    offsets: NDArray[np.float64],
    axial: NDArray[np.intp],
    legs: NDArray[np.intp],
    shape: NDArray[np.float64],
    still: NDArray[np.intp],
    Q: NDArray[np.float32],
    d: NDArray[np.float64],
    girdle: NDArray[np.float64],
    heading_of: NDArray[np.float64],
) -> None:
    """Pose the axial joints of F frames of one dog and aim its legs, in place.

    Writes the local rotations of root, spine, neck, head and tail (rounded
    to float32 first, as stored, so the legs are solved from the girdle poses
    a reader of the saved file gets back), and, by forward kinematics of that
    spine, each foot target in its girdle's frame and the girdles' world
    rotations: the inputs of the leg IK (:mod:`quadwalk.body.ik`) and of
    :func:`pose_legs`. The joints of ``still`` are set to the identity; the
    legs' rows are left for :func:`pose_legs` to write.

    Parameters
    ----------
    heading, lean, phase, head, level, flex : array, shape (F,)
        Root heading and lean (rad), gait phase (cycles), head turn (rad),
        gait level (body speed over top speed), spine flexion (rad).
    spine, tail : array, shape (F, 4)
        Path headings at spine_front, chest, spine_rear, pelvis and at the
        four tail joints, radians.
    target : array, shape (F, 4, 3)
        World foot targets, metres (LF RF LH RH).
    root_pos : array, shape (F, 3)
        World root position, metres.
    size : float
        The dog's size; ``offsets`` are size 1.
    offsets : array, shape (J, 3)
        Size-1 rest offsets of every joint from its parent, metres.
    axial : array of int, shape (13,)
        Joint indices of :data:`AXIAL`.
    legs : array of int, shape (4, 5)
        Per leg, joint indices of :data:`FORE_CHAIN` / :data:`HIND_CHAIN`
        (hind rows padded with -1).
    shape : array, shape (11,)
        Carriage constants: neck shares (3), tail wag (4), tail pitch (4).
    still : array of int, shape (S,)
        The joints that neither this kernel nor :func:`pose_legs` turns.
    Q : array of float32, shape (F, J, 4)
        Out: local rotations, quaternions (x, y, z, w).
    d : array, shape (3, 4, F)
        Out: each foot target minus its leg's attachment (scapula top, hip
        joint), in the girdle's frame (chest, pelvis), size-1 metres; the
        component axis first, so that the IK's arrays are contiguous.
    girdle : array, shape (F, 2, 4)
        Out: world rotations of chest and pelvis, quaternions (x, y, z, w).
    heading_of : array, shape (2, 2, F)
        Out: ``R[1, 0]`` and ``R[0, 0]`` of the chest's and the pelvis's world
        matrices, whose ``arctan2`` is their heading.
    """
    s = size
    R = np.empty((5, 3, 3))
    # World frames of spine_mid (= root's), spine_front, chest, spine_rear, pelvis.
    W = np.empty((5, 3, 3))
    P = np.empty((5, 3))  # and their world positions
    a3 = np.empty(3)
    pitch = [_qy(shape[7 + k]) for k in range(4)]  # the tail's carriage: constant
    for f in range(len(heading)):
        h = heading[f]
        for j in still:
            _put(Q, f, j, (0.0, 0.0, 0.0, 1.0))
        q_root = _f32(_qmul(_qz(h), _qx(-lean[f])))
        fl = flex[f]
        q_sf = _spine_joint(spine[f, 0] - h, 0.6 * fl)
        q_chj = _spine_joint(spine[f, 1] - spine[f, 0], 0.4 * fl)
        q_sr = _spine_joint(spine[f, 2] - h, -0.6 * fl)
        q_pej = _spine_joint(spine[f, 3] - spine[f, 2], -0.4 * fl)
        _put(Q, f, axial[0], q_root)
        _put(Q, f, axial[2], q_sf)
        _put(Q, f, axial[3], q_chj)
        _put(Q, f, axial[4], q_sr)
        _put(Q, f, axial[5], q_pej)
        nod = 0.03 * math.sin(4 * np.pi * phase[f]) * level[f]
        # The libm's sine is odd and its cosine even, bit for bit: a rotation by minus
        # an angle is the other's conjugate, not two more calls.
        q_nod = _qy(nod)
        q_n1 = _qz(shape[0] * head[f])
        _put(Q, f, axial[6], _qmul(q_n1, q_nod))
        # neck1 and neck2 take the same share: one sine and cosine for both.
        _put(Q, f, axial[7], q_n1 if shape[1] == shape[0] else _qz(shape[1] * head[f]))
        _put(Q, f, axial[8], _qmul(_qz(shape[2] * head[f]), (0.0, -q_nod[1], 0.0, q_nod[3])))
        prev = spine[f, 3]
        for k in range(4):
            wag = shape[3 + k] * math.sin(2 * np.pi * phase[f] - 0.7 * k)
            _put(Q, f, axial[9 + k], _qmul(_qz(tail[f, k] - prev + wag), pitch[k]))
            prev = tail[f, k]

        # Girdle world frames by forward kinematics of the (rounded) spine.
        _matrix(q_root, W[0])
        _matrix(q_sf, R[1])
        _matrix(q_chj, R[2])
        _matrix(q_sr, R[3])
        _matrix(q_pej, R[4])
        _matmul(W[0], R[1], W[1])
        _matmul(W[1], R[2], W[2])
        _matmul(W[0], R[3], W[3])
        _matmul(W[3], R[4], W[4])
        _along(root_pos[f], W[0], offsets[axial[1]], s, P[0])
        _along(P[0], W[0], offsets[axial[2]], s, P[1])
        _along(P[1], W[1], offsets[axial[3]], s, P[2])
        _along(P[0], W[0], offsets[axial[4]], s, P[3])
        _along(P[3], W[3], offsets[axial[5]], s, P[4])
        q_ch = _qmul(_qmul(q_root, q_sf), q_chj)
        q_pe = _qmul(_qmul(q_root, q_sr), q_pej)
        for c in range(4):
            girdle[f, 0, c] = q_ch[c]
            girdle[f, 1, c] = q_pe[c]
        for g in range(2):
            Wg = W[2 + 2 * g]
            heading_of[g, 0, f] = Wg[1, 0]
            heading_of[g, 1, f] = Wg[0, 0]
        for li in range(4):
            g = 2 if li < 2 else 4
            Wg = W[g]
            _along(P[g], Wg, offsets[legs[li, 0]], s, a3)
            v0 = target[f, li, 0] - a3[0]
            v1 = target[f, li, 1] - a3[1]
            v2 = target[f, li, 2] - a3[2]
            for i in range(3):
                d[i, li, f] = (Wg[0, i] * v0 + Wg[1, i] * v1 + Wg[2, i] * v2) / s


@jit
def pose_legs(
    fore_alpha: NDArray[np.float64],
    fore_theta: NDArray[np.float64],
    hind_alpha: NDArray[np.float64],
    hind_theta: NDArray[np.float64],
    yaw: NDArray[np.float64],
    girdle: NDArray[np.float64],
    legs: NDArray[np.intp],
    Q: NDArray[np.float32],
) -> None:
    """The legs' local rotations of F frames from their IK solution, in place.

    Parameters
    ----------
    fore_alpha, hind_alpha : array, shape (2, F)
        Each fore (LF RF) and hind (LH RH) leg's abduction about its girdle's
        x axis, radians.
    fore_theta : array, shape (2, F, 4)
        In-plane bone directions (:class:`quadwalk.body.ik.LegSolution`) of
        scapula, humerus, radius, metacarpus, radians.
    hind_theta : array, shape (2, F, 3)
        The same of femur, tibia, metatarsus.
    yaw : array, shape (2, F)
        World heading of chest and pelvis, radians: the paws keep it.
    girdle : array, shape (F, 2, 4)
        World rotations of chest and pelvis (from :func:`pose_torso`).
    legs : array of int, shape (4, 5)
        As for :func:`pose_torso`.
    Q : array of float32, shape (F, J, 4)
        Out: the leg joints' rows.
    """
    for f in range(fore_alpha.shape[1]):
        # Paws keep their girdle's heading: one yaw for each pair of legs.
        yaws = (_qz(yaw[0, f]), _qz(yaw[1, f]))
        for li in range(4):
            ix = legs[li]
            if li < 2:
                th = fore_theta[li, f]
                q_a = _qx(fore_alpha[li, f])
                q_top = _qy(-th[0])
                _put(Q, f, ix[0], _qmul(q_a, q_top))
                for b in range(1, 4):
                    _put(Q, f, ix[b], _qy(-(th[b] - th[b - 1])))
                q_end = _qy(-th[3])
                g, nb = 0, 4
            else:
                th = hind_theta[li - 2, f]
                q_a = _qx(hind_alpha[li - 2, f])
                q_top = _qy(-th[0])
                _put(Q, f, ix[0], _qmul(q_a, q_top))
                # The metatarsus turns back by the tibia's angle (th_f - th_t is
                # -(th_t - th_f) exactly), and ends parallel to the femur.
                q_tib = _qy(-(th[1] - th[0]))
                _put(Q, f, ix[1], q_tib)
                _put(Q, f, ix[2], (0.0, -q_tib[1], 0.0, q_tib[3]))
                q_end = q_top
                g, nb = 1, 3
            # Keep the paw level with the girdle's heading, whatever the lean.
            qg = (girdle[f, g, 0], girdle[f, g, 1], girdle[f, g, 2], girdle[f, g, 3])
            x1, y1, z1, w1 = _qmul(_qmul(qg, q_a), q_end)
            q_inv = (x1 * -1.0, y1 * -1.0, z1 * -1.0, w1 * 1.0)
            _put(Q, f, ix[nb], _qmul(q_inv, yaws[g]))


@jit
def swing_feet(
    footholds: NDArray[np.float64],
    step: NDArray[np.intp],
    down: NDArray[np.bool_],
    w: NDArray[np.float64],
    xy: NDArray[np.float64],
    contact: NDArray[np.bool_],
    swing: NDArray[np.float64],
) -> None:
    """One leg's ground-plane foot positions, contact and swing progress, in place.

    Parameters
    ----------
    footholds : array, shape (K, 2)
        The leg's footholds in order, metres.
    step : array of int, shape (F,)
        Index into ``footholds`` of the step under way (the foot leaves
        ``footholds[step]`` for ``footholds[step + 1]``).
    down, w : array, shape (F,)
        In stance; swing progress in [0, 1) (0 in stance).
    xy : array, shape (F, 2)
        Out: foot position on the ground plane, metres.
    contact, swing : array, shape (F,)
        Out: ``down`` and ``w``, with a swing between coinciding footholds
        (the body stands) turned into stance.
    """
    for f in range(len(step)):
        k = step[f]
        ax, ay = footholds[k, 0], footholds[k, 1]
        bx, by = footholds[k + 1, 0], footholds[k + 1, 1]
        d, u = down[f], w[f]
        if not d and ax == bx and ay == by:
            d, u = True, 0.0
        blend = u * u * u * (10.0 + u * (-15.0 + 6.0 * u))  # schedule.min_jerk
        xy[f, 0] = ax + blend * (bx - ax)
        xy[f, 1] = ay + blend * (by - ay)
        contact[f] = d
        swing[f] = u


@jit
def _locate(s: float, s1: NDArray[np.float64], closed: bool, hint: int) -> tuple:
    """(segment, arc length within the lap, whole laps, next hint) of one arc length ``s``.

    The segment is the first ending after ``s`` (searchsorted side="right"), searched
    from ``hint``, the last answer: samples come in runs along the path.
    """
    L = s1[-1]
    M = len(s1)
    if closed and L > 0:
        lap = np.floor(s / L)
        s_loc = s - lap * L
    else:
        lap = 0.0
        s_loc = min(max(s, 0.0), L)
    j = hint
    while j > 0 and s1[j - 1] > s_loc:
        j -= 1
    while j < M and s1[j] <= s_loc:
        j += 1
    return min(j, M - 1), s_loc, lap, j


@jit
def path_headings(
    s: NDArray[np.float64],
    s0: NDArray[np.float64],
    s1: NDArray[np.float64],
    heading0: NDArray[np.float64],
    curvature: NDArray[np.float64],
    closed: bool,
    turn_per_lap: float,
    heading: NDArray[np.float64],
) -> None:
    """Unwrapped path heading at arc lengths ``s``, in place (``Path.locate`` and the
    heading of ``Path.evaluate`` in one pass).

    Parameters
    ----------
    s : array, shape (N,)
        Arc lengths, metres.
    s0, s1, heading0, curvature : array, shape (M,)
        The path's segments: start and end arc lengths, start headings (rad),
        curvatures (1/m).
    closed, turn_per_lap : bool, float
        A loop repeats, its heading growing by ``turn_per_lap`` radians a lap;
        an open path clamps ``s`` to its length.
    heading : array, shape (N,)
        Out: radians.
    """
    seg = 0
    for n in range(len(s)):
        j, s_loc, lap, seg = _locate(s[n], s1, closed, seg)
        t = s_loc - s0[j]
        h = heading0[j] + curvature[j] * t
        heading[n] = h + lap * turn_per_lap if closed else h


@jit
def path_locate(
    s: NDArray[np.float64],
    s0: NDArray[np.float64],
    s1: NDArray[np.float64],
    closed: bool,
    seg: NDArray[np.intp],
    t: NDArray[np.float64],
    lap: NDArray[np.float64],
) -> None:
    """Segment, distance into it and lap of arc lengths ``s`` (``Path.locate``), in place.

    Parameters
    ----------
    s : array, shape (N,)
        Arc lengths, metres.
    s0, s1 : array, shape (M,)
        The segments' start and end arc lengths, metres.
    closed : bool
        A loop repeats; an open path clamps ``s`` to its length.
    seg, t, lap : array, shape (N,)
        Out: segment index, metres from its start, whole laps before it.
    """
    j = 0
    for n in range(len(s)):
        i, s_loc, k, j = _locate(s[n], s1, closed, j)
        seg[n] = i
        t[n] = s_loc - s0[i]
        lap[n] = k


@jit
def path_points(
    seg: NDArray[np.intp],
    t: NDArray[np.float64],
    lap: NDArray[np.float64],
    affine: tuple,
    heading0: NDArray[np.float64],
    curvature: NDArray[np.float64],
    is_arc: NDArray[np.bool_],
    turn_per_lap: float,
    xy: NDArray[np.float64],
    heading: NDArray[np.float64],
    kappa: NDArray[np.float64],
) -> None:
    """Position, heading and curvature at located arc lengths (``Path.evaluate``), in place.

    Parameters
    ----------
    seg, t, lap : array, shape (N,)
        From :func:`path_locate`.
    affine : tuple of 5 arrays, shape (M,)
        The path's ``p = A + t B + rho (sin h, -cos h)`` per segment: Ax, Ay,
        Bx, By, rho (lines: rho = 0; arcs: B = 0).
    heading0, curvature, is_arc : array, shape (M,)
        The segments' start headings (rad), curvatures (1/m), kinds.
    turn_per_lap : float
        Heading gained a lap, radians (0 for open paths).
    xy, heading, kappa : array, shape (N, 2), (N,), (N,)
        Out: metres, radians (unwrapped), 1/m.
    """
    Ax, Ay, Bx, By, rho = affine
    for n in range(len(seg)):
        j = seg[n]
        k = curvature[j]
        h = heading0[j] + k * t[n]
        x = Ax[j] + t[n] * Bx[j]
        y = Ay[j] + t[n] * By[j]
        if is_arc[j]:  # trigonometry only on arcs (on lines rho = 0)
            x += rho[j] * math.sin(h)
            y -= rho[j] * math.cos(h)
        xy[n, 0] = x
        xy[n, 1] = y
        heading[n] = h + lap[n] * turn_per_lap
        kappa[n] = k
