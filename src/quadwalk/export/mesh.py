"""The default dog's skin: one organic mesh around the skeleton's rest pose and its
smooth skin weights.

The body is a signed-distance field: a smooth union (quadratic smooth minimum)
of a few dozen ellipsoids and round cones placed relative to the rest joints
(a deep rib cage and a tucked-up loin, withers, rump and buttocks, muscled
shoulders and thighs, tapering forearms and gaskins, slender pasterns, paws
with toes and a flat sole, a thick neck, skull, stop, muzzle, flews, cheeks,
nose and an otter tail hanging from the croup). It is sampled on a
regular grid (each part only inside its own bounding box), meshed by marching
cubes (``skimage.measure.marching_cubes``) and relaxed by a few Taubin
smoothing steps (volume-preserving). Each paw's sole is cut flat at its paw
joint's height, the foot's ground contact point, so the lowest vertices of a
paw lie on that plane in the rest pose. The two drop ears (lofted flaps
hanging from the skull's sides) and the two eyes are separate closed shells,
rigid on the head: at the grid's resolution a flap or an eye would not survive
marching cubes, and a smooth union would melt them into the head.

Frames and units are the skeleton's: metres, dog facing +x, +y its left, +z
up, rest (bind) pose with every local rotation the identity. The mesh is built
for the size-1 skeleton and scaled by ``skeleton.size`` (cached per skeleton
shape, so building it again is free).

Skin weights: every part of the field belongs to one joint. A vertex takes the
parts within a few centimetres of it (by their signed distances ``d``), each
with weight ``(1 - (d - d_min) / DELTA)^2`` (zero beyond ``DELTA``), summed per
joint, the four largest kept and normalised. So skin over a bending joint
(an elbow, the spine, the shoulder or the hip where a leg meets the trunk)
blends over a few centimetres instead of tearing; a leg vertex never takes a
weight from another leg.

Skinning is :mod:`quadwalk.skinning` (re-exported here): the one linear blend
skinning of the exporters' checks and the renderer; the glTF file carries the
same joints, weights and inverse bind matrices, so a glTF viewer computes the
same positions.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from functools import lru_cache
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.interpolate import PchipInterpolator

from quadwalk.body.skeleton import LEGS, Skeleton, dog_skeleton
from quadwalk.skinning import Skin, bone_matrices, skin_normals, skin_vertices, skinning_matrices

__all__ = [
    "COLORS",
    "DogMesh",
    "Skin",
    "bone_matrices",
    "dog_mesh",
    "skin_normals",
    "skin_vertices",
    "skinning_matrices",
    "srgb_to_linear",
]


def srgb_to_linear(c: ArrayLike) -> NDArray[np.float64]:
    """sRGB-encoded colour components (0..1) to linear RGB, same shape."""
    c = np.asarray(c, dtype=float)
    return np.where(c <= 0.04045, c / 12.92, ((c + 0.055) / 1.055) ** 2.4)


#: Part colours, linear RGB (a yellow Labrador).
COLORS: dict[str, NDArray[np.float64]] = {
    "coat": srgb_to_linear([0.84, 0.64, 0.38]),
    "belly": srgb_to_linear([0.93, 0.80, 0.58]),
    "ear": srgb_to_linear([0.74, 0.53, 0.29]),
    "paw": srgb_to_linear([0.76, 0.57, 0.34]),
    "pad": srgb_to_linear([0.17, 0.12, 0.10]),
    "nose": srgb_to_linear([0.07, 0.055, 0.05]),
    "eye": srgb_to_linear([0.10, 0.055, 0.03]),
    "lip": srgb_to_linear([0.25, 0.17, 0.13]),
}

#: Grid step of the distance field at size 1, metres.
GRID_STEP = 0.0098
#: Reach of the skin weights beyond the nearest part, size 1, metres.
DELTA = 0.028
TAUBIN_STEPS = 6
#: Blend radius of each leg into the body, size 1, metres.
LEG_BLEND = 0.04
#: Difference of distances to the two nearest legs over which the nearer takes over, m.
LEG_FADE = 0.06
#: Steps of weight diffusion over the surface (each spreads them about one edge).
WEIGHT_DIFFUSION = 80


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
        Index into ``part_names`` of the part each vertex is nearest.
    part_names : tuple of str
        Names of the parts (``trunk``, ``neck``, ``head``, ``nose``, ``LF_leg``,
        ``LF_paw``, ..., ``tail``, ``ear_L``, ``ear_R``, ``eye_L``, ``eye_R``).
    shell : array, shape (V,), uint8, optional
        Closed surface of each vertex: 0 the body, 1 and 2 the ears, 3 and 4 the
        eyes (None for a mesh from elsewhere).
    """

    positions: NDArray[np.float32]
    normals: NDArray[np.float32]
    colors: NDArray[np.float32]
    indices: NDArray[np.uint32]
    joints: NDArray[np.uint16]
    weights: NDArray[np.float32]
    part: NDArray[np.uint8]
    part_names: tuple[str, ...]
    shell: NDArray[np.uint8] | None = None

    @property
    def n_vertices(self) -> int:
        return len(self.positions)

    @property
    def n_triangles(self) -> int:
        return len(self.indices)


# ---------------------------------------------------------------------------
# Distance-field primitives (size-1 metres)


@dataclass(frozen=True)
class _Prim:
    """One part of the field: an ellipsoid (``radii``, axes ``R``) or a round cone
    (``a`` to ``b``, radii ``r``); ``k`` its blend radius into what came before."""

    kind: str  # "ell" | "cone"
    joint: int
    part: str
    color: str
    k: float
    a: tuple[float, float, float]  # ellipsoid centre / cone start
    b: tuple[float, float, float] = (0.0, 0.0, 0.0)  # cone end
    radii: tuple[float, float, float] = (0.0, 0.0, 0.0)  # ellipsoid semi-axes / (r_a, r_b, -)
    R: tuple[float, ...] = (1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0)  # ellipsoid axes, rows

    def bounds(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Axis-aligned box (lo, hi) outside which the part is farther than its radii."""
        if self.kind == "ell":
            M = np.reshape(self.R, (3, 3))
            ext = np.sqrt((M.T**2) @ np.square(self.radii))
            return np.asarray(self.a) - ext, np.asarray(self.a) + ext
        a, b = np.asarray(self.a), np.asarray(self.b)
        r = max(self.radii[0], self.radii[1])
        return np.minimum(a, b) - r, np.maximum(a, b) + r


def _ell(joint: int, part: str, c: ArrayLike, radii: ArrayLike, k: float, color: str = "coat",
         pitch: float = 0.0) -> _Prim:  # fmt: skip
    """An ellipsoid at ``c``, its x axis tilted down by ``pitch`` radians about y."""
    cp, sp = np.cos(pitch), np.sin(pitch)
    R = (cp, 0.0, -sp, 0.0, 1.0, 0.0, sp, 0.0, cp)  # rows: the local axes in world
    return _Prim("ell", joint, part, color, k, _t(c), radii=_t(radii), R=R)


def _cone(joint: int, part: str, a: ArrayLike, b: ArrayLike, ra: float, rb: float, k: float,
          color: str = "coat") -> _Prim:  # fmt: skip
    return _Prim("cone", joint, part, color, k, _t(a), _t(b), (ra, rb, 0.0))


def _t(v: ArrayLike) -> tuple[float, float, float]:
    x = np.asarray(v, dtype=float)
    return (float(x[0]), float(x[1]), float(x[2]))


def _distance(p: _Prim, x: NDArray, y: NDArray, z: NDArray) -> NDArray[np.float64]:
    """Signed distance (approximate, negative inside) of ``p`` at broadcast points."""
    if p.kind == "ell":
        M = np.reshape(p.R, (3, 3))
        dx, dy, dz = x - p.a[0], y - p.a[1], z - p.a[2]
        r = p.radii
        u = [(M[i, 0] * dx + M[i, 1] * dy + M[i, 2] * dz) for i in range(3)]
        k0 = np.sqrt(sum((u[i] / r[i]) ** 2 for i in range(3)))
        k1 = np.sqrt(sum((u[i] / (r[i] * r[i])) ** 2 for i in range(3)))
        return k0 * (k0 - 1.0) / np.maximum(k1, 1e-12)
    a, b = np.asarray(p.a), np.asarray(p.b)
    ba = b - a
    L2 = float(ba @ ba)
    dx, dy, dz = x - a[0], y - a[1], z - a[2]
    t = np.clip((dx * ba[0] + dy * ba[1] + dz * ba[2]) / L2, 0.0, 1.0)
    # distance to the axis point at t, minus the radius interpolated there
    d = np.sqrt((dx - t * ba[0]) ** 2 + (dy - t * ba[1]) ** 2 + (dz - t * ba[2]) ** 2)
    return d - (p.radii[0] + t * (p.radii[1] - p.radii[0]))


def _smin(a: NDArray, b: NDArray, k: float) -> NDArray[np.float64]:
    """Quadratic smooth minimum: the union of two fields with a fillet of radius about k."""
    if k <= 0:
        return np.minimum(a, b)
    h = np.maximum(k - np.abs(a - b), 0.0) / k
    return np.minimum(a, b) - h * h * k * 0.25


# ---------------------------------------------------------------------------
# The parts, relative to the rest joints (size 1)


def _lerp(a: NDArray, b: NDArray, t: float) -> NDArray[np.float64]:
    return a + t * (b - a)


def _off(p: NDArray, dx: float, dy: float, dz: float) -> NDArray[np.float64]:
    """``p`` moved by (dx, dy, dz) metres."""
    return p + np.array([dx, dy, dz])


def _parts(sk: Skeleton, rest: NDArray) -> tuple[list[_Prim], list[tuple[int, float]]]:
    """The field's parts in blending order, and the paws' sole cuts (paw joint, height)."""
    j = sk.index
    P = {n: rest[j(n)] for n in sk.names}
    Y = np.array([0.0, 1.0, 0.0])
    out: list[_Prim] = []
    add = out.append

    # Trunk: rib cage, chest and withers on the front joints, loin, croup and buttocks behind.
    sf, ch, sm, sr, pe = P["spine_front"], P["chest"], P["spine_mid"], P["spine_rear"], P["pelvis"]
    add(_ell(j("spine_front"), "trunk", _off(sf, 0.06, 0, -0.045), (0.18, 0.112, 0.148), 0.0))
    add(_ell(j("chest"), "trunk", _off(ch, 0.0, 0, -0.005), (0.13, 0.102, 0.118), 0.06))
    add(_ell(j("chest"), "trunk", _off(ch, -0.03, 0, 0.065), (0.13, 0.055, 0.05), 0.05))
    add(_ell(j("chest"), "trunk", _off(ch, 0.085, 0, -0.085), (0.065, 0.078, 0.09), 0.05))
    add(_ell(j("spine_mid"), "trunk", _off(sm, -0.02, 0, 0.03), (0.16, 0.088, 0.092), 0.07))
    add(_ell(j("spine_rear"), "trunk", _off(sr, 0.0, 0, 0.018), (0.12, 0.088, 0.085), 0.06))
    add(
        _ell(j("pelvis"), "trunk", _off(pe, 0.0, 0, 0.008), (0.115, 0.094, 0.094), 0.06, pitch=0.15)
    )
    add(_ell(j("pelvis"), "trunk", _off(pe, -0.07, 0, -0.045), (0.06, 0.082, 0.085), 0.05))

    # Neck into the chest, head on it.
    n1, n2, hd = P["neck1"], P["neck2"], P["head"]
    add(_cone(j("chest"), "neck", _off(ch, 0.02, 0, 0.0), n1, 0.10, 0.083, 0.05))
    add(_cone(j("neck1"), "neck", n1, n2, 0.083, 0.066, 0.04))
    throat = _off(n1, 0.04, 0, -0.05), _off(n2, 0.03, 0, -0.035)
    add(_cone(j("neck1"), "neck", *throat, 0.05, 0.04, 0.05))
    add(_cone(j("neck2"), "neck", n2, _off(hd, 0.0, 0, 0.02), 0.066, 0.056, 0.04))
    h = j("head")
    add(_ell(h, "head", _off(hd, 0.045, 0, 0.035), (0.078, 0.062, 0.062), 0.04))  # skull
    add(_ell(h, "head", _off(hd, 0.005, 0, 0.055), (0.04, 0.03, 0.03), 0.03))  # occiput
    add(_ell(h, "head", _off(hd, 0.158, 0, 0.018), (0.066, 0.04, 0.037), 0.03, pitch=0.06))
    for s in (1.0, -1.0):
        flews = _off(hd, 0.158, s * 0.019, -0.004)
        add(_ell(h, "head", flews, (0.058, 0.023, 0.027), 0.02))
        add(_ell(h, "head", _off(hd, 0.06, s * 0.034, 0.018), (0.048, 0.03, 0.04), 0.03))  # cheek
        add(_ell(h, "head", _off(hd, 0.10, s * 0.028, 0.072), (0.022, 0.02, 0.016), 0.02))  # brow
    add(_cone(h, "head", _off(hd, 0.06, 0, -0.01), _off(hd, 0.18, 0, -0.012), 0.028, 0.019, 0.025))
    add(_ell(h, "nose", _off(hd, 0.222, 0, 0.027), (0.017, 0.024, 0.018), 0.012, "nose"))

    # Tail: a thick root on the croup, then one round cone per tail joint.
    tails = [P[f"tail{k}"] for k in range(1, 5)]
    tip = tails[3] + 0.9 * (tails[3] - tails[2])
    add(_cone(j("pelvis"), "tail", _off(pe, -0.045, 0, 0.035), tails[0], 0.036, 0.032, 0.035))
    radii = (0.032, 0.027, 0.021, 0.015, 0.009)
    ends = [*tails, tip]
    for k in range(4):
        add(_cone(j(f"tail{k + 1}"), "tail", ends[k], ends[k + 1], radii[k], radii[k + 1], 0.015))

    cuts: list[tuple[int, float]] = []
    for leg in LEGS:
        s = 1.0 if leg[0] == "L" else -1.0
        L = f"{leg}_leg"
        if leg[1] == "F":
            S, H, E, W, F = (P[f"{leg}_{b}"] for b in ("scapula", "humerus", "radius",
                                                        "metacarpus", "paw"))  # fmt: skip
            js = [j(f"{leg}_{b}") for b in ("scapula", "humerus", "radius", "metacarpus", "paw")]
            # the shoulder flat against the chest wall, the upper arm a little outboard
            add(_ell(js[0], L, _lerp(S, H, 0.4) + s * 0.016 * Y, (0.078, 0.04, 0.115), 0.04))
            arm = _off(_lerp(H, E, 0.3), -0.005, s * 0.01, 0)
            add(_ell(js[1], L, arm, (0.062, 0.04, 0.085), 0.035))
            add(_cone(js[1], L, _off(H, 0.012, s * 0.008, 0.02), E, 0.045, 0.036, 0.03))
            add(_ell(js[2], L, _off(E, -0.018, 0, 0.005), (0.032, 0.03, 0.03), 0.02))  # olecranon
            add(_ell(js[2], L, _off(_lerp(E, W, 0.28), 0.006, 0, 0), (0.036, 0.032, 0.062), 0.03))
            add(_cone(js[2], L, E, _off(W, 0, 0, 0.01), 0.034, 0.021, 0.025))
            add(_ell(js[3], L, W, (0.023, 0.022, 0.022), 0.015))  # carpus
            add(_cone(js[3], L, W, _off(F, 0.008, 0, 0.032), 0.02, 0.018, 0.015))
            pad, toe_x, toe_r = (0.045, 0.032, 0.028), 0.041, 0.013
        else:
            Hp, T, M, F = (P[f"{leg}_{b}"] for b in ("femur", "tibia", "metatarsus", "paw"))
            js = [j(f"{leg}_{b}") for b in ("femur", "tibia", "metatarsus", "paw")]
            add(_ell(js[0], L, _off(_lerp(Hp, T, 0.38), -0.008, s * 0.004, 0),
                     (0.082, 0.05, 0.105), 0.04))  # fmt: skip
            add(_ell(js[1], L, _off(T, 0.012, 0, 0.0), (0.04, 0.038, 0.04), 0.03))  # stifle
            add(_ell(js[1], L, _off(_lerp(T, M, 0.3), -0.018, 0, 0), (0.05, 0.036, 0.072), 0.03))
            add(_cone(js[1], L, T, _off(M, -0.006, 0, 0), 0.038, 0.021, 0.025))
            add(_ell(js[2], L, _off(M, -0.02, 0, 0.012), (0.02, 0.017, 0.02), 0.012))  # hock
            add(_cone(js[2], L, M, _off(F, 0.005, 0, 0.03), 0.021, 0.018, 0.015))
            pad, toe_x, toe_r = (0.042, 0.030, 0.026), 0.038, 0.0125
        jp = js[-1]
        add(_ell(jp, f"{leg}_paw", _off(F, 0.016, 0, pad[2] * 0.72), pad, 0.02, "paw"))
        for dy, dx in ((0.011, 0.0), (0.028, -0.007)):
            for side in (1.0, -1.0):
                c = _off(F, toe_x + dx, side * dy, toe_r * 0.95)
                add(_ell(jp, f"{leg}_paw", c, (toe_r * 1.15, toe_r, toe_r), 0.009, "paw"))
        cuts.append((jp, float(F[2])))
    return out, cuts


# ---------------------------------------------------------------------------
# Field, marching cubes, smoothing


def _field(prims: Sequence[_Prim], cuts: Sequence[tuple[int, float]], rest: NDArray, h: float
           ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:  # fmt: skip
    """The body's distance field on a grid of step ``h``: (values (nx, ny, nz), origin (3,))."""
    los, his = zip(*(p.bounds() for p in prims), strict=True)
    lo = np.min(los, axis=0) - 4 * h
    hi = np.max(his, axis=0) + 4 * h
    n = np.ceil((hi - lo) / h).astype(int) + 1
    # The trunk, neck, head and tail make one field, each leg its own: a leg blends
    # smoothly into the body but only meets another leg by a plain union, so the
    # legs never web together between them.
    groups = {g: np.full(n, 1.0) for g in dict.fromkeys(_group(p.part) for p in prims)}
    axes = [lo[i] + h * np.arange(n[i]) for i in range(3)]
    for p in prims:
        plo, phi = p.bounds()
        margin = p.k + 2 * h
        i0 = np.clip(np.floor((plo - margin - lo) / h).astype(int), 0, n - 1)
        i1 = np.clip(np.ceil((phi + margin - lo) / h).astype(int) + 1, 1, n)
        x = axes[0][i0[0] : i1[0], None, None]
        y = axes[1][None, i0[1] : i1[1], None]
        z = axes[2][None, None, i0[2] : i1[2]]
        box = (slice(i0[0], i1[0]), slice(i0[1], i1[1]), slice(i0[2], i1[2]))
        G = groups[_group(p.part)]
        G[box] = _smin(G[box], _distance(p, x, y, z), p.k)
    body = groups.pop("")
    F = body.copy()
    for G in groups.values():
        F = np.minimum(F, _smin(body, G, LEG_BLEND))
    for joint, z0 in cuts:
        # the flat sole: everything of this paw's column below the paw joint is outside
        c = rest[joint]
        sel = [(axes[i] > c[i] - 0.09) & (axes[i] < c[i] + 0.09) for i in range(2)]
        zsel = axes[2] < z0 + 0.05
        box = np.ix_(sel[0], sel[1], zsel)
        F[box] = np.maximum(F[box], z0 - axes[2][zsel][None, None, :])
    # keep grid values off exactly zero: marching cubes would make zero-area triangles there
    F[np.abs(F) < 1e-9] = 1e-9
    return F, lo


def _laplacian_step(pos: NDArray, A: Any, deg: NDArray, lam: float) -> NDArray[np.float64]:
    return pos + lam * ((A @ pos) / deg[:, None] - pos)


def _adjacency(faces: NDArray, V: int) -> tuple[Any, NDArray[np.float64]]:
    """Sparse symmetric vertex adjacency (V, V) of a triangle mesh and the vertex degrees."""
    from scipy.sparse import coo_matrix

    e = np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]])
    A = coo_matrix((np.ones(len(e)), (e[:, 0], e[:, 1])), shape=(V, V)).tocsr()
    A = ((A + A.T) > 0).astype(float)
    return A, np.asarray(A.sum(axis=1)).ravel()


def _taubin(pos: NDArray, faces: NDArray, steps: int) -> NDArray[np.float64]:
    """Taubin's lambda|mu smoothing (umbrella operator): smooths without shrinking."""
    A, deg = _adjacency(faces, len(pos))
    for _ in range(steps):
        pos = _laplacian_step(pos, A, deg, 0.5)
        pos = _laplacian_step(pos, A, deg, -0.53)
    return pos


def _normals(pos: NDArray, faces: NDArray) -> NDArray[np.float64]:
    """Area-weighted unit vertex normals, shape (N, 3)."""
    p = pos[faces]
    fn = np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])
    N = np.zeros_like(pos)
    for c in range(3):
        np.add.at(N, faces[:, c], fn)
    n = np.linalg.norm(N, axis=1, keepdims=True)
    return N / np.where(n > 0, n, 1.0)


def _signed_volume(pos: NDArray, faces: NDArray) -> float:
    p = pos[faces]
    return float(np.einsum("ij,ij->i", p[:, 0], np.cross(p[:, 1], p[:, 2])).sum() / 6.0)


# ---------------------------------------------------------------------------
# Ears: thin lofted flaps (separate closed shells)


def _stations(u0: float, u1: float, n: int) -> NDArray[np.float64]:
    """``n`` parameters from ``u0`` to ``u1``, denser towards both ends (for the caps)."""
    t = np.linspace(0.0, 1.0, n)
    t = 0.35 * t + 0.65 * (1.0 - np.cos(np.pi * t)) / 2.0
    return u0 + (u1 - u0) * t


def _caps(u: NDArray, e0: float, e1: float) -> NDArray[np.float64]:
    """Radius factor rounding both ends of a tube into half-ellipsoids of lengths e0, e1."""
    a = np.clip((u - u[0]) / e0, 0.0, 1.0)
    b = np.clip((u[-1] - u) / e1, 0.0, 1.0)
    return np.sqrt(1.0 - (1.0 - a) ** 2) * np.sqrt(1.0 - (1.0 - b) ** 2)


def _tube(center: NDArray, U: NDArray, V: NDArray, a: NDArray, b: NDArray, n: int
          ) -> tuple[NDArray[np.float64], NDArray[np.int64]]:  # fmt: skip
    """Closed loft of elliptical rings ``center + a cos(phi) U + b sin(phi) V`` (S stations,
    the first and last become poles): positions (N, 3), outward triangles (T, 3)."""
    S = len(center)
    phi = 2.0 * np.pi * np.arange(n) / n
    ia = slice(1, S - 1)
    rings = (
        center[ia, None]
        + (a[ia, None] * np.cos(phi))[..., None] * U[ia, None]
        + (b[ia, None] * np.sin(phi))[..., None] * V[ia, None]
    )
    m = S - 2
    pos = np.concatenate([center[:1], rings.reshape(-1, 3), center[-1:]])
    k = np.arange(n)
    k1 = (k + 1) % n
    ring = 1 + np.arange(m)[:, None] * n
    q0, q1, q2, q3 = ring[:-1] + k, ring[1:] + k, ring[1:] + k1, ring[:-1] + k1
    quads = np.concatenate(
        [np.stack([q0, q1, q2], -1).reshape(-1, 3), np.stack([q0, q2, q3], -1).reshape(-1, 3)]
    )
    last = 1 + (m - 1) * n
    fan0 = np.stack([np.zeros(n, int), 1 + k, 1 + k1], -1)
    fan1 = np.stack([np.full(n, 1 + m * n), last + k1, last + k], -1)
    faces = np.concatenate([fan0, quads, fan1])
    if _signed_volume(pos, faces) < 0:
        faces = faces[:, ::-1]
    return pos, faces


def _ear(hd: NDArray, side: float) -> tuple[NDArray[np.float64], NDArray[np.int64]]:
    """A drop ear: set high on the skull's side, hanging close to the cheek, size 1."""
    base = hd + np.array([0.035, side * 0.036, 0.085])
    tip = hd + np.array([0.012, side * 0.074, -0.045])
    S = 16
    t = _stations(0.0, 1.0, S)
    center = base + t[:, None] * (tip - base)
    # bow outwards in the middle so the flap clears the cheek, and fold forward at the top
    center[:, 1] += side * 0.016 * np.sin(np.pi * t**0.8)
    center[:, 0] += 0.01 * np.sin(np.pi * t)
    T = np.tile(tip - base, (S, 1))
    T /= np.linalg.norm(T, axis=1, keepdims=True)
    # width across the flap runs roughly fore-aft; its thickness sideways
    U = np.tile(X_AXIS, (S, 1))
    U -= np.einsum("ij,ij->i", U, T)[:, None] * T
    U /= np.linalg.norm(U, axis=1, keepdims=True)
    V = np.cross(T, U)
    cap = _caps(t, 0.1, 0.22)
    w = PchipInterpolator([0, 0.25, 0.65, 1.0], [0.026, 0.037, 0.034, 0.02])(t) * cap
    th = 0.0065 * cap
    return _tube(center, U, V, w, th, 20)


def _eye(hd: NDArray, side: float) -> tuple[NDArray[np.float64], NDArray[np.int64]]:
    """An eyeball half sunk in the face at the stop, size 1."""
    c = hd + np.array([0.108, side * 0.036, 0.058])
    r = 0.0115
    t = _stations(-r, r, 10)
    f = np.sqrt(np.clip(1.0 - (t / r) ** 2, 0.0, 1.0))
    # the pupil looks forward and a little out: the sphere's axis
    axis = np.array([0.94, side * 0.34, 0.0])
    U = np.tile(np.cross([0.0, 0.0, 1.0], axis) / np.linalg.norm(axis), (10, 1))
    V = np.tile([0.0, 0.0, 1.0], (10, 1))
    return _tube(c + t[:, None] * axis / np.linalg.norm(axis), U, V, r * f, r * f, 14)


X_AXIS = np.array([1.0, 0.0, 0.0])


# ---------------------------------------------------------------------------
# Weights and colours


def _smoothstep(x: NDArray) -> NDArray[np.float64]:
    x = np.clip(x, 0.0, 1.0)
    return x * x * (3.0 - 2.0 * x)


def _part_distances(prims: Sequence[_Prim], pos: NDArray) -> NDArray[np.float64]:
    """Signed distance of every vertex to every part, shape (V, P)."""
    x, y, z = pos[:, 0], pos[:, 1], pos[:, 2]
    return np.stack([_distance(p, x, y, z) for p in prims], axis=1)


def _top4(dense: NDArray) -> tuple[NDArray[np.uint16], NDArray[np.float32]]:
    """The four largest weights of each row of (V, J), renormalised; empty slots (0, 0)."""
    order = np.argsort(-dense, axis=1, kind="stable")[:, :4]
    w4 = np.take_along_axis(dense, order, axis=1)
    w4 = np.where(w4 > 1e-3 * w4[:, :1], w4, 0.0)
    w4 /= w4.sum(axis=1, keepdims=True)
    j4 = np.where(w4 > 0, order, 0)
    w32 = w4.astype(np.float32)
    # put the float32 rounding residue on the largest weight: rows sum to 1 in float32
    w32[:, 0] += np.float32(1.0) - w32.sum(axis=1, dtype=np.float32)
    return j4.astype(np.uint16), w32


def _group(part: str) -> str:
    """Legs are kept apart: a vertex of one leg takes no weight from another."""
    return part[:2] if part[:2] in LEGS else ""


@dataclass(frozen=True, eq=False)
class _Built:
    positions: NDArray[np.float64]
    normals: NDArray[np.float64]
    colors: NDArray[np.float64]
    faces: NDArray[np.int64]
    joints: NDArray[np.uint16]
    weights: NDArray[np.float32]
    part: NDArray[np.uint8]
    part_names: tuple[str, ...]
    shell: NDArray[np.uint8] | None = None


def _body(sk: Skeleton, rest: NDArray, h: float = GRID_STEP) -> _Built:
    """The body shell at size 1 with weights, colours and parts, plus the ears."""
    from skimage.measure import marching_cubes

    prims, cuts = _parts(sk, rest)
    F, lo = _field(prims, cuts, rest, h)
    verts, faces, _, _ = marching_cubes(F, 0.0, spacing=(h, h, h), allow_degenerate=False)
    faces = faces.astype(np.int64)
    pos = verts.astype(np.float64) + lo
    if _signed_volume(pos, faces) < 0:
        faces = faces[:, ::-1]
    pos = _taubin(pos, faces, TAUBIN_STEPS)
    for joint, z0 in cuts:
        # smoothing only rounds the soles' rims: nothing of a paw sinks below its sole
        near = np.linalg.norm(pos[:, :2] - rest[joint, :2], axis=1) < 0.09
        pos[near, 2] = np.maximum(pos[near, 2], z0)
    nrm = _normals(pos, faces)

    D = _part_distances(prims, pos)
    names = (*dict.fromkeys(p.part for p in prims), "ear_L", "ear_R", "eye_L", "eye_R")
    part_of = np.array([names.index(p.part) for p in prims])
    group = np.array([_group(p.part) for p in prims])
    near = np.argmin(D, axis=1)
    # A vertex takes weights from the body and from one leg at most, the nearest; that
    # leg's share fades out where another leg is about as near (between the fore legs,
    # under the chest), so the skin there neither tears nor follows both.
    gnames = [g for g in dict.fromkeys(group) if g]
    dg = np.stack([D[:, group == g].min(axis=1) for g in gnames], axis=1)  # (V, 4)
    order = np.argsort(dg, axis=1)
    best = order[:, 0]
    gap = np.take_along_axis(dg, order[:, 1:2], 1)[:, 0] - dg[np.arange(len(dg)), best]
    fade = _smoothstep(gap / LEG_FADE)
    mine = group[None, :] == np.array(gnames)[best][:, None]
    excess = D - D.min(axis=1, keepdims=True)
    w = np.clip(1.0 - excess / DELTA, 0.0, None) ** 2
    w = np.where(group[None, :] == "", w, np.where(mine, w * fade[:, None], 0.0))
    J = len(sk)
    dense = np.zeros((len(pos), J))
    joint_of = np.array([p.joint for p in prims])
    for jj in np.unique(joint_of):
        dense[:, jj] = w[:, joint_of == jj].sum(axis=1)
    # Diffuse the weights over the surface: where a leg meets the body the distances
    # change fast across the crease, and the skin there would stretch over one edge.
    A, deg = _adjacency(faces, len(pos))
    for _ in range(WEIGHT_DIFFUSION):
        dense = 0.5 * dense + 0.5 * (A @ dense) / deg[:, None]
    # Diffusion leaks between the fore legs under the chest: keep the leg with the most
    # weight, less what the runner-up has (zero where they tie, so no seam).
    leg_of_joint = np.full(J, "", dtype="<U2")
    leg_of_joint[joint_of] = group
    S = np.stack([dense[:, leg_of_joint == g].sum(axis=1) for g in gnames], axis=1)
    top = np.sort(S, axis=1)
    b = np.argmax(S, axis=1)
    share = (top[:, -1] - top[:, -2]) / np.maximum(top[:, -1], 1e-12)
    for gi, g in enumerate(gnames):
        cols = leg_of_joint == g
        dense[:, cols] *= np.where(b == gi, share, 0.0)[:, None]
    joints, weights = _top4(dense)

    # colours: soft nearest part, a lighter belly, dark pads under the paws
    tau = 0.004
    cw = np.exp(-np.clip(excess, 0.0, 0.05) / tau)
    cw /= cw.sum(axis=1, keepdims=True)
    pal = np.array([COLORS[p.color] for p in prims])
    col = cw @ pal
    trunk = cw[:, part_of == names.index("trunk")].sum(axis=1)
    belly = trunk * _smoothstep((-nrm[:, 2] - 0.35) / 0.4)
    col += belly[:, None] * (COLORS["belly"] - col)
    pad = np.zeros(len(pos))
    for _, z0 in cuts:
        pad = np.maximum(pad, _smoothstep(1.0 - (pos[:, 2] - z0) / 0.008))
    pad *= _smoothstep((-nrm[:, 2] - 0.2) / 0.5)
    col += pad[:, None] * (COLORS["pad"] - col)
    # the lips' edge: where the flews meet the lower jaw, under the muzzle
    hd = rest[sk.index("head")]
    lip = _smoothstep(1.0 - np.abs(pos[:, 2] - (hd[2] - 0.022)) / 0.006)
    lip *= pos[:, 0] > hd[0] + 0.12
    lip *= cw[:, part_of == names.index("head")].sum(axis=1)
    col += lip[:, None] * (COLORS["lip"] - col)

    P, N, C, T, Jt, Wt = [pos], [nrm], [col], [faces], [joints], [weights]
    part, shell = [part_of[near]], [np.zeros(len(pos), int)]
    base = len(pos)
    shells = [("ear_L", _ear(hd, 1.0)), ("ear_R", _ear(hd, -1.0))]
    shells += [("eye_L", _eye(hd, 1.0)), ("eye_R", _eye(hd, -1.0))]
    for i, (name, (ep, ef)) in enumerate(shells):
        P.append(ep)
        N.append(_normals(ep, ef))
        C.append(np.broadcast_to(COLORS[name[:3]], ep.shape))
        T.append(ef + base)
        jj = np.zeros((len(ep), 4), np.uint16)
        jj[:, 0] = sk.index("head")
        ww = np.zeros((len(ep), 4), np.float32)
        ww[:, 0] = 1.0
        Jt.append(jj)
        Wt.append(ww)
        part.append(np.full(len(ep), names.index(name)))
        shell.append(np.full(len(ep), 1 + i))
        base += len(ep)
    return _Built(
        positions=np.concatenate(P),
        normals=np.concatenate(N),
        colors=np.clip(np.concatenate(C), 0.0, 1.0),
        faces=np.concatenate(T),
        joints=np.concatenate(Jt),
        weights=np.concatenate(Wt),
        part=np.concatenate(part).astype(np.uint8),
        part_names=names,
        shell=np.concatenate(shell).astype(np.uint8),
    )


@lru_cache(maxsize=8)
def _unit_mesh(names: tuple[str, ...], parents: bytes, offsets: bytes) -> _Built:
    """The size-1 mesh of a skeleton shape (the cache key: names, parents, size-1 offsets)."""
    sk = Skeleton(
        names=names,
        parents=np.frombuffer(parents, dtype=np.intp).copy(),
        offsets=np.frombuffer(offsets, dtype=np.float64).reshape(-1, 3).copy(),
    )
    return _body(sk, sk.rest_positions)


def dog_mesh(skeleton: Skeleton | None = None) -> DogMesh:
    """The default dog's skinned mesh in the skeleton's rest pose.

    Parameters
    ----------
    skeleton : Skeleton, optional
        The dog skeleton (:func:`quadwalk.body.skeleton.dog_skeleton`, the
        default); its ``size`` scales the mesh.

    Returns
    -------
    mesh : DogMesh
        About 30k triangles; positions in world metres, rest pose. Built once
        per skeleton shape (about a second), then scaled.
    """
    sk = dog_skeleton() if skeleton is None else skeleton
    # A rig's skeleton (quadwalk.rig) has other joints: refuse it in one line.
    for name in dog_skeleton().names:
        sk.index(name)
    size = float(sk.size)
    off = np.ascontiguousarray(sk.offsets, dtype=np.float64) / size
    b = _unit_mesh(tuple(sk.names), np.asarray(sk.parents, np.intp).tobytes(), off.tobytes())
    return DogMesh(
        positions=(b.positions * size).astype(np.float32),
        normals=b.normals.astype(np.float32),
        colors=b.colors.astype(np.float32),
        indices=b.faces.astype(np.uint32),
        joints=b.joints.copy(),
        weights=b.weights.copy(),
        part=b.part.copy(),
        part_names=b.part_names,
        shell=b.shell.copy(),
    )
