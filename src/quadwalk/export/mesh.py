"""A procedural dog mesh around the skeleton's rest pose, with smooth skin weights.

The mesh is a set of closed lofted tubes, one per part: trunk (deep chest,
tucked-up belly, rounded rump), neck, head (skull, stop, snout), nose, eyes,
drop ears, a tapering tail, four legs tapering from the body to the paws, and
four flattened paws whose soles lie at the paw joints' height (the foot's
ground contact point) while the leg is vertical, as it is in the rest pose.
Each tube is a sequence of elliptical (slightly egg-shaped) rings along a
centreline, closed by a pole at either end; the parts overlap where they join,
so no part's bending can open a hole into another.

Frames and units are the skeleton's: metres, dog facing +x, +y its left, +z
up, rest (bind) pose with every local rotation the identity. Dimensions are
those of the Labrador-sized skeleton and scale with ``skeleton.size``.

Skin weights: along every tube the weights are a function of the position
along its chain of joints. Between the segment owned by one joint and the
next, the weight moves from one to the other by a smoothstep over a blend
zone centred on the joint (a few centimetres, e.g. the elbow or the spine
joints), so a bending joint bends the skin over a finite length instead of
folding it at a crease. At most two or three joints influence a vertex;
the four-slot arrays are padded with joint 0 and weight 0.

Skinning is linear blend skinning: vertex ``v`` (rest position ``p``) goes to
``sum_k w_k (R_k (p - p0_k) + P_k)`` with ``R_k``, ``P_k`` the world rotation
and position of joint ``k`` in the frame and ``p0_k`` its rest position (the
inverse bind transform is a pure translation because rest rotations are the
identity).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.interpolate import CubicSpline, PchipInterpolator

from quadwalk.body.skeleton import LEGS, Skeleton


def srgb_to_linear(c: ArrayLike) -> NDArray[np.float64]:
    """sRGB-encoded colour components (0..1) to linear RGB, same shape."""
    c = np.asarray(c, dtype=float)
    return np.where(c <= 0.04045, c / 12.92, ((c + 0.055) / 1.055) ** 2.4)


#: Part colours, linear RGB (a yellow Labrador).
COLORS: dict[str, NDArray[np.float64]] = {
    "coat": srgb_to_linear([0.80, 0.60, 0.33]),
    "belly": srgb_to_linear([0.92, 0.80, 0.58]),
    "ear": srgb_to_linear([0.68, 0.47, 0.24]),
    "paw": srgb_to_linear([0.36, 0.25, 0.16]),
    "nose": srgb_to_linear([0.06, 0.05, 0.05]),
    "eye": srgb_to_linear([0.09, 0.05, 0.03]),
}


@dataclass(frozen=True, eq=False)
class DogMesh:
    """A skinned triangle mesh in the rest pose.

    Parameters
    ----------
    positions : array, shape (V, 3), float32
        Rest-pose vertex positions, world metres.
    normals : array, shape (V, 3), float32
        Unit outward vertex normals.
    colors : array, shape (V, 3), float32
        Linear RGB in [0, 1].
    indices : array, shape (T, 3), uint32
        Counter-clockwise (outward-facing) triangles.
    joints : array, shape (V, 4), uint16
        Joint indices of up to four influences (unused slots: 0).
    weights : array, shape (V, 4), float32
        Influence weights, non-negative, each row sums to 1 (unused slots: 0).
    part : array, shape (V,), uint8
        Index into ``part_names`` of the part each vertex belongs to.
    part_names : tuple of str
        Names of the parts (``trunk``, ``neck``, ``head``, ``LF_leg``, ...).
    """

    positions: NDArray[np.float32]
    normals: NDArray[np.float32]
    colors: NDArray[np.float32]
    indices: NDArray[np.uint32]
    joints: NDArray[np.uint16]
    weights: NDArray[np.float32]
    part: NDArray[np.uint8]
    part_names: tuple[str, ...]

    @property
    def n_vertices(self) -> int:
        return len(self.positions)

    @property
    def n_triangles(self) -> int:
        return len(self.indices)


# ---------------------------------------------------------------------------
# Geometry helpers


def _smoothstep(x: NDArray[np.float64]) -> NDArray[np.float64]:
    x = np.clip(x, 0.0, 1.0)
    return x * x * (3.0 - 2.0 * x)


def _profile(knots: Sequence[float], values: Sequence[float], u: NDArray) -> NDArray:
    """Shape-preserving cubic (PCHIP) through ``(knots, values)`` at ``u``, clamped at the ends."""
    k = np.asarray(knots, dtype=float)
    return PchipInterpolator(k, np.asarray(values, dtype=float))(np.clip(u, k[0], k[-1]))


def _stations(u0: float, u1: float, n: int) -> NDArray[np.float64]:
    """``n`` parameters from ``u0`` to ``u1``, denser towards both ends (for the caps)."""
    t = np.linspace(0.0, 1.0, n)
    t = 0.35 * t + 0.65 * (1.0 - np.cos(np.pi * t)) / 2.0
    return u0 + (u1 - u0) * t


def _caps(u: NDArray, e0: float, e1: float) -> NDArray[np.float64]:
    """Radius factor rounding both ends of a tube into half-ellipsoids of lengths e0, e1."""
    a = np.clip((u - u[0]) / e0, 0.0, 1.0) if e0 > 0 else np.ones_like(u)
    b = np.clip((u[-1] - u) / e1, 0.0, 1.0) if e1 > 0 else np.ones_like(u)
    return np.sqrt(1.0 - (1.0 - a) ** 2) * np.sqrt(1.0 - (1.0 - b) ** 2)


@dataclass
class _Tube:
    """A closed lofted tube: positions, triangles, per-vertex station and ring angle."""

    positions: NDArray[np.float64]  # (N, 3)
    faces: NDArray[np.int64]  # (T, 3)
    station: NDArray[np.int64]  # (N,) station index of each vertex
    sin_phi: NDArray[np.float64]  # (N,) sine of the ring angle (+1 towards V)


def _tube(
    center: NDArray,
    U: NDArray,
    V: NDArray,
    a: NDArray,
    b: NDArray,
    n: int,
    egg: NDArray | float = 0.0,
    flat_bottom: float = 1.0,
) -> _Tube:
    """Loft rings ``center + a cos(phi) (1 + egg sin(phi)) U + b sin(phi) V``.

    Parameters
    ----------
    center, U, V : array, shape (S, 3)
        Ring centres and the in-plane unit axes of the half-widths ``a`` and ``b``.
    a, b : array, shape (S,)
        Half-widths, metres. The first and last stations become single poles.
    n : int
        Vertices per ring.
    egg : float or array, shape (S,)
        Widening towards +V (and narrowing towards -V) of the ring.
    flat_bottom : float
        Exponent < 1 flattens the -V side of the ring (a sole).
    """
    S = len(center)
    phi = 2.0 * np.pi * np.arange(n) / n
    c, s = np.cos(phi), np.sin(phi)
    sv = np.where(s < 0, -(np.abs(s) ** flat_bottom), s)
    egg = np.broadcast_to(np.asarray(egg, dtype=float), (S,))
    ia = slice(1, S - 1)
    wa = a[ia, None] * c * (1.0 + egg[ia, None] * s)
    wb = b[ia, None] * sv
    rings = center[ia, None] + wa[..., None] * U[ia, None] + wb[..., None] * V[ia, None]
    m = S - 2
    pos = np.concatenate([center[:1], rings.reshape(-1, 3), center[-1:]])
    station = np.concatenate([[0], np.repeat(np.arange(1, S - 1), n), [S - 1]])
    sin_phi = np.concatenate([[0.0], np.tile(s, m), [0.0]])

    k = np.arange(n)
    k1 = (k + 1) % n
    ring = 1 + np.arange(m)[:, None] * n  # (m, 1) first vertex of each ring
    q0 = ring[:-1] + k
    q1 = ring[1:] + k
    q2 = ring[1:] + k1
    q3 = ring[:-1] + k1
    quads = np.concatenate(
        [np.stack([q0, q1, q2], -1).reshape(-1, 3), np.stack([q0, q2, q3], -1).reshape(-1, 3)]
    )
    pole1 = 1 + m * n
    fan0 = np.stack([np.zeros(n, int), 1 + k, 1 + k1], -1)
    last = 1 + (m - 1) * n
    fan1 = np.stack([np.full(n, pole1), last + k1, last + k], -1)
    faces = np.concatenate([fan0, quads, fan1])
    # Make the winding outward-facing (positive enclosed volume).
    p = pos[faces]
    vol = np.einsum("ij,ij->i", p[:, 0], np.cross(p[:, 1], p[:, 2])).sum()
    if vol < 0:
        faces = faces[:, ::-1]
    return _Tube(pos, faces, station, sin_phi)


def _axis_frames(T: NDArray, side: NDArray) -> tuple[NDArray, NDArray]:
    """Unit ring axes (U, V): U is ``side`` made orthogonal to the tangents T, V = T x U."""
    T = T / np.linalg.norm(T, axis=-1, keepdims=True)
    U = side - np.einsum("...i,...i->...", side, T)[..., None] * T
    U /= np.linalg.norm(U, axis=-1, keepdims=True)
    return U, np.cross(T, U)


def _chain_weights(
    u: NDArray, boundaries: Sequence[float], widths: Sequence[float], joints: Sequence[int], J: int
) -> NDArray[np.float64]:
    """Dense skin weights (N, J) along a chain parameter ``u``.

    Segment ``i`` (between ``boundaries[i-1]`` and ``boundaries[i]``) belongs
    to ``joints[i]``; across each boundary the weight passes from one joint
    to the next by a smoothstep of half-width ``widths[i]``.
    """
    g = [np.ones_like(u)]
    for b, w in zip(boundaries, widths, strict=True):
        g.append(_smoothstep((u - (b - w)) / (2.0 * w)))
    g.append(np.zeros_like(u))
    W = np.zeros((len(u), J))
    for i, j in enumerate(joints):
        W[:, j] += np.maximum(g[i] - g[i + 1], 0.0)
    return W


def _normals(pos: NDArray, faces: NDArray) -> NDArray[np.float64]:
    """Area-weighted unit vertex normals, shape (N, 3)."""
    p = pos[faces]
    fn = np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])
    N = np.zeros_like(pos)
    for c in range(3):
        np.add.at(N, faces[:, c], fn)
    n = np.linalg.norm(N, axis=1, keepdims=True)
    return N / np.where(n > 0, n, 1.0)


class _Builder:
    """Collects parts into one mesh."""

    def __init__(self, J: int) -> None:
        self.J = J
        self.parts: list[tuple[str, _Tube, NDArray, NDArray]] = []

    def add(self, name: str, tube: _Tube, weights: NDArray, colors: NDArray) -> None:
        self.parts.append((name, tube, weights, np.broadcast_to(colors, tube.positions.shape)))

    def build(self) -> DogMesh:
        pos, nrm, col, idx, wts, part = [], [], [], [], [], []
        base = 0
        for i, (_, tube, w, c) in enumerate(self.parts):
            pos.append(tube.positions)
            nrm.append(_normals(tube.positions, tube.faces))
            col.append(c)
            idx.append(tube.faces + base)
            wts.append(w)
            part.append(np.full(len(tube.positions), i))
            base += len(tube.positions)
        dense = np.concatenate(wts)
        # The four largest influences, renormalised.
        order = np.argsort(-dense, axis=1, kind="stable")[:, :4]
        w4 = np.take_along_axis(dense, order, axis=1)
        w4 = np.where(w4 > 1e-4, w4, 0.0)
        w4 /= w4.sum(axis=1, keepdims=True)
        j4 = np.where(w4 > 0, order, 0)
        w32 = w4.astype(np.float32)
        # Put the float32 rounding residue on the largest weight: rows sum to 1 in float32.
        w32[:, 0] += np.float32(1.0) - w32.sum(axis=1, dtype=np.float32)
        normals = np.concatenate(nrm)
        return DogMesh(
            positions=np.concatenate(pos).astype(np.float32),
            normals=(normals / np.linalg.norm(normals, axis=1, keepdims=True)).astype(np.float32),
            colors=np.clip(np.concatenate(col), 0.0, 1.0).astype(np.float32),
            indices=np.concatenate(idx).astype(np.uint32),
            joints=j4.astype(np.uint16),
            weights=w32,
            part=np.concatenate(part).astype(np.uint8),
            part_names=tuple(p[0] for p in self.parts),
        )


# ---------------------------------------------------------------------------
# The parts (size-1 dimensions, metres; scaled by skeleton.size at the end)

_X = np.array([1.0, 0.0, 0.0])
_Y = np.array([0.0, 1.0, 0.0])
_Z = np.array([0.0, 0.0, 1.0])


def _const_frames(S: int, U: NDArray, V: NDArray) -> tuple[NDArray, NDArray]:
    return np.tile(U, (S, 1)), np.tile(V, (S, 1))


def _trunk(sk: Skeleton, rest: NDArray, b: _Builder) -> None:
    """Trunk along x: rounded rump, level back, tucked belly, deep chest, prosternum."""
    n, S = 48, 84
    x = _stations(-0.375, 0.385, S)
    kx = [-0.375, -0.33, -0.28, -0.20, -0.10, 0.0, 0.10, 0.20, 0.28, 0.34, 0.385]
    top = _profile(kx, [0.50, 0.535, 0.545, 0.543, 0.545, 0.55, 0.565, 0.585, 0.585, 0.55, 0.50], x)
    bot = _profile(kx, [0.43, 0.39, 0.37, 0.378, 0.372, 0.35, 0.31, 0.285, 0.29, 0.33, 0.43], x)
    hw = _profile(kx, [0.07, 0.085, 0.097, 0.09, 0.085, 0.095, 0.11, 0.12, 0.115, 0.095, 0.06], x)
    egg = _profile(kx, [0.1, 0.1, 0.1, 0.1, 0.1, 0.15, 0.22, 0.26, 0.26, 0.2, 0.1], x)
    cap = _caps(x, 0.06, 0.05)
    oz = rest[sk.index("spine_mid"), 2] - 0.46  # keyframes are for the spine 0.46 m up
    center = np.stack([x, np.zeros(S), (top + bot) / 2 + oz], -1)
    U, V = _const_frames(S, _Y, _Z)
    tube = _tube(center, U, V, hw * cap, (top - bot) / 2 * cap, n, egg)
    xv = tube.positions[:, 0]
    names = ("pelvis", "spine_rear", "spine_mid", "spine_front", "chest")
    js = [sk.index(nm) for nm in names]
    xb = [
        rest[sk.index("pelvis"), 0],
        rest[sk.index("spine_rear"), 0],
        rest[sk.index("spine_front"), 0],
        rest[sk.index("chest"), 0],
    ]
    W = _chain_weights(xv, xb, [0.06, 0.06, 0.06, 0.06], js, b.J)
    # Lighter underside between the elbows and the thighs.
    belly = _smoothstep((-tube.sin_phi - 0.35) / 0.45) * _smoothstep((xv + 0.22) / 0.08)
    belly *= _smoothstep((0.30 - xv) / 0.08)
    col = COLORS["coat"] + belly[:, None] * (COLORS["belly"] - COLORS["coat"])
    b.add("trunk", tube, W, col)


def _spline_chain(points: NDArray, S: int) -> tuple[NDArray, NDArray, NDArray, NDArray]:
    """Centreline through ``points`` (chord-length cubic): stations, tangents, u, knot u."""
    d = np.linalg.norm(np.diff(points, axis=0), axis=1)
    knots = np.concatenate([[0.0], np.cumsum(d)])
    cs = CubicSpline(knots, points, bc_type="natural")
    u = _stations(0.0, knots[-1], S)
    return cs(u), cs(u, 1), u, knots


def _neck(sk: Skeleton, rest: NDArray, b: _Builder) -> None:
    """Neck from inside the chest up to the back of the skull."""
    n, S = 36, 26
    n1, n2, hd = (rest[sk.index(k)] for k in ("neck1", "neck2", "head"))
    # start inside the chest on the line of the neck, so the tube does not fold at its base
    pts = np.array([n1 + 0.9 * (n1 - n2), n1, n2, hd, hd + np.array([0.02, 0.0, 0.035])])
    center, T, u, kn = _spline_chain(pts, S)
    U, V = _axis_frames(T, np.tile(_Y, (S, 1)))
    if V[S // 2, 2] < 0:
        V = -V
    a = _profile(kn, [0.07, 0.078, 0.062, 0.05, 0.045], u)
    bb = _profile(kn, [0.085, 0.098, 0.072, 0.058, 0.05], u)
    cap = _caps(u, 0.05, 0.03)
    tube = _tube(center, U, V, a * cap, bb * cap, n, 0.1)
    uv = u[tube.station]
    js = [sk.index(k) for k in ("chest", "neck1", "neck2", "head")]
    W = _chain_weights(uv, kn[1:4], [0.04, 0.04, 0.03], js, b.J)
    b.add("neck", tube, W, COLORS["coat"])


def _ellipsoid(center: ArrayLike, radii: ArrayLike, n: int = 16, S: int = 12) -> _Tube:
    """An ellipsoid as a tube along x with full caps."""
    c = np.asarray(center, dtype=float)
    r = np.asarray(radii, dtype=float)
    x = _stations(-r[0], r[0], S)
    f = np.sqrt(np.clip(1.0 - (x / r[0]) ** 2, 0.0, 1.0))
    centers = c + x[:, None] * _X
    U, V = _const_frames(S, _Y, _Z)
    return _tube(centers, U, V, r[1] * f, r[2] * f, n)


def _head(sk: Skeleton, rest: NDArray, b: _Builder) -> None:
    """Skull, stop and snout; nose, eyes and drop ears, all on the head joint."""
    J = b.J
    hd = rest[sk.index("head")]
    ox, oz = hd[0] - 0.48, hd[2] - 0.64  # keyframes below are for the head at (0.48, 0.64)
    n, S = 44, 44
    x = _stations(0.43, 0.718, S)
    kx = [0.43, 0.47, 0.52, 0.565, 0.595, 0.64, 0.69, 0.718]
    top = _profile(kx, [0.69, 0.725, 0.737, 0.722, 0.697, 0.686, 0.676, 0.666], x)
    bot = _profile(kx, [0.62, 0.600, 0.595, 0.598, 0.604, 0.608, 0.614, 0.625], x)
    hw = _profile(kx, [0.045, 0.060, 0.066, 0.056, 0.043, 0.036, 0.033, 0.028], x)
    cap = _caps(x, 0.035, 0.022)
    center = np.stack([x + ox, np.zeros(S), (top + bot) / 2 + oz], -1)
    U, V = _const_frames(S, _Y, _Z)
    head_w = np.zeros((1, J))
    head_w[0, sk.index("head")] = 1.0

    def rigid(t: _Tube) -> NDArray:
        return np.repeat(head_w, len(t.positions), axis=0)

    tube = _tube(center, U, V, hw * cap, (top - bot) / 2 * cap, n, -0.12)
    b.add("head", tube, rigid(tube), COLORS["coat"])
    nose = _ellipsoid([0.713 + ox, 0.0, 0.655 + oz], [0.016, 0.021, 0.016], 20, 12)
    b.add("nose", nose, rigid(nose), COLORS["nose"])
    for side in (1.0, -1.0):
        eye = _ellipsoid([0.588 + ox, side * 0.041, 0.690 + oz], [0.011, 0.011, 0.011], 12, 8)
        b.add("eye_" + ("L" if side > 0 else "R"), eye, rigid(eye), COLORS["eye"])
    for side in (1.0, -1.0):
        base = np.array([0.500 + ox, side * 0.050, 0.712 + oz])
        tip = np.array([0.478 + ox, side * 0.082, 0.598 + oz])
        Se = 14
        t = _stations(0.0, 1.0, Se)
        center = base + t[:, None] * (tip - base)
        # bulge outwards in the middle so the flap clears the cheek
        center[:, 1] += side * 0.012 * np.sin(np.pi * t)
        T = np.tile(tip - base, (Se, 1))
        U, V = _axis_frames(T, np.tile(_X, (Se, 1)))
        w = _profile([0, 0.3, 0.7, 1.0], [0.022, 0.034, 0.03, 0.016], t) * _caps(t, 0.12, 0.2)
        th = 0.007 * _caps(t, 0.12, 0.2)
        ear = _tube(center, U, V, w, th, 16)
        b.add("ear_" + ("L" if side > 0 else "R"), ear, rigid(ear), COLORS["ear"])


def _tail(sk: Skeleton, rest: NDArray, b: _Builder) -> None:
    """A thick-based tapering tail along the tail joints."""
    names = ("tail1", "tail2", "tail3", "tail4")
    tj = np.array([rest[sk.index(k)] for k in names])
    start = rest[sk.index("pelvis")] + np.array([-0.05, 0.0, 0.025])
    tip = tj[-1] + (tj[-1] - tj[-2]) * 0.9
    pts = np.vstack([start, tj, tip])
    n, S = 18, 30
    center, T, u, kn = _spline_chain(pts, S)
    U, V = _axis_frames(T, np.tile(_Y, (S, 1)))
    r = _profile(kn, [0.034, 0.032, 0.025, 0.018, 0.012, 0.005], u) * _caps(u, 0.015, 0.02)
    tube = _tube(center, U, V, r, r, n)
    uv = u[tube.station]
    js = [sk.index(k) for k in ("pelvis", *names)]
    W = _chain_weights(uv, kn[1:5], [0.025, 0.03, 0.03, 0.03], js, b.J)
    b.add("tail", tube, W, COLORS["coat"])


# Leg profiles along the chain of leg joints: knot t in joint units (t = k at the
# leg's k-th joint, fractions in between, t < 0 above the first joint along the
# first bone's line), forward half-width a, lateral half-width b and forward
# offset dx of the centreline, metres at size 1.
_FORE = np.array(
    [  # t, a, b, dx
        [-0.30, 0.045, 0.040, 0.0],
        [0.00, 0.055, 0.045, 0.0],
        [0.50, 0.058, 0.046, 0.0],
        [1.00, 0.050, 0.042, 0.0],
        [1.40, 0.040, 0.034, -0.004],
        [1.90, 0.031, 0.027, -0.006],
        [2.40, 0.026, 0.023, 0.0],
        [3.00, 0.023, 0.021, 0.0],
        [3.50, 0.020, 0.019, 0.0],
        [3.85, 0.018, 0.017, 0.0],
    ]
)
_HIND = np.array(
    [
        [-0.65, 0.060, 0.040, -0.010],
        [-0.30, 0.076, 0.050, -0.015],
        [0.00, 0.076, 0.050, -0.015],
        [0.50, 0.060, 0.042, -0.010],
        [0.90, 0.042, 0.033, 0.0],
        [1.00, 0.040, 0.032, 0.0],
        [1.35, 0.036, 0.028, -0.008],
        [1.70, 0.028, 0.022, -0.010],
        [2.00, 0.021, 0.019, -0.004],
        [2.20, 0.020, 0.018, 0.0],
        [2.60, 0.019, 0.017, 0.0],
        [2.85, 0.018, 0.017, 0.0],
    ]
)


def _leg(sk: Skeleton, rest: NDArray, b: _Builder, leg: str) -> None:
    """One leg tube from inside the body to inside its paw, and the paw."""
    fore = leg[1] == "F"
    bones = (
        ("scapula", "humerus", "radius", "metacarpus", "paw")
        if fore
        else (
            "femur",
            "tibia",
            "metatarsus",
            "paw",
        )
    )
    js = [sk.index(f"{leg}_{bn}") for bn in bones]
    zj = rest[js, 2]
    paw = rest[js[-1]]
    prof = _FORE if fore else _HIND
    n, S = 24, 52

    def z_of(t: NDArray) -> NDArray:
        """Height of chain parameter t (linear beyond the first joint)."""
        return np.where(t < 0, zj[0] - t * (zj[0] - zj[1]), np.interp(t, np.arange(len(zj)), zj))

    zk = z_of(prof[:, 0])
    u = _stations(-zk[0], -zk[-1], S)  # u = -z, growing downwards
    a = _profile(-zk, prof[:, 1], u) * _caps(u, 0.05, 0.012)
    bb = _profile(-zk, prof[:, 2], u) * _caps(u, 0.05, 0.012)
    dx = _profile(-zk, prof[:, 3], u)
    # The tube hangs straight below the leg's first joint (the rest pose).
    top_joint = rest[js[0]]
    center = np.stack([top_joint[0] + dx, np.full(S, top_joint[1]), -u], -1)
    U, V = _const_frames(S, _X, np.cross(-_Z, _X))
    tube = _tube(center, U, V, a, bb, n)
    zv = tube.positions[:, 2]
    girdle = sk.parents[js[0]]
    widths = [0.04, 0.045, 0.035, 0.02, 0.01] if fore else [0.06, 0.045, 0.025, 0.01]
    W = _chain_weights(-zv, list(-zj), widths, [girdle, *js], b.J)
    b.add(f"{leg}_leg", tube, W, COLORS["coat"])

    # The paw: flat sole at the paw joint's height, toes forward, rigid on the paw joint.
    Sp, n_p = 18, 24
    L0, L1 = (-0.03, 0.055) if fore else (-0.032, 0.058)
    xs = _stations(L0, L1, Sp)
    ktop = [L0, 0.0, 0.03, L1]
    top = _profile(ktop, [0.032, 0.042, 0.032, 0.018] if fore else [0.03, 0.04, 0.03, 0.017], xs)
    hw = _profile(ktop, [0.026, 0.031, 0.032, 0.024] if fore else [0.025, 0.03, 0.031, 0.023], xs)
    cap = _caps(xs, 0.02, 0.025)
    half_h = top / 2
    center = np.stack([paw[0] + xs, np.full(Sp, paw[1]), paw[2] + half_h], -1)
    U, V = _const_frames(Sp, _Y, _Z)
    pt = _tube(center, U, V, hw * cap, half_h * np.sqrt(cap), n_p, 0.0, flat_bottom=0.3)
    Wp = np.zeros((len(pt.positions), b.J))
    Wp[:, js[-1]] = 1.0
    b.add(f"{leg}_paw", pt, Wp, COLORS["paw"])


def dog_mesh(skeleton: Skeleton) -> DogMesh:
    """The procedural dog mesh in the skeleton's rest pose, with skin weights.

    Parameters
    ----------
    skeleton : Skeleton
        The dog skeleton (:func:`quadwalk.body.skeleton.dog_skeleton`); its
        ``size`` scales the mesh.

    Returns
    -------
    mesh : DogMesh
        About 25k triangles; positions in world metres, rest pose.
    """
    size = skeleton.size
    rest = skeleton.rest_positions / size  # build at size 1, scale at the end
    b = _Builder(len(skeleton))
    _trunk(skeleton, rest, b)
    _neck(skeleton, rest, b)
    _head(skeleton, rest, b)
    _tail(skeleton, rest, b)
    for leg in LEGS:
        _leg(skeleton, rest, b, leg)
    m = b.build()
    return DogMesh(
        positions=(m.positions * np.float32(size)).astype(np.float32),
        normals=m.normals,
        colors=m.colors,
        indices=m.indices,
        joints=m.joints,
        weights=m.weights,
        part=m.part,
        part_names=m.part_names,
    )


# ---------------------------------------------------------------------------
# Skinning


def skinning_matrices(anim, frames: ArrayLike) -> NDArray[np.float64]:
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


def _blend(mesh: DogMesh, A: NDArray) -> NDArray[np.float64]:
    """Per-vertex blended transforms, shape (f, V, 3, 4), from per-joint ones (f, J, 3, 4)."""
    w = mesh.weights.astype(np.float64)
    M = np.zeros((A.shape[0], mesh.n_vertices, 3, 4))
    for k in range(4):
        M += w[None, :, k, None, None] * A[:, mesh.joints[:, k]]
    return M


def skin_vertices(mesh: DogMesh, anim, frames: ArrayLike) -> NDArray[np.float32]:
    """Posed vertex positions by linear blend skinning.

    Parameters
    ----------
    mesh : DogMesh
    anim : Animation
        Its skeleton must be the one the mesh was built from.
    frames : array of int, shape (f,)
        Frame indices.

    Returns
    -------
    positions : array, shape (f, V, 3), float32
        World metres.
    """
    A = skinning_matrices(anim, frames)
    p = mesh.positions.astype(np.float64)
    out = np.empty((A.shape[0], mesh.n_vertices, 3), dtype=np.float32)
    for i in range(0, A.shape[0], 32):  # bounded memory: 32 frames at a time
        M = _blend(mesh, A[i : i + 32])
        out[i : i + 32] = np.einsum("fvab,vb->fva", M[..., :3], p) + M[..., 3]
    return out


def skin_normals(mesh: DogMesh, anim, frames: ArrayLike) -> NDArray[np.float32]:
    """Posed unit vertex normals (blended rotations applied to the rest normals).

    Returns
    -------
    normals : array, shape (f, V, 3), float32
    """
    A = skinning_matrices(anim, frames)
    nr = mesh.normals.astype(np.float64)
    out = np.empty((A.shape[0], mesh.n_vertices, 3), dtype=np.float32)
    for i in range(0, A.shape[0], 32):
        M = _blend(mesh, A[i : i + 32])
        v = np.einsum("fvab,vb->fva", M[..., :3], nr)
        out[i : i + 32] = v / np.linalg.norm(v, axis=-1, keepdims=True)
    return out
