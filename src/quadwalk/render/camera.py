"""The renderer's cameras (follow, chase, side, front, top, fixed) per frame, and the view and
projection matrices (OpenGL conventions, row-major numpy).

World frame as everywhere in quadwalk: x-y ground, z up, metres.

Cameras (:data:`CAMERAS`):

``follow``
    3/4 view from the dog's front left, trailing its smoothed position and
    heading (Gaussian smoothing over about half a second), so turns swing the
    view gently instead of jerking it.
``chase``
    From behind and a little above the dog, looking along its smoothed
    heading: the view that shows the lean into a turn best.
``side``
    Level with the dog from its left, square to its smoothed heading: the
    profile (legs, topline, tail carriage).
``front``
    Ahead of the dog, low, looking back along its smoothed heading.
``top``
    Straight down from 5 m (times the dog's size) over the smoothed position,
    north (+y) up: the path around the dog reads like the plot.
``fixed``
    A stationary elevated view of the whole path graph.

:func:`frame_camera` tells the camera of a frame (eye, target, up, vertical
field of view, clip distances), so another viewer can be put in exactly the
same place.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from quadwalk.animation import Animation
from quadwalk.errors import InputError
from quadwalk.render.scene import scene_path

CAMERAS = ("follow", "chase", "side", "front", "top", "fixed")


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


def gl_bytes(M: NDArray) -> bytes:
    """Row-major numpy matrices (..., 4, 4) as column-major float32 bytes for GLSL."""
    return np.ascontiguousarray(np.swapaxes(M, -1, -2), dtype="f4").tobytes()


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
    return track_camera(camera_track(anim, camera), anim.skeleton.size, k)


def track_camera(tr: CameraTrack, size: float, k: int) -> FrameCamera:
    """Frame ``k`` of a camera track for a dog of ``size`` (the near plane scales with it)."""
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
    path = scene_path(anim)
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
    if mode in ("side", "front"):
        h = gaussian_filter1d(root_heading(anim), 0.6 * fps, mode="nearest")
        u = np.column_stack([np.cos(h), np.sin(h)])
        target = np.column_stack([pos, np.full(F, 0.36 * size)])
        if mode == "side":
            off = 2.3 * size * np.column_stack([-u[:, 1], u[:, 0]])
            eye = target + np.column_stack([off, np.full(F, 0.06 * size)])
        else:
            target[:, :2] += 0.25 * size * u
            eye = target + np.column_stack([2.4 * size * u, np.full(F, 0.12 * size)])
        return CameraTrack(eye, target, np.array([0.0, 0.0, 1.0]), np.radians(36.0), 80.0)
    if mode == "top":
        target = np.column_stack([pos, np.zeros(F)])
        eye = target + np.array([0.0, 0.0, 5.0 * size])
        return CameraTrack(eye, target, np.array([0.0, 1.0, 0.0]), np.radians(40.0), 50.0)
    c, half = path_extent(anim)
    target = np.tile([c[0], c[1], 0.0], (F, 1))
    eye = target + np.array([0.0, -1.55 * half, 1.45 * half])
    return CameraTrack(eye, target, np.array([0.0, 0.0, 1.0]), np.radians(45.0), 8.0 * half)
