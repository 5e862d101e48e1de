"""The headless OpenGL renderer of the walking dog (moderngl on a standalone EGL context).

Each frame: the dog skinned on the CPU (:class:`quadwalk.skinning.Skin`, the
same linear blend skinning as the glTF export: four joint matrices per vertex,
faster in numpy than in a skinning shader on llvmpipe), uploaded as world
positions and normals; a ground plane with a faint 1 m grid and the path as the
paper's thick line with its circles faint (:mod:`quadwalk.render.scene`); a
soft ground shadow from a sun shadow map (percentage-closer filtered); 4x MSAA
or one FXAA pass (:mod:`quadwalk.render.shaders`). The camera of every frame
comes from :mod:`quadwalk.render.camera`. It runs on Mesa's software rasteriser
(llvmpipe), so it needs no GPU and no display.

World frame as everywhere in quadwalk: x-y ground, z up, metres. A frame is an
array of shape (H, W, 3), uint8 sRGB, row 0 at the top.

The camera, scene and skinning names (``CAMERAS``, ``FrameCamera``,
``frame_camera``, ``camera_track``, ``Skin``, ``bone_matrices``, ...) are
importable from here too.
"""

from __future__ import annotations

from collections.abc import Iterable, Iterator
from typing import Any

import numpy as np
from numpy.typing import NDArray

from quadwalk.animation import Animation
from quadwalk.errors import InputError
from quadwalk.render.camera import (
    CAMERAS,
    CameraTrack,
    FrameCamera,
    camera_track,
    frame_camera,
    gl_bytes,
    look_at,
    orthographic,
    path_extent,
    perspective,
    root_heading,
    track_camera,
)
from quadwalk.render.scene import GRID, GROUND, SKY, path_triangles, ribbon
from quadwalk.render.shaders import DEPTH_FS, DOG_FS, DOG_VS, FXAA_FS, GROUND_FS, GROUND_VS, POST_VS
from quadwalk.skinning import Skin, bone_matrices

__all__ = [
    "CAMERAS",
    "CameraTrack",
    "FrameCamera",
    "RenderUnavailableError",
    "Renderer",
    "Skin",
    "bone_matrices",
    "camera_track",
    "check_size",
    "create_context",
    "frame_camera",
    "look_at",
    "orthographic",
    "parse_size",
    "path_extent",
    "path_triangles",
    "perspective",
    "render_frame",
    "ribbon",
    "root_heading",
]

SHADOW_SIZE = 1024


class RenderUnavailableError(InputError):
    """No OpenGL context could be made (missing EGL/Mesa libraries)."""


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

        self.dog_prog = ctx.program(vertex_shader=DOG_VS, fragment_shader=DOG_FS)
        self.post_prog = ctx.program(vertex_shader=POST_VS, fragment_shader=FXAA_FS)
        self._set(self.post_prog, "u_frame", 1)
        self._set(self.post_prog, "u_rcp", (1.0 / w, 1.0 / h))
        self.post_vao = ctx.vertex_array(self.post_prog, [])
        self.depth_prog = ctx.program(vertex_shader=DOG_VS, fragment_shader=DEPTH_FS)
        self.ground_prog = ctx.program(vertex_shader=GROUND_VS, fragment_shader=GROUND_FS)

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
        from quadwalk.export.mesh import dog_mesh

        return dog_mesh(self.anim.skeleton)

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
        return track_camera(self.track, self.anim.skeleton.size, int(k))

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
        self._set(self.depth_prog, "u_vp", gl_bytes(light_vp))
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
            self._set(prog, "u_vp", gl_bytes(vp))
            self._set(prog, "u_light_vp", gl_bytes(light_vp))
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
