"""Videos and stills of an animation: MP4 (H.264, yuv420p), GIF and PNG.

Every file is written through :func:`quadwalk.util.atomic_path`: frames go to
a temporary file beside the target, which is renamed into place only when the
writer has finished, so an interrupted or failed render leaves nothing behind
and never replaces an existing file with a partial one.

MP4 goes through the ffmpeg binary that ``imageio-ffmpeg`` ships (libx264,
``yuv420p`` so that ordinary players and browsers play it, ``+faststart``).
GIF is written with Pillow on one global palette taken from the first frame
(the scene's colours barely change), with per-frame delays that keep the GIF
in real time although GIF delays are whole centiseconds.
"""

from __future__ import annotations

import sys
import time
from dataclasses import dataclass
from pathlib import Path as FilePath
from typing import IO

import numpy as np
from numpy.typing import NDArray

from quadwalk.animation import Animation
from quadwalk.errors import InputError
from quadwalk.render.gl import Renderer
from quadwalk.util import atomic_path

VIDEO_FORMATS = (".mp4", ".gif")
IMAGE_FORMATS = (".png",)
RENDER_FORMATS = VIDEO_FORMATS + IMAGE_FORMATS
#: Default output frame rates (capped at the animation's own).
DEFAULT_FPS = {".mp4": 30.0, ".gif": 15.0}


@dataclass(frozen=True)
class RenderResult:
    """What a render wrote: ``frames`` written at ``fps``, wall ``seconds``."""

    file: FilePath
    frames: int
    fps: float
    size: tuple[int, int]
    seconds: float


class Progress:
    """A one-line progress bar on a terminal (stderr); silent elsewhere."""

    def __init__(self, total: int, label: str, stream: IO[str] | None = None) -> None:
        self.total = max(int(total), 1)
        self.label = label
        self.stream = sys.stderr if stream is None else stream
        self.enabled = bool(getattr(self.stream, "isatty", lambda: False)())
        self.start = time.perf_counter()
        self._last = 0.0

    def update(self, done: int) -> None:
        if not self.enabled:
            return
        now = time.perf_counter()
        if done < self.total and now - self._last < 0.1:
            return
        self._last = now
        frac = done / self.total
        bar = "#" * int(28 * frac)
        rate = done / max(now - self.start, 1e-9)
        self.stream.write(
            f"\r{self.label} [{bar:<28}] {done}/{self.total} frames {rate:5.1f} fps"
        )
        self.stream.flush()

    def close(self) -> None:
        if self.enabled:
            self.stream.write("\n")
            self.stream.flush()


def output_format(out: str | FilePath) -> str:
    """The lower-case extension of a render output; unknown ones are an InputError."""
    ext = FilePath(out).suffix.lower()
    if ext not in RENDER_FORMATS:
        raise InputError(
            f"{out}: unknown output format {ext or '(none)'!r} (use {', '.join(RENDER_FORMATS)})"
        )
    return ext


def frame_indices(anim: Animation, fps: float) -> NDArray[np.intp]:
    """Animation frames to show for an output at ``fps`` (nearest frame in time)."""
    if not (np.isfinite(fps) and 0 < fps <= 240):
        raise InputError(f"--fps must be in (0, 240], got {fps}")
    duration = (anim.n_frames - 1) / anim.fps
    n = int(np.floor(duration * fps + 1e-9)) + 1
    idx = np.rint(np.arange(n) / fps * anim.fps).astype(np.intp)
    return np.clip(idx, 0, anim.n_frames - 1)


def gif_delays_ms(n: int, fps: float) -> list[int]:
    """Per-frame GIF delays (ms, whole centiseconds) that add up to real time."""
    cs = np.rint(np.arange(n + 1) * 100.0 / fps).astype(int)
    return [int(x) * 10 for x in np.maximum(np.diff(cs), 1)]


def render_video(
    anim: Animation,
    out: str | FilePath,
    *,
    size: tuple[int, int] = (1280, 720),
    camera: str = "follow",
    fps: float | None = None,
    frames: slice | None = None,
    progress: bool = True,
    crf: int = 21,
) -> RenderResult:
    """Render ``anim`` to an MP4 or GIF file (chosen by the extension of ``out``).

    Parameters
    ----------
    size : (width, height) in pixels; MP4 needs both even.
    camera : ``follow`` | ``top`` | ``fixed`` (see :mod:`quadwalk.render.gl`).
    fps : output frame rate; default 30 for MP4 and 15 for GIF, at most the
        animation's own.
    frames : optional slice of the output frames (e.g. a short clip).
    progress : show a progress bar when stderr is a terminal.
    crf : x264 constant rate factor (lower is better quality, bigger file).
    """
    out = FilePath(out)
    ext = output_format(out)
    if ext not in VIDEO_FORMATS:
        raise InputError(f"{out}: not a video format (use {', '.join(VIDEO_FORMATS)})")
    if fps is None:
        fps = min(DEFAULT_FPS[ext], anim.fps)
    idx = frame_indices(anim, float(fps))
    if frames is not None:
        idx = idx[frames]
        if len(idx) == 0:
            raise InputError("the requested clip has no frames")
    w, h = size
    if ext == ".mp4" and (w % 2 or h % 2):
        raise InputError(f"MP4 (yuv420p) needs an even width and height, got {w}x{h}")
    t0 = time.perf_counter()
    bar = Progress(len(idx), f"{out.name}") if progress else None
    with Renderer(anim, size, camera) as r, atomic_path(out) as tmp:
        if ext == ".mp4":
            _write_mp4(r, idx, tmp, float(fps), crf, bar)
        else:
            _write_gif(r, idx, tmp, float(fps), bar)
    if bar is not None:
        bar.close()
    return RenderResult(out, len(idx), float(fps), (w, h), time.perf_counter() - t0)


def _write_mp4(
    r: Renderer, idx: NDArray, tmp: FilePath, fps: float, crf: int, bar: Progress | None
) -> None:
    import imageio_ffmpeg

    w, h = r.size
    writer = imageio_ffmpeg.write_frames(
        str(tmp),
        (w, h),
        fps=fps,
        codec="libx264",
        pix_fmt_in="rgb24",
        pix_fmt_out="yuv420p",
        quality=None,
        macro_block_size=1,
        ffmpeg_log_level="error",
        output_params=["-crf", str(crf), "-preset", "veryfast", "-movflags", "+faststart"],
    )
    writer.send(None)
    try:
        for i, k in enumerate(idx, 1):
            writer.send(np.ascontiguousarray(r.render(int(k))))
            if bar is not None:
                bar.update(i)
    finally:
        writer.close()


def _write_gif(r: Renderer, idx: NDArray, tmp: FilePath, fps: float, bar: Progress | None) -> None:
    from PIL import Image

    frames: list[Image.Image] = []
    palette: Image.Image | None = None
    for i, k in enumerate(idx, 1):
        im = Image.fromarray(r.render(int(k)))
        if palette is None:
            palette = im.quantize(colors=255, method=Image.Quantize.MEDIANCUT)
        frames.append(im.quantize(palette=palette, dither=Image.Dither.NONE))
        if bar is not None:
            bar.update(i)
    frames[0].save(
        tmp,
        format="GIF",
        save_all=True,
        append_images=frames[1:],
        duration=gif_delays_ms(len(frames), fps),
        loop=0,
        optimize=False,
    )


def render_still(
    anim: Animation,
    out: str | FilePath,
    *,
    frame: int = 0,
    size: tuple[int, int] = (1280, 720),
    camera: str = "follow",
) -> RenderResult:
    """Render one animation frame to a PNG file."""
    from PIL import Image

    out = FilePath(out)
    if output_format(out) != ".png":
        raise InputError(f"{out}: a still frame is written as .png")
    if not 0 <= frame < anim.n_frames:
        raise InputError(f"--frame {frame} out of range 0..{anim.n_frames - 1}")
    t0 = time.perf_counter()
    with Renderer(anim, size, camera, samples=4) as r:
        img = r.render(frame)
    with atomic_path(out) as tmp:
        Image.fromarray(img).save(tmp, format="PNG")
    return RenderResult(out, 1, anim.fps, size, time.perf_counter() - t0)


def render_file(
    anim: Animation,
    out: str | FilePath,
    *,
    size: tuple[int, int] = (1280, 720),
    camera: str = "follow",
    fps: float | None = None,
    frame: int | None = None,
    progress: bool = True,
) -> RenderResult:
    """Render to ``out`` by its extension: ``.mp4``/``.gif`` video or a ``.png`` still
    (``frame``, default the middle of the animation)."""
    ext = output_format(out)
    if ext == ".png":
        k = anim.n_frames // 2 if frame is None else int(frame)
        return render_still(anim, out, frame=k, size=size, camera=camera)
    if frame is not None:
        raise InputError("--frame applies to .png output only")
    return render_video(anim, out, size=size, camera=camera, fps=fps, progress=progress)
