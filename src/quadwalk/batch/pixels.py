"""Renders for learning from pixels: frames of an item with every joint's 2D label and
the camera, as synthetic pose-estimation data sets (DigiDogs and the like) give them.

Per item, every ``every``-th animation frame is rendered (PNG files, or one
MP4) and ``labels.npz`` holds, for the K rendered frames and J joints:

==================  ==============  =========================================
name                shape, dtype    meaning
==================  ==============  =========================================
``frame``           (K,) i4         animation frame of each image
``time``            (K,) f8         its time, s
``joint_names``     (J,) str        as in the animation
``joints_2d``       (K, J, 2) f8    pixel coordinates (u right, v down; the
                                    top-left pixel's centre is (0.5, 0.5))
``depth``           (K, J) f8       distance in front of the camera, m
                                    (negative: behind it)
``in_frame``        (K, J) bool     in front of the camera and inside the image
``visible``         (K, J) bool     in frame and not hidden: no surface in the
                                    depth buffer more than ``occlusion_m``
                                    in front of it (joints lie inside the skin)
``occlusion_m``     (J,) f8         that tolerance per joint: 0.1 m x the
                                    dog's size, 0.2 m x for the trunk's
``K``               (3, 3) f8       intrinsics (fx, fy, cx, cy in pixels)
``world_to_camera`` (K, 4, 4) f8    extrinsics: quadwalk world (Z up, m) to
                                    the OpenCV camera frame (x right, y down,
                                    z forward), per frame
``width``, ``height`` () i4         image size, pixels
==================  ==============  =========================================

``joints_2d = (K @ (world_to_camera @ [X, 1])[:3]) / depth``. Visibility
comes from the renderer's own depth buffer of the same frame.
"""

from __future__ import annotations

import os
from pathlib import Path as FilePath
from typing import Any

import numpy as np
from numpy.typing import NDArray

from quadwalk.animation import Animation
from quadwalk.render.gl import FrameCamera, Renderer, look_at

#: A joint this far (times the dog's size, m) behind the visible surface still counts
#: as visible: joints lie inside the body, about half a limb's thickness deep, and
#: those of the trunk (:data:`TRUNK`) about half the trunk's depth.
OCCLUSION = 0.1
TRUNK_OCCLUSION = 0.2
TRUNK = ("root", "spine_mid", "spine_front", "chest", "spine_rear", "pelvis")
#: From OpenGL's camera frame (x right, y up, z backward) to OpenCV's (x right, y down,
#: z forward).
GL_TO_CV = np.diag([1.0, -1.0, -1.0, 1.0])


def intrinsics(cam: FrameCamera, size: tuple[int, int]) -> NDArray[np.float64]:
    """Pinhole intrinsics (3, 3) of ``cam`` for an image of ``size`` (W, H) pixels:
    square pixels, principal point at the image centre."""
    w, h = size
    f = 0.5 * h / np.tan(0.5 * cam.fov)
    return np.array([[f, 0.0, 0.5 * w], [0.0, f, 0.5 * h], [0.0, 0.0, 1.0]])


def extrinsics(cam: FrameCamera) -> NDArray[np.float64]:
    """World (Z up) to OpenCV camera frame (x right, y down, z forward), (4, 4)."""
    return GL_TO_CV @ look_at(cam.eye, cam.target, cam.up)


def project(
    points: NDArray, K: NDArray, world_to_camera: NDArray
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Pixels (..., 2) and depth (...,) of world points (..., 3), metres.

    ``world_to_camera`` is (4, 4), or (..., 4, 4) matching the points' leading axes.
    Points behind the camera get depth <= 0 (and meaningless pixels).
    """
    P = np.asarray(points, float)
    E = np.asarray(world_to_camera, float)
    c = np.einsum("...ij,...j->...i", E[..., :3, :3], P) + E[..., :3, 3]
    z = c[..., 2]
    with np.errstate(divide="ignore", invalid="ignore"):
        uv = np.einsum("ij,...j->...i", K[:2, :3], c) / z[..., None]
    return uv, z


def _eye_depth(d: NDArray, near: float, far: float) -> NDArray[np.float64]:
    """Depth-buffer values in [0, 1] to distance in front of the camera, m."""
    ndc = 2.0 * d - 1.0
    return 2.0 * near * far / (far + near - ndc * (far - near))


def labels(
    anim: Animation,
    frames: NDArray[np.intp],
    cams: list[FrameCamera],
    size: tuple[int, int],
    depth_maps: NDArray[np.float32] | None,
) -> dict[str, Any]:
    """The label arrays of ``labels.npz`` (see the module docstring) for ``frames``.

    ``depth_maps`` (K, H, W) is the renderer's depth buffer per frame (row 0 at the
    top), or None for in-frame visibility only.
    """
    w, h = size
    K = intrinsics(cams[0], size)
    E = np.stack([extrinsics(c) for c in cams])
    P = anim.joint_position[frames]  # (K, J, 3)
    uv, z = project(P, K, E[:, None])
    inside = (z > 0) & (uv[..., 0] >= 0) & (uv[..., 0] < w) & (uv[..., 1] >= 0) & (uv[..., 1] < h)
    uv = np.where(inside[..., None], uv, np.where(np.isfinite(uv), uv, 0.0))
    trunk = np.isin(np.asarray(anim.skeleton.names), TRUNK)
    tol = np.where(trunk, TRUNK_OCCLUSION, OCCLUSION) * anim.skeleton.size  # (J,)
    visible = inside.copy()
    if depth_maps is not None:
        from scipy.ndimage import maximum_filter

        near = np.array([c.near for c in cams])[:, None, None]
        far = np.array([c.far for c in cams])[:, None, None]
        # The farthest surface of the 3x3 pixels round a joint: a joint on a silhouette
        # edge is not hidden by the edge's own antialiased neighbour.
        surface = _eye_depth(maximum_filter(depth_maps, size=(1, 3, 3)), near, far)
        col = np.clip(uv[..., 0].astype(int), 0, w - 1)
        row = np.clip(uv[..., 1].astype(int), 0, h - 1)
        k = np.arange(len(frames))[:, None]
        visible &= z <= surface[k, row, col] + tol
    return {
        "frame": np.asarray(frames, np.int32),
        "time": anim.time[frames],
        "joint_names": np.asarray(anim.skeleton.names),
        "joints_2d": uv,
        "depth": z,
        "in_frame": inside,
        "visible": visible,
        "occlusion_m": tol,
        "K": K,
        "world_to_camera": E,
        "width": np.int32(w),
        "height": np.int32(h),
    }


def render_labelled(
    anim: Animation, frames: NDArray[np.intp], size: tuple[int, int], camera: str
) -> tuple[list[NDArray[np.uint8]], dict[str, Any]]:
    """Images (H, W, 3) of ``frames`` and their labels, from one renderer (FXAA, so its
    depth buffer is the image's own, one sample per pixel)."""
    images, depths, cams = [], [], []
    with Renderer(anim, size, camera, samples=0) as r:
        for k in frames:
            images.append(r.render(int(k)).copy())
            raw = r.slots[0].fbo_ms.read(components=1, attachment=-1, dtype="f4")
            depths.append(np.frombuffer(raw, np.float32).reshape(size[1], size[0])[::-1])
            cams.append(r.camera(int(k)))
    return images, labels(anim, frames, cams, size, np.stack(depths))


def render_item(anim: Animation, out_dir: str | os.PathLike[str], cfg: dict[str, Any]) -> list[str]:
    """Write an item's frames and ``labels.npz`` into ``out_dir`` (made here); returns
    the file names written. ``cfg`` is the spec's ``render`` section."""
    from PIL import Image

    out = FilePath(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    size = (int(cfg["width"]), int(cfg["height"]))
    frames = np.arange(0, anim.n_frames, int(cfg["every"]))
    images, lab = render_labelled(anim, frames, size, cfg["camera"])
    names = []
    if cfg["format"] == "png":
        for k, img in zip(frames, images, strict=True):
            name = f"frame-{int(k):06d}.png"
            Image.fromarray(img).save(out / name, format="PNG")
            names.append(name)
    else:
        import imageio_ffmpeg

        name = "frames.mp4"
        fps = anim.fps / int(cfg["every"])
        writer = imageio_ffmpeg.write_frames(
            str(out / name), size, fps=fps, codec="libx264", pix_fmt_out="yuv420p",
            macro_block_size=1, output_params=["-crf", "18"],
        )  # fmt: skip
        writer.send(None)
        for img in images:
            writer.send(np.ascontiguousarray(img))
        writer.close()
        names.append(name)
    save_npz(out / "labels.npz", lab)
    names.append("labels.npz")
    return names


def save_npz(file: FilePath, arrays: dict[str, Any]) -> None:
    """``np.savez_compressed`` with a fixed time on every entry: the same arrays give
    the same bytes."""
    import zipfile

    with zipfile.ZipFile(file, "w", compression=zipfile.ZIP_DEFLATED) as zf:
        for name, value in arrays.items():
            info = zipfile.ZipInfo(f"{name}.npy", date_time=(2020, 1, 1, 0, 0, 0))
            info.compress_type = zipfile.ZIP_DEFLATED
            with zf.open(info, "w", force_zip64=True) as fp:
                np.lib.format.write_array(fp, np.asanyarray(value), allow_pickle=False)
