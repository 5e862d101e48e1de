"""Headless OpenGL frames of the walking dog (moderngl on a standalone EGL context).

The scene: the skinned dog (linear-blend skinned on the CPU, four joint
matrices per vertex: faster than a skinning shader on llvmpipe), a ground
plane with a faint 1 m grid, the path drawn on it as the paper's thick line
and its circles faint, a soft ground shadow from a sun shadow map
(percentage-closer filtered) and 4x MSAA. It runs
on Mesa's software rasteriser (llvmpipe), so it needs no GPU and no display.

World frame as everywhere in quadwalk: x-y ground, z up, metres. A frame is an
array of shape (H, W, 3), uint8 sRGB, row 0 at the top.

Cameras (:data:`CAMERAS`):

``follow``
    3/4 view from the dog's front left, trailing its smoothed position and
    heading (Gaussian smoothing over about half a second), so turns swing the
    view gently instead of jerking it.
``chase``
    From behind and a little above the dog, looking along its smoothed
    heading: the view that shows the lean into a turn best.
``top``
    Straight down from 5 m (times the dog's size) over the smoothed position,
    north (+y) up: the path around the dog reads like the plot.
``fixed``
    A stationary elevated view of the whole path graph.

:func:`frame_camera` (or :meth:`Renderer.camera`) tells the camera of a frame
(eye, target, up, vertical field of view, clip distances), so another viewer
can be put in exactly the same place.
"""

from __future__ import annotations

from collections.abc import Iterable, Iterator
from dataclasses import dataclass
from functools import cached_property
from typing import Any

import numpy as np
from numpy.typing import NDArray

from quadwalk.animation import Animation
from quadwalk.body.skeleton import Skeleton
from quadwalk.errors import InputError

CAMERAS = ("follow", "chase", "top", "fixed")
SHADOW_SIZE = 1024

#: Linear-RGB colours of the scene.
SKY = np.array([0.78, 0.85, 0.93])  # sRGB of the background
GROUND = np.array([0.34, 0.335, 0.30])
GRID = np.array([0.25, 0.245, 0.22])
PATH = np.array([0.030, 0.065, 0.20])  # the plots' PATH_COLOR, linearised
CIRCLE = np.array([0.17, 0.18, 0.23])

PATH_WIDTH = 0.05  # metres, the thick line
CIRCLE_WIDTH = 0.018


class RenderUnavailableError(InputError):
    """No OpenGL context could be made (missing EGL/Mesa libraries)."""


# ----------------------------------------------------------------- shaders

_LIGHTING = """
uniform sampler2DShadow u_shadow;
uniform vec3 u_sun;      // unit vector toward the sun
uniform vec3 u_eye;
uniform vec3 u_sky;      // linear fog / sky colour
uniform float u_fog;     // fog density, 1/m
uniform float u_texel;   // shadow-map texel, in shadow uv units

const vec2 TAPS[4] = vec2[](vec2(-0.5, -1.5), vec2(1.5, -0.5), vec2(0.5, 1.5), vec2(-1.5, 0.5));

float sun_visibility(vec4 lp, float bias) {
    vec3 p = lp.xyz / lp.w * 0.5 + 0.5;
    if (p.x <= 0.0 || p.x >= 1.0 || p.y <= 0.0 || p.y >= 1.0 || p.z >= 1.0) return 1.0;
    float sum = 0.0;
    for (int i = 0; i < 4; i++) {  // each tap is a bilinear 2x2 comparison
        sum += texture(u_shadow, vec3(p.xy + TAPS[i] * 1.2 * u_texel, p.z - bias));
    }
    return 0.25 * sum;
}

vec3 shade(vec3 albedo, vec3 n, vec3 pos, float vis, float shine) {
    vec3 sun_col = vec3(1.00, 0.95, 0.86) * 2.0;
    vec3 sky_col = vec3(0.55, 0.65, 0.85) * 0.55;
    vec3 bounce = vec3(0.45, 0.42, 0.36) * 0.35;
    float ndl = max(dot(n, u_sun), 0.0);
    vec3 amb = mix(bounce, sky_col, 0.5 + 0.5 * n.z);
    vec3 v = normalize(u_eye - pos);
    vec3 h = normalize(v + u_sun);
    float spec = shine * pow(max(dot(n, h), 0.0), 24.0) * ndl * vis;
    float rim = pow(1.0 - max(dot(n, v), 0.0), 3.0) * 0.12;
    vec3 c = albedo * (sun_col * ndl * vis + amb) + spec * sun_col * 0.25 + rim * sky_col;
    float d = length(u_eye - pos);
    float f = 1.0 - exp(-u_fog * d);
    c = mix(c, u_sky, clamp(f, 0.0, 1.0));
    return sqrt(c / (1.0 + 0.15 * c));  // gentle tone map, gamma 2
}
"""

_DOG_VS = """
#version 330
uniform mat4 u_vp;
uniform mat4 u_light_vp;
in vec3 in_pos;
in vec3 in_normal;
in vec3 in_color;
out vec3 v_pos;
out vec3 v_normal;
out vec3 v_color;
out vec4 v_light;
void main() {
    v_pos = in_pos;
    v_normal = in_normal;
    v_color = in_color;
    v_light = u_light_vp * vec4(in_pos, 1.0);
    gl_Position = u_vp * vec4(in_pos, 1.0);
}
"""

_DOG_FS = (
    """
#version 330
in vec3 v_pos;
in vec3 v_normal;
in vec3 v_color;
in vec4 v_light;
out vec4 f_color;
"""
    + _LIGHTING
    + """
void main() {
    vec3 n = normalize(v_normal);
    if (!gl_FrontFacing) n = -n;
    float bias = 0.0015 + 0.004 * (1.0 - abs(dot(n, u_sun)));
    float vis = sun_visibility(v_light, bias);
    f_color = vec4(shade(v_color, n, v_pos, vis, 0.35), 1.0);
}
"""
)

_DEPTH_FS = """
#version 330
void main() {}
"""

_GROUND_VS = """
#version 330
uniform mat4 u_vp;
uniform mat4 u_light_vp;
uniform vec3 u_eye;
uniform vec2 u_viewport;  // pixels
in vec3 in_pos;           // on ribbons: the centre line
in vec4 in_side;          // ribbon: unit sideways (xy), half width (z, m), min pixels (w)
in vec3 in_color;
out vec3 v_pos;
out vec3 v_color;
out vec4 v_light;

vec3 screen(vec3 p) {
    vec4 c = u_vp * vec4(p, 1.0);
    return vec3(c.xy / c.w * 0.5 * u_viewport, c.w);
}

void main() {
    // Ribbons never get thinner than in_side.w pixels across on screen, so
    // far-away lines stay continuous instead of breaking into dashes: the
    // on-screen width per metre of sideways offset, measured across the line's
    // on-screen direction, sets the least half width.
    float half_w = in_side.z;
    if (in_side.w > 0.0) {
        vec3 n = vec3(in_side.xy, 0.0);
        vec3 d = vec3(in_side.y, -in_side.x, 0.0);
        float eps = 1e-3 * length(u_eye - in_pos) + 1e-4;
        vec3 s0 = screen(in_pos);
        vec3 sn = screen(in_pos + n * eps);
        vec3 sd = screen(in_pos + d * eps);
        if (s0.z > 0.0 && sn.z > 0.0 && sd.z > 0.0) {
            vec2 a = (sn.xy - s0.xy) / eps;
            vec2 b = normalize(sd.xy - s0.xy + vec2(1e-9, 0.0));
            float px_per_m = abs(a.x * b.y - a.y * b.x);
            half_w = max(half_w, 0.5 * in_side.w / max(px_per_m, 1e-3));
        }
    }
    vec3 p = in_pos + vec3(in_side.xy * half_w, 0.0);
    v_pos = p;
    v_color = in_color;
    v_light = u_light_vp * vec4(p, 1.0);
    gl_Position = u_vp * vec4(p, 1.0);
}
"""

_GROUND_FS = (
    """
#version 330
uniform float u_grid;     // 1 on the ground plane, 0 on the path ribbons
uniform vec3 u_grid_color;
in vec3 v_pos;
in vec3 v_color;
in vec4 v_light;
out vec4 f_color;
"""
    + _LIGHTING
    + """
void main() {
    vec3 albedo = v_color;
    if (u_grid > 0.5) {
        vec2 g = abs(fract(v_pos.xy + 0.5) - 0.5) / fwidth(v_pos.xy);
        float line = 1.0 - clamp(min(g.x, g.y) - 0.5, 0.0, 1.0);
        albedo = mix(albedo, u_grid_color, line * 0.8);
    }
    float vis = sun_visibility(v_light, 0.0008);
    f_color = vec4(shade(albedo, vec3(0.0, 0.0, 1.0), v_pos, vis, 0.0), 1.0);
}
"""
)


_POST_VS = """
#version 330
out vec2 v_uv;
void main() {
    vec2 p = vec2((gl_VertexID << 1) & 2, gl_VertexID & 2);  // one full-screen triangle
    v_uv = p;
    gl_Position = vec4(p * 2.0 - 1.0, 0.0, 1.0);
}
"""

# FXAA (after Lottes' FXAA 3 "console" variant): one pass over the resolved
# frame that blends along detected edges.
_FXAA_FS = """
#version 330
uniform sampler2D u_frame;
uniform vec2 u_rcp;   // 1 / frame size
in vec2 v_uv;
out vec4 f_color;
void main() {
    const vec3 L = vec3(0.299, 0.587, 0.114);
    vec3 m = texture(u_frame, v_uv).rgb;
    float lnw = dot(texture(u_frame, v_uv + vec2(-1.0, -1.0) * u_rcp).rgb, L);
    float lne = dot(texture(u_frame, v_uv + vec2(1.0, -1.0) * u_rcp).rgb, L);
    float lsw = dot(texture(u_frame, v_uv + vec2(-1.0, 1.0) * u_rcp).rgb, L);
    float lse = dot(texture(u_frame, v_uv + vec2(1.0, 1.0) * u_rcp).rgb, L);
    float lm = dot(m, L);
    float lmin = min(lm, min(min(lnw, lne), min(lsw, lse)));
    float lmax = max(lm, max(max(lnw, lne), max(lsw, lse)));
    if (lmax - lmin < max(0.03, lmax * 0.1)) { f_color = vec4(m, 1.0); return; }
    vec2 dir = vec2(-((lnw + lne) - (lsw + lse)), (lnw + lsw) - (lne + lse));
    float reduce = max((lnw + lne + lsw + lse) * 0.03125, 1.0 / 128.0);
    float rcp_min = 1.0 / (min(abs(dir.x), abs(dir.y)) + reduce);
    dir = clamp(dir * rcp_min, -8.0, 8.0) * u_rcp;
    vec3 a = 0.5 * (texture(u_frame, v_uv + dir * (1.0 / 3.0 - 0.5)).rgb
                  + texture(u_frame, v_uv + dir * (2.0 / 3.0 - 0.5)).rgb);
    vec3 b = 0.5 * a + 0.25 * (texture(u_frame, v_uv - 0.5 * dir).rgb
                             + texture(u_frame, v_uv + 0.5 * dir).rgb);
    float lb = dot(b, L);
    f_color = vec4((lb < lmin || lb > lmax) ? a : b, 1.0);
}
"""


# ----------------------------------------------------------------- matrices


def look_at(eye: NDArray, target: NDArray, up: NDArray) -> NDArray[np.float64]:
    """View matrix (4, 4) of a camera at ``eye`` looking at ``target``."""
    f = np.asarray(target, float) - eye
    f /= np.linalg.norm(f)
    r = np.cross(f, up)
    r /= np.linalg.norm(r)
    u = np.cross(r, f)
    M = np.eye(4)
    M[0, :3], M[1, :3], M[2, :3] = r, u, -f
    M[:3, 3] = -M[:3, :3] @ eye
    return M


def perspective(fov_y: float, aspect: float, near: float, far: float) -> NDArray[np.float64]:
    """OpenGL perspective projection (4, 4); ``fov_y`` in radians."""
    f = 1.0 / np.tan(fov_y / 2)
    M = np.zeros((4, 4))
    M[0, 0], M[1, 1] = f / aspect, f
    M[2, 2] = (far + near) / (near - far)
    M[2, 3] = 2 * far * near / (near - far)
    M[3, 2] = -1.0
    return M


def orthographic(half: float, near: float, far: float) -> NDArray[np.float64]:
    """OpenGL orthographic projection (4, 4) of a square ``2 half`` wide."""
    M = np.eye(4)
    M[0, 0] = M[1, 1] = 1.0 / half
    M[2, 2] = -2.0 / (far - near)
    M[2, 3] = -(far + near) / (far - near)
    return M


def _gl(M: NDArray) -> bytes:
    """Row-major numpy matrices (..., 4, 4) as column-major float32 bytes for GLSL."""
    return np.ascontiguousarray(np.swapaxes(M, -1, -2), dtype="f4").tobytes()


# ----------------------------------------------------------------- camera


@dataclass(frozen=True)
class CameraTrack:
    """Per-frame camera: ``eye``, ``target`` (F, 3) metres, ``up`` (3,), ``fov`` radians."""

    eye: NDArray[np.float64]
    target: NDArray[np.float64]
    up: NDArray[np.float64]
    fov: float
    far: float


@dataclass(frozen=True)
class FrameCamera:
    """The camera of one rendered frame, in quadwalk's Z-up world (metres).

    ``eye``, ``target`` and ``up`` are (3,) vectors, ``fov`` the vertical field
    of view in radians, ``near`` and ``far`` the clip distances. The frame's
    view is :func:`look_at` ``(eye, target, up)`` and its projection
    :func:`perspective` ``(fov, width / height, near, far)``.
    """

    eye: NDArray[np.float64]
    target: NDArray[np.float64]
    up: NDArray[np.float64]
    fov: float
    near: float
    far: float


def frame_camera(anim: Animation, k: int, camera: str = "follow") -> FrameCamera:
    """The camera :class:`Renderer` uses for frame ``k`` of ``anim`` with ``camera``."""
    return _frame_camera(camera_track(anim, camera), anim.skeleton.size, k)


def _frame_camera(tr: CameraTrack, size: float, k: int) -> FrameCamera:
    near = 0.05 * size if tr.far < 100 else tr.far / 2000
    return FrameCamera(
        eye=np.array(tr.eye[k], float),
        target=np.array(tr.target[k], float),
        up=np.array(tr.up, float),
        fov=float(tr.fov),
        near=float(near),
        far=float(tr.far),
    )


def root_heading(anim: Animation) -> NDArray[np.float64]:
    """Unwrapped heading of the root's forward (+x) axis, radians, shape (F,)."""
    x = anim.world_matrices[:, 0, :, 0]
    return np.unwrap(np.arctan2(x[:, 1], x[:, 0]))


def path_extent(anim: Animation) -> tuple[NDArray[np.float64], float]:
    """Centre (2,) and half-extent (m) of the path graph, or of the root track."""
    pts = anim.root_position[:, :2]
    path = _scene_path(anim)
    if path is not None:
        graph, _ = path
        lo = (graph.centers - graph.radii[:, None]).min(axis=0)
        hi = (graph.centers + graph.radii[:, None]).max(axis=0)
    else:
        lo, hi = pts.min(axis=0), pts.max(axis=0)
    return (lo + hi) / 2, float(max((hi - lo).max() / 2, 1.0))


def camera_track(anim: Animation, mode: str = "follow") -> CameraTrack:
    """Camera for every frame of ``anim`` (see the module docstring for modes)."""
    from scipy.ndimage import gaussian_filter1d

    if mode not in CAMERAS:
        raise InputError(f"unknown camera {mode!r} (use {', '.join(CAMERAS)})")
    size = anim.skeleton.size
    F = anim.n_frames
    fps = anim.fps
    pos = gaussian_filter1d(anim.root_position[:, :2], 0.25 * fps, axis=0, mode="nearest")
    if mode == "follow":
        h = gaussian_filter1d(root_heading(anim), 0.6 * fps, mode="nearest")
        az = h + np.radians(62.0)
        dist = 2.7 * size
        target = np.column_stack([pos, np.full(F, 0.32 * size)])
        # Aim a little ahead of the dog so it sits in the middle of the frame.
        target[:, :2] += 0.10 * size * np.column_stack([np.cos(h), np.sin(h)])
        eye = target + np.column_stack(
            [dist * np.cos(az), dist * np.sin(az), np.full(F, 0.95 * size)]
        )
        return CameraTrack(eye, target, np.array([0.0, 0.0, 1.0]), np.radians(38.0), 80.0)
    if mode == "chase":
        h = gaussian_filter1d(root_heading(anim), 0.6 * fps, mode="nearest")
        u = np.column_stack([np.cos(h), np.sin(h)])
        target = np.column_stack([pos + 0.6 * size * u, np.full(F, 0.30 * size)])
        eye = np.column_stack([pos - 2.0 * size * u, np.full(F, 0.75 * size)])
        return CameraTrack(eye, target, np.array([0.0, 0.0, 1.0]), np.radians(40.0), 80.0)
    if mode == "top":
        target = np.column_stack([pos, np.zeros(F)])
        eye = target + np.array([0.0, 0.0, 5.0 * size])
        return CameraTrack(eye, target, np.array([0.0, 1.0, 0.0]), np.radians(40.0), 50.0)
    c, half = path_extent(anim)
    target = np.tile([c[0], c[1], 0.0], (F, 1))
    eye = target + np.array([0.0, -1.55 * half, 1.45 * half])
    return CameraTrack(eye, target, np.array([0.0, 0.0, 1.0]), np.radians(45.0), 8.0 * half)


# ----------------------------------------------------------------- geometry


def _scene_path(anim: Animation) -> tuple[Any, Any] | None:
    """(graph, path) from ``anim.path_json``, or None when it has none or it is bad."""
    if not anim.path_json:
        return None
    cached = anim.meta.get("_render_path") if isinstance(anim.meta, dict) else None
    if cached is not None:
        return cached
    from quadwalk.path import build_path, parse_path_graph

    try:
        graph = parse_path_graph(anim.path_json)
        out = (graph, build_path(graph))
    except InputError:
        return None
    return out


def ribbon(
    points: NDArray, width: float, z: float, closed: bool, min_pixels: float = 1.5
) -> tuple[NDArray[np.float32], NDArray[np.uint32]]:
    """A flat band along a 2-D polyline at height z: vertices (2N, 7), triangles (T, 3).

    Each vertex is its centre-line point (3), unit sideways direction (2), half
    width (1, m) and the minimum on-screen width (1, pixels); the vertex shader
    pushes it sideways.
    """
    p = np.asarray(points, float)
    if closed:
        p = np.vstack([p, p[:1]])
    d = np.gradient(p, axis=0)
    if closed:
        d[0] = d[-1] = p[1] - p[-2]
    d /= np.maximum(np.linalg.norm(d, axis=1, keepdims=True), 1e-12)
    n = np.column_stack([-d[:, 1], d[:, 0]])
    m = len(p)
    centre = np.column_stack([p, np.full(m, z)])
    left = np.column_stack([centre, n, np.full(m, width / 2), np.full(m, min_pixels)])
    right = left.copy()
    right[:, 3:5] *= -1.0
    verts = np.empty((2 * m, 7))
    verts[0::2], verts[1::2] = left, right
    i = 2 * np.arange(m - 1)
    tris = np.concatenate([np.stack([i, i + 1, i + 2], 1), np.stack([i + 2, i + 1, i + 3], 1)])
    return verts.astype(np.float32), tris.astype(np.uint32)


def path_triangles(
    anim: Animation,
) -> tuple[NDArray[np.float32], NDArray[np.float32], NDArray[np.uint32]]:
    """The path's thick line and its faint circles as ribbons.

    Returns ribbon vertices (V, 7) (see :func:`ribbon`), their linear colours
    (V, 3) and triangles (T, 3); V may be 0. Circles come first, so the path is
    drawn over them.
    """
    scene = _scene_path(anim)
    if scene is None:
        return np.zeros((0, 7), np.float32), np.zeros((0, 3), np.float32), np.zeros((0, 3), "u4")
    graph, path = scene
    size = anim.skeleton.size
    verts, cols, tris = [], [], []
    base = 0

    def add(v: NDArray, t: NDArray, colour: NDArray) -> None:
        nonlocal base
        verts.append(v)
        tris.append(t + base)
        cols.append(np.broadcast_to(colour, (len(v), 3)))
        base += len(v)

    for c, r in zip(graph.centers, graph.radii, strict=True):
        n = int(np.clip(2 * np.pi * r / 0.04, 96, 2000))
        theta = np.linspace(0.0, 2 * np.pi, n + 1)[:-1]
        ring = c + r * np.column_stack([np.cos(theta), np.sin(theta)])
        add(*ribbon(ring, CIRCLE_WIDTH * size, 0.002, closed=True, min_pixels=1.3), CIRCLE)
    L = path.total_length
    s = np.linspace(0.0, L, max(2, int(np.ceil(L / 0.03)) + 1))
    if path.closed:
        s = s[:-1]
    add(*ribbon(path.evaluate(s).position, PATH_WIDTH * size, 0.004, path.closed, 2.0), PATH)
    return (
        np.concatenate(verts).astype(np.float32),
        np.concatenate(cols).astype(np.float32),
        np.concatenate(tris).astype(np.uint32),
    )


def dog_mesh_for(sk: Skeleton) -> Any:
    """The skinned dog mesh (:func:`quadwalk.export.mesh.dog_mesh`)."""
    from quadwalk.export.mesh import dog_mesh

    return dog_mesh(sk)


def bone_matrices(anim: Animation, k: int) -> NDArray[np.float64]:
    """Skinning matrices (J, 4, 4) of frame ``k``: world transform times inverse bind.

    The bind pose is the rest pose (every local rotation the identity), so the
    inverse bind matrix of joint j is a translation by ``-rest_positions[j]``.
    """
    W = anim.world_matrices[k]
    P = anim.joint_position[k]
    rest = anim.skeleton.rest_positions
    M = np.zeros((len(W), 4, 4))
    M[:, :3, :3] = W
    M[:, :3, 3] = P - np.einsum("jab,jb->ja", W, rest)
    M[:, 3, 3] = 1.0
    return M


@dataclass(frozen=True, eq=False)
class Skin:
    """Linear-blend skinning on the CPU (faster than GPU skinning on llvmpipe).

    ``positions``, ``normals`` (V, 3) bind pose; ``joints`` (V, 4) int and
    ``weights`` (V, 4) summing to 1.
    """

    positions: NDArray[np.float64]
    normals: NDArray[np.float64]
    joints: NDArray[np.intp]
    weights: NDArray[np.float64]

    @classmethod
    def from_mesh(cls, mesh: Any) -> Skin:
        """From a DogMesh (``positions``, ``normals``, ``joints``, ``weights``)."""
        w = np.asarray(mesh.weights, np.float64)
        w = w / np.maximum(w.sum(axis=1, keepdims=True), 1e-12)
        return cls(
            positions=np.asarray(mesh.positions, np.float32),
            normals=np.asarray(mesh.normals, np.float32),
            joints=np.asarray(mesh.joints).astype(np.intp),
            weights=w,
        )

    @cached_property
    def _blend(self) -> Any:
        """Sparse (V, J) matrix of skin weights: blended matrices are one product."""
        from scipy.sparse import csr_matrix

        V = len(self.positions)
        rows = np.repeat(np.arange(V), self.joints.shape[1])
        J = int(self.joints.max()) + 1
        W = csr_matrix(
            (self.weights.ravel().astype(np.float32), (rows, self.joints.ravel())), shape=(V, J)
        )
        W.sum_duplicates()
        return W

    def skin(self, bones: NDArray[np.float64]) -> NDArray[np.float32]:
        """Skinned vertices for skinning matrices ``bones`` (J, 4, 4).

        Returns (V, 6) float32: world position (m) and unit normal per vertex.
        """
        W = self._blend
        B = np.ascontiguousarray(bones[: W.shape[1], :3, :], dtype=np.float32).reshape(-1, 12)
        M = (W @ B).reshape(-1, 3, 4)  # blended 3x4 per vertex
        p, n = self.positions, self.normals
        out = np.empty((len(M), 6), np.float32)
        out[:, :3] = M[:, :, 3]
        out[:, 3:] = 0.0
        for c in range(3):
            out[:, :3] += M[:, :, c] * p[:, c : c + 1]
            out[:, 3:] += M[:, :, c] * n[:, c : c + 1]
        out[:, 3:] /= np.maximum(np.linalg.norm(out[:, 3:], axis=1, keepdims=True), 1e-12)
        return out


# ----------------------------------------------------------------- renderer


def create_context() -> Any:
    """A standalone headless OpenGL 3.3 context (EGL; Mesa llvmpipe without a GPU)."""
    try:
        import moderngl
    except ImportError as e:  # pragma: no cover - a declared dependency
        raise RenderUnavailableError(f"rendering needs moderngl ({e})") from None
    try:
        return moderngl.create_standalone_context(require=330, backend="egl")
    except Exception as e:
        msg = str(e).splitlines()[0] if str(e) else type(e).__name__
        raise RenderUnavailableError(
            f"cannot create a headless OpenGL context ({msg}); "
            "install libegl1 libgl1-mesa-dri libegl-mesa0"
        ) from None


def parse_size(text: str) -> tuple[int, int]:
    """``"1280x720"`` -> (1280, 720); an InputError names what is wrong."""
    try:
        w, h = (int(x) for x in str(text).lower().split("x"))
    except ValueError:
        raise InputError(f"--size must look like 1280x720, got {text!r}") from None
    check_size((w, h))
    return w, h


def check_size(size: tuple[int, int]) -> None:
    """Frame sizes are 16..8192 pixels a side."""
    w, h = size
    if not (16 <= w <= 8192 and 16 <= h <= 8192):
        raise InputError(f"frame size must be 16..8192 pixels a side, got {w}x{h}")


class _Slot:
    """Render targets of one frame in flight: MSAA colour+depth, resolved
    colour, and the sun's shadow map."""

    def __init__(self, ctx: Any, mgl: Any, size: tuple[int, int], samples: int) -> None:
        self.frame_tex = None
        if samples > 0:
            colour = ctx.renderbuffer(size, 4, samples=samples)
        else:
            colour = self.frame_tex = ctx.texture(size, 4)
            self.frame_tex.filter = (mgl.LINEAR, mgl.LINEAR)
            self.frame_tex.repeat_x = self.frame_tex.repeat_y = False
        self.fbo_ms = ctx.framebuffer(
            color_attachments=[colour],
            depth_attachment=ctx.depth_renderbuffer(size, samples=samples),
        )
        self.fbo = ctx.framebuffer(color_attachments=[ctx.renderbuffer(size, 4)])
        self.shadow_tex = ctx.depth_texture((SHADOW_SIZE, SHADOW_SIZE))
        self.shadow_tex.compare_func = "<="
        self.shadow_tex.filter = (mgl.LINEAR, mgl.LINEAR)
        self.shadow_fbo = ctx.framebuffer(depth_attachment=self.shadow_tex)
        self.dog_vbo: Any = None
        self.dog_vao: Any = None
        self.depth_vao: Any = None


class Renderer:
    """Renders frames of one animation.

    Parameters
    ----------
    anim : Animation
    size : (width, height), pixels
    camera : one of :data:`CAMERAS`
    samples : MSAA samples (clamped to what the context offers); 0 (the
        default) antialiases with one FXAA pass instead. llvmpipe shades every
        MSAA sample, so 4x MSAA costs about five times as much as FXAA
        (measured here); stills use MSAA, videos FXAA.

    Use as a context manager, or call :meth:`close`.
    """

    def __init__(
        self,
        anim: Animation,
        size: tuple[int, int] = (1280, 720),
        camera: str = "follow",
        samples: int = 0,
    ) -> None:
        check_size(size)
        if anim.n_frames == 0:
            raise InputError("the animation has no frames")
        self.anim = anim
        self.size = (int(size[0]), int(size[1]))
        self.track = camera_track(anim, camera)
        self.ctx = create_context()
        import moderngl

        self._mgl = moderngl
        try:
            self._build(samples)
        except BaseException:
            self.close()
            raise

    def _build(self, samples: int) -> None:
        ctx, mgl = self.ctx, self._mgl
        w, h = self.size
        samples = max(0, min(samples, ctx.max_samples))
        # Two sets of targets: while the rasteriser threads finish one frame the
        # main thread skins and submits the next (see frames()).
        self.slots = [_Slot(ctx, mgl, (w, h), samples) for _ in range(2)]

        self.dog_prog = ctx.program(vertex_shader=_DOG_VS, fragment_shader=_DOG_FS)
        self.post_prog = ctx.program(vertex_shader=_POST_VS, fragment_shader=_FXAA_FS)
        self._set(self.post_prog, "u_frame", 1)
        self._set(self.post_prog, "u_rcp", (1.0 / w, 1.0 / h))
        self.post_vao = ctx.vertex_array(self.post_prog, [])
        self.depth_prog = ctx.program(vertex_shader=_DOG_VS, fragment_shader=_DEPTH_FS)
        self.ground_prog = ctx.program(vertex_shader=_GROUND_VS, fragment_shader=_GROUND_FS)

        mesh = self._dog_mesh()
        self.skin = Skin.from_mesh(mesh)
        self.n_vertices = len(self.skin.positions)
        self.n_triangles = len(mesh.indices)
        # Per slot, a stream buffer of skinned position and normal per vertex,
        # rewritten every frame; colours and indices are static.
        self.color_vbo = ctx.buffer(np.ascontiguousarray(mesh.colors, "f4").tobytes())
        self.dog_ibo = ctx.buffer(np.ascontiguousarray(mesh.indices, "u4").tobytes())
        for slot in self.slots:
            slot.dog_vbo = ctx.buffer(reserve=self.n_vertices * 24, dynamic=True)
            slot.dog_vao = ctx.vertex_array(
                self.dog_prog,
                [
                    (slot.dog_vbo, "3f 3f", "in_pos", "in_normal"),
                    (self.color_vbo, "3f", "in_color"),
                ],
                self.dog_ibo,
            )
            slot.depth_vao = ctx.vertex_array(
                self.depth_prog, [(slot.dog_vbo, "3f 3x4", "in_pos")], self.dog_ibo
            )

        # Ground: one big quad around everything the dog can reach.
        c, half = path_extent(self.anim)
        lo = np.minimum(c - half, self.anim.root_position[:, :2].min(0)) - 40.0
        hi = np.maximum(c + half, self.anim.root_position[:, :2].max(0)) + 40.0
        x0, y0, x1, y1 = lo[0], lo[1], hi[0], hi[1]
        quad = np.array(
            [[x0, y0, 0], [x1, y0, 0], [x1, y1, 0], [x0, y0, 0], [x1, y1, 0], [x0, y1, 0]]
        )
        gdata = np.hstack([quad, np.zeros((6, 4)), np.broadcast_to(GROUND, (6, 3))])
        self.ground_vbo = ctx.buffer(gdata.astype("f4").tobytes())
        glay = ("3f 4f 3f", "in_pos", "in_side", "in_color")
        self.ground_vao = ctx.vertex_array(self.ground_prog, [(self.ground_vbo, *glay)])
        pos, col, tri = self._path_geometry()
        self.path_vao = None
        if len(pos):
            self.path_vbo = ctx.buffer(np.hstack([pos, col]).astype("f4").tobytes())
            self.path_ibo = ctx.buffer(tri.astype("u4").tobytes())
            self.path_vao = ctx.vertex_array(
                self.ground_prog, [(self.path_vbo, *glay)], self.path_ibo
            )

        sun = np.array([-0.45, 0.55, 1.0])
        self.sun = sun / np.linalg.norm(sun)
        sky_lin = SKY**2.2
        for prog in (self.dog_prog, self.ground_prog):
            self._set(prog, "u_sun", self.sun)
            self._set(prog, "u_sky", sky_lin)
            self._set(prog, "u_texel", 1.0 / SHADOW_SIZE)
            self._set(prog, "u_shadow", 0)
        self._set(self.ground_prog, "u_grid_color", GRID)

    # What the scene holds; a subclass drawing several dogs (quadwalk.batch.crowd)
    # overrides these four and nothing else.
    def _dog_mesh(self) -> Any:
        """The skinned mesh drawn (positions, normals, colors, joints, weights, indices)."""
        return dog_mesh_for(self.anim.skeleton)

    def _bones(self, k: int) -> NDArray[np.float64]:
        """Skinning matrices (J, 4, 4) of frame ``k`` for :meth:`_dog_mesh`'s joints."""
        return bone_matrices(self.anim, k)

    def _shadow_box(self, k: int) -> tuple[NDArray[np.float64], float]:
        """Centre (3,) and half width (m) of the sun's shadow box in frame ``k``."""
        size = self.anim.skeleton.size
        return self.anim.root_position[k] + np.array([0.0, 0.0, 0.3 * size]), 0.8 * size

    def _path_geometry(self) -> tuple[NDArray, NDArray, NDArray]:
        """Ribbon vertices, colours and triangles drawn on the ground (see path_triangles)."""
        return path_triangles(self.anim)

    @staticmethod
    def _set(prog: Any, name: str, value: Any) -> None:
        if name not in prog:
            return
        if isinstance(value, bytes):
            prog[name].write(value)
        elif np.ndim(value) == 0:
            prog[name].value = value
        else:
            prog[name].value = tuple(float(x) for x in np.ravel(value))

    def camera(self, k: int) -> FrameCamera:
        """The camera of frame ``k`` (see :func:`frame_camera`)."""
        return _frame_camera(self.track, self.anim.skeleton.size, int(k))

    def render(self, k: int) -> NDArray[np.uint8]:
        """Frame ``k`` as an (H, W, 3) uint8 sRGB image, row 0 at the top."""
        slot = self.slots[0]
        self._submit(k, slot)
        return self._read(slot)

    def frames(self, indices: Iterable[int]) -> Iterator[NDArray[np.uint8]]:
        """Render the given frames in order (pipelined: frame i+1 is submitted
        before frame i is read back)."""
        pending: _Slot | None = None
        for i, k in enumerate(indices):
            slot = self.slots[i % 2]
            self._submit(k, slot)
            if pending is not None:
                yield self._read(pending)
            pending = slot
        if pending is not None:
            yield self._read(pending)

    def _read(self, slot: _Slot) -> NDArray[np.uint8]:
        w, h = self.size
        data = slot.fbo.read(components=3, alignment=1)
        return np.frombuffer(data, np.uint8).reshape(h, w, 3)[::-1]

    def _submit(self, k: int, slot: _Slot) -> None:
        ctx, mgl = self.ctx, self._mgl
        anim, tr = self.anim, self.track
        k = int(k)
        if not 0 <= k < anim.n_frames:
            raise InputError(f"frame {k} out of range 0..{anim.n_frames - 1}")
        size = anim.skeleton.size
        w, h = self.size
        slot.dog_vbo.write(self.skin.skin(self._bones(k)).tobytes())

        # Sun shadow map: a tight orthographic box around the dog.
        centre, half = self._shadow_box(k)
        light_view = look_at(centre + self.sun * 4.0 * size, centre, np.array([0.0, 0.0, 1.0]))
        light_vp = orthographic(half, 0.5 * size, 8.0 * size) @ light_view
        slot.shadow_fbo.use()
        slot.shadow_fbo.clear(depth=1.0)
        ctx.enable(mgl.DEPTH_TEST | mgl.CULL_FACE)
        ctx.cull_face = "front"  # casters' far sides: no acne on lit surfaces
        ctx.polygon_offset = (2.0, 4.0)
        self._set(self.depth_prog, "u_vp", _gl(light_vp))
        slot.depth_vao.render(mgl.TRIANGLES)
        ctx.polygon_offset = (0.0, 0.0)
        ctx.cull_face = "back"

        cam = self.camera(k)
        view = look_at(cam.eye, cam.target, cam.up)
        proj = perspective(cam.fov, w / h, cam.near, cam.far)
        vp = proj @ view
        fog = 0.012 / size if tr.far < 100 else 0.0
        slot.fbo_ms.use()
        c = SKY
        slot.fbo_ms.clear(c[0], c[1], c[2], 1.0, depth=1.0)
        slot.shadow_tex.use(location=0)
        for prog in (self.dog_prog, self.ground_prog):
            self._set(prog, "u_vp", _gl(vp))
            self._set(prog, "u_light_vp", _gl(light_vp))
            self._set(prog, "u_eye", cam.eye)
            self._set(prog, "u_fog", fog)
        self._set(self.ground_prog, "u_viewport", (float(w), float(h)))
        self._set(self.ground_prog, "u_grid", 1.0)
        ctx.disable(mgl.CULL_FACE)
        self.ground_vao.render(mgl.TRIANGLES)
        if self.path_vao is not None:
            # Lines lie on the ground: drawn over it without depth test (no
            # z-fighting at grazing angles); the dog still hides them.
            self._set(self.ground_prog, "u_grid", 0.0)
            ctx.disable(mgl.DEPTH_TEST)
            self.path_vao.render(mgl.TRIANGLES)
            ctx.enable(mgl.DEPTH_TEST)
        ctx.enable(mgl.CULL_FACE)
        slot.dog_vao.render(mgl.TRIANGLES)

        if slot.frame_tex is None:  # MSAA: resolve
            ctx.copy_framebuffer(slot.fbo, slot.fbo_ms)
        else:  # FXAA pass into the output
            ctx.disable(mgl.DEPTH_TEST | mgl.CULL_FACE)
            slot.fbo.use()
            slot.frame_tex.use(location=1)
            self.post_vao.render(mgl.TRIANGLES, vertices=3)

    def close(self) -> None:
        """Release the GL context."""
        ctx = getattr(self, "ctx", None)
        if ctx is not None:
            ctx.release()
            self.ctx = None

    def __enter__(self) -> Renderer:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def render_frame(
    anim: Animation,
    k: int,
    size: tuple[int, int] = (1280, 720),
    camera: str = "follow",
    samples: int = 4,
) -> NDArray[np.uint8]:
    """One frame of ``anim`` as an (H, W, 3) uint8 image (see :class:`Renderer`)."""
    with Renderer(anim, size, camera, samples) as r:
        return r.render(k)
