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

import contextlib
import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path as FilePath
from typing import IO, Any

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
        self.stream.write(f"\r{self.label} [{bar:<28}] {done}/{self.total} frames {rate:5.1f} fps")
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


MAX_FPS = 240.0  # output frame rate, Hz


def check_video_fps(fps: float) -> float:
    """An output frame rate in (0, :data:`MAX_FPS`], or an InputError."""
    if not (np.isfinite(fps) and 0 < fps <= MAX_FPS):
        raise InputError(f"--fps must be in (0, {MAX_FPS:g}], got {fps:g}")
    return float(fps)


def frame_indices(anim: Animation, fps: float) -> NDArray[np.intp]:
    """Animation frames to show for an output at ``fps`` (nearest frame in time)."""
    check_video_fps(fps)
    duration = (anim.n_frames - 1) / anim.fps
    n = int(np.floor(duration * fps + 1e-9)) + 1
    idx = np.rint(np.arange(n) / fps * anim.fps).astype(np.intp)
    return np.clip(idx, 0, anim.n_frames - 1)


def gif_delays_ms(n: int, fps: float) -> list[int]:
    """Per-frame GIF delays (ms, whole centiseconds) that add up to real time."""
    cs = np.rint(np.arange(n + 1) * 100.0 / fps).astype(int)
    return [int(x) * 10 for x in np.maximum(np.diff(cs), 1)]


@dataclass(frozen=True)
class VideoSpec:
    """One video output: file (``.mp4``/``.gif``), size (W, H) px, frame rate."""

    file: FilePath
    size: tuple[int, int]
    fps: float


class _Mp4Writer:
    """H.264 yuv420p through imageio-ffmpeg's ffmpeg binary."""

    def __init__(self, tmp: FilePath, size: tuple[int, int], fps: float, crf: int) -> None:
        import imageio_ffmpeg

        self._gen = imageio_ffmpeg.write_frames(
            str(tmp),
            size,
            fps=fps,
            codec="libx264",
            pix_fmt_in="rgb24",
            pix_fmt_out="yuv420p",
            quality=None,
            macro_block_size=1,
            ffmpeg_log_level="error",
            output_params=["-crf", str(crf), "-preset", "veryfast", "-movflags", "+faststart"],
        )
        self._gen.send(None)

    def send(self, img: NDArray[np.uint8]) -> None:
        self._gen.send(np.ascontiguousarray(img))

    def close(self) -> None:
        self._gen.close()


class _GifWriter:
    """Pillow GIF on the first frame's palette, real-time per-frame delays."""

    def __init__(self, tmp: FilePath, fps: float) -> None:
        self.tmp, self.fps = tmp, fps
        self.frames: list[Any] = []
        self.palette: Any = None

    def send(self, img: NDArray[np.uint8]) -> None:
        from PIL import Image

        im = Image.fromarray(img)
        if self.palette is None:
            self.palette = im.quantize(colors=255, method=Image.Quantize.MEDIANCUT)
        self.frames.append(im.quantize(palette=self.palette, dither=Image.Dither.NONE))

    def finish(self) -> None:
        if not self.frames:
            return
        self.frames[0].save(
            self.tmp,
            format="GIF",
            save_all=True,
            append_images=self.frames[1:],
            duration=gif_delays_ms(len(self.frames), self.fps),
            loop=0,
            optimize=False,
        )

    def close(self) -> None:
        self.frames = []


def _resize(img: NDArray[np.uint8], size: tuple[int, int]) -> NDArray[np.uint8]:
    if (img.shape[1], img.shape[0]) == tuple(size):
        return img
    from PIL import Image

    return np.asarray(Image.fromarray(img).resize(size, Image.Resampling.BOX))


def render_videos(
    anim: Animation,
    specs: Sequence[VideoSpec],
    *,
    camera: str = "follow",
    progress: bool = True,
    crf: int = 21,
    on_frame: Callable[[int, int], None] | None = None,
    make_renderer: Callable[[Animation, tuple[int, int], str], Renderer] | None = None,
) -> list[RenderResult]:
    """Render several videos of ``anim`` in one pass over the frames.

    ``on_frame(done, total)`` is called after each rendered frame (for a
    progress display elsewhere than a terminal, such as the editor's).
    ``make_renderer(anim, size, camera)`` makes the renderer (default
    :class:`~quadwalk.render.gl.Renderer`; a crowd's draws several dogs).

    Frames are rendered once, at the first spec's size and the highest frame
    rate asked for; the other outputs get them downscaled (box filter, which
    also antialiases) at their own rates. Sizes must share one aspect ratio.
    Each file appears only when complete (all are written atomically).
    """
    if not specs:
        return []
    specs = [VideoSpec(FilePath(s.file), tuple(s.size), float(s.fps)) for s in specs]
    for s in specs:
        ext = output_format(s.file)
        if ext not in VIDEO_FORMATS:
            raise InputError(f"{s.file}: not a video format (use {', '.join(VIDEO_FORMATS)})")
        w, h = s.size
        if ext == ".mp4" and (w % 2 or h % 2):
            raise InputError(f"MP4 (yuv420p) needs an even width and height, got {w}x{h}")
        frame_indices(anim, s.fps)  # validates fps
    base = specs[0].size
    for s in specs[1:]:
        if abs(s.size[0] * base[1] - s.size[1] * base[0]) > max(base):
            raise InputError("videos rendered together must share one aspect ratio")
    master_fps = max(s.fps for s in specs)
    master = frame_indices(anim, master_fps)
    # Output frame j of spec s shows master frame pick[s][j] (nearest in time).
    picks = []
    for s in specs:
        n = len(frame_indices(anim, s.fps))
        j = np.rint(np.arange(n) * master_fps / s.fps).astype(np.intp)
        picks.append(np.clip(j, 0, len(master) - 1))
    wanted = np.zeros(len(master), bool)
    for p in picks:
        wanted[p] = True
    t0 = time.perf_counter()
    name = ", ".join(s.file.name for s in specs)
    bar = Progress(int(wanted.sum()), name) if progress else None
    with contextlib.ExitStack() as stack:
        r = stack.enter_context((make_renderer or Renderer)(anim, base, camera))
        writers: list[Any] = []
        for s in specs:
            tmp = stack.enter_context(atomic_path(s.file))
            if output_format(s.file) == ".mp4":
                wr: Any = _Mp4Writer(tmp, s.size, s.fps, crf)
            else:
                wr = _GifWriter(tmp, s.fps)
            stack.callback(wr.close)
            writers.append(wr)
        # count[s][m]: how many output frames of spec s show master frame m
        counts = [np.bincount(p, minlength=len(master)) for p in picks]
        order = np.flatnonzero(wanted)
        for done, (m, img) in enumerate(zip(order, r.frames(master[order]), strict=True), 1):
            for s, wr, c in zip(specs, writers, counts, strict=True):
                if c[m]:
                    small = _resize(img, s.size)
                    for _ in range(c[m]):
                        wr.send(small)
            if bar is not None:
                bar.update(done)
            if on_frame is not None:
                on_frame(done, len(order))
        for wr in writers:
            if isinstance(wr, _GifWriter):
                wr.finish()
            wr.close()
    if bar is not None:
        bar.close()
    dt = time.perf_counter() - t0
    return [
        RenderResult(s.file, len(p), s.fps, s.size, dt) for s, p in zip(specs, picks, strict=True)
    ]


def render_video(
    anim: Animation,
    out: str | FilePath,
    *,
    size: tuple[int, int] = (1280, 720),
    camera: str = "follow",
    fps: float | None = None,
    progress: bool = True,
    crf: int = 21,
    on_frame: Callable[[int, int], None] | None = None,
) -> RenderResult:
    """Render ``anim`` to an MP4 or GIF file (chosen by the extension of ``out``).

    Parameters
    ----------
    size : (width, height) in pixels; MP4 needs both even.
    camera : ``follow`` | ``top`` | ``fixed`` (see :mod:`quadwalk.render.gl`).
    fps : output frame rate; default 30 for MP4 and 15 for GIF, at most the
        animation's own.
    progress : show a progress bar when stderr is a terminal.
    crf : x264 constant rate factor (lower is better quality, bigger file).
    on_frame : called as ``on_frame(done, total)`` after each frame.
    """
    out = FilePath(out)
    ext = output_format(out)
    if ext not in VIDEO_FORMATS:
        raise InputError(f"{out}: not a video format (use {', '.join(VIDEO_FORMATS)})")
    if fps is None:
        fps = min(DEFAULT_FPS[ext], anim.fps)
    spec = VideoSpec(out, size, float(fps))
    return render_videos(
        anim, [spec], camera=camera, progress=progress, crf=crf, on_frame=on_frame
    )[0]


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
