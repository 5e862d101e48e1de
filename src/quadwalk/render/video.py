"""Videos and stills of an animation: MP4 (H.264, yuv420p), GIF and PNG.

Every file is written through :func:`quadwalk.util.atomic_path`: frames go to
a temporary file beside the target, which is renamed into place only when the
writer has finished, so an interrupted or failed render leaves nothing behind
and never replaces an existing file with a partial one.

MP4 goes through the ffmpeg binary that ``imageio-ffmpeg`` ships (libx264,
``yuv420p`` so that ordinary players and browsers play it, ``+faststart``).
GIF goes through the same ffmpeg: one palette for the whole GIF
(``palettegen`` over frames sampled across it, rendered first), each frame
mapped onto it with Sierra dithering (``paletteuse``), so gradients do not
band; frames stream through, nothing is kept in memory. GIFs are large for
their pixels (every frame of a moving camera changes), so their defaults are
small: :data:`DEFAULT_SIZE` and :data:`DEFAULT_FPS`.
"""

from __future__ import annotations

import contextlib
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path as FilePath
from typing import IO, Any

import numpy as np
from numpy.typing import NDArray

from quadwalk.animation import Animation
from quadwalk.errors import InputError, Name
from quadwalk.render.gl import Renderer
from quadwalk.util import atomic_path

VIDEO_FORMATS = (".mp4", ".gif")
IMAGE_FORMATS = (".png",)
RENDER_FORMATS = VIDEO_FORMATS + IMAGE_FORMATS
#: Default output frame rates (capped at the animation's own).
DEFAULT_FPS = {".mp4": 30.0, ".gif": 15.0}
#: Default output sizes, (W, H) pixels: a GIF is about 24 kB a frame at 427x240
#: (Fig. 2 under the follow camera), 4x that at 854x480.
DEFAULT_SIZE = {".mp4": (1280, 720), ".gif": (640, 360), ".png": (1280, 720)}
#: Frames sampled across a GIF for its one palette.
PALETTE_SAMPLES = 12


@dataclass(frozen=True)
class RenderResult:
    """What a render wrote: ``frames`` written at ``fps``, wall ``seconds``."""

    file: FilePath
    frames: int
    fps: float
    size: tuple[int, int]
    seconds: float


def _clock_text(seconds: float) -> str:
    """``42 s`` or ``3 min 05 s``."""
    seconds = max(0, round(seconds))
    return f"{seconds} s" if seconds < 60 else f"{seconds // 60} min {seconds % 60:02d} s"


class Progress:
    """Render progress with a time estimate.

    On a terminal, a one-line bar redrawn every 0.1 s with the frame rate and
    the time left. Elsewhere (a log, CI), one line every ``interval`` seconds
    (none for a render shorter than that): percentage, frames, frame rate and
    the time left. ``clock`` is a monotonic clock in seconds (a fake one in
    tests).
    """

    def __init__(
        self,
        total: int,
        label: str,
        stream: IO[str] | None = None,
        *,
        interval: float = 10.0,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        self.total = max(int(total), 1)
        self.label = label
        self.stream = sys.stderr if stream is None else stream
        self.tty = bool(getattr(self.stream, "isatty", lambda: False)())
        self.interval = interval if not self.tty else 0.1
        self.clock = clock
        self.start = clock()
        self._last = self.start
        self._drawn = False

    def estimate(self, done: int, now: float) -> str:
        """``12.3 fps, about 31 s left`` after ``done`` frames at time ``now``."""
        elapsed = max(now - self.start, 1e-9)
        rate = done / elapsed
        left = (self.total - done) / rate if rate > 0 else float("inf")
        eta = _clock_text(left) if np.isfinite(left) else "?"
        return f"{rate:.1f} fps, about {eta} left"

    def update(self, done: int) -> None:
        now = self.clock()
        if done < self.total and now - self._last < self.interval:
            return
        if not self.tty and done >= self.total and not self._drawn:
            return  # a short render in a log: no line
        self._last = now
        frac = done / self.total
        if self.tty:
            bar = "#" * int(28 * frac)
            self.stream.write(
                f"\r{self.label} [{bar:<28}] {done}/{self.total} frames, {self.estimate(done, now)}"
            )
        else:
            self.stream.write(
                f"{self.label}: {100 * frac:3.0f}% ({done}/{self.total} frames), "
                f"{self.estimate(done, now)}\n"
            )
        self._drawn = True
        self.stream.flush()

    def close(self) -> None:
        if self.tty and self._drawn:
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
        raise InputError(Name("fps", "--fps"), f" must be in (0, {MAX_FPS:g}], got {fps:g}")
    return float(fps)


def frame_indices(anim: Animation, fps: float, seconds: float | None = None) -> NDArray[np.intp]:
    """Animation frames to show for an output at ``fps`` (nearest frame in time),
    over the first ``seconds`` (default: all)."""
    check_video_fps(fps)
    duration = (anim.n_frames - 1) / anim.fps
    if seconds is not None:
        if not (np.isfinite(seconds) and seconds > 0):
            raise InputError(f"video length must be a number of seconds > 0, got {seconds:g}")
        duration = min(duration, seconds)
    n = int(np.floor(duration * fps + 1e-9)) + 1
    idx = np.rint(np.arange(n) / fps * anim.fps).astype(np.intp)
    return np.clip(idx, 0, anim.n_frames - 1)


@dataclass(frozen=True)
class VideoSpec:
    """One video output: file (``.mp4``/``.gif``), size (W, H) px, frame rate,
    and ``seconds``: the first that many seconds of the animation (None: all)."""

    file: FilePath
    size: tuple[int, int]
    fps: float
    seconds: float | None = None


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


def _ffmpeg(size: tuple[int, int], fps: float, *args: str) -> list[str]:
    """An ffmpeg command reading rgb24 frames of ``size`` at ``fps`` from stdin."""
    import imageio_ffmpeg

    w, h = size
    return [
        imageio_ffmpeg.get_ffmpeg_exe(), "-nostdin", "-loglevel", "error", "-y",
        "-f", "rawvideo", "-pix_fmt", "rgb24", "-s", f"{w}x{h}", "-r", f"{fps:g}", "-i", "pipe:0",
        *args,
    ]  # fmt: skip


def gif_palette(frames: Sequence[NDArray[np.uint8]], out: FilePath) -> None:
    """Write the 256-colour palette (16x16 PNG) of ``frames`` (H, W, 3) to ``out``."""
    h, w = frames[0].shape[:2]
    cmd = _ffmpeg((w, h), 1.0, "-vf", "palettegen=stats_mode=full", "-f", "image2", str(out))
    data = b"".join(np.ascontiguousarray(f).tobytes() for f in frames)
    r = subprocess.run(cmd, input=data, capture_output=True)
    if r.returncode:
        raise RuntimeError(f"ffmpeg palettegen failed: {r.stderr.decode(errors='replace')[-300:]}")


class _GifWriter:
    """ffmpeg GIF on one palette (:func:`gif_palette`), Sierra-dithered, streamed."""

    def __init__(self, tmp: FilePath, size: tuple[int, int], fps: float, palette: FilePath):
        graph = "[0:v][1:v]paletteuse=dither=sierra2_4a:diff_mode=rectangle"
        cmd = _ffmpeg(size, fps, "-i", str(palette), "-lavfi", graph, "-loop", "0")
        self._proc = subprocess.Popen(
            [*cmd, "-f", "gif", str(tmp)], stdin=subprocess.PIPE, stderr=subprocess.PIPE
        )

    def send(self, img: NDArray[np.uint8]) -> None:
        assert self._proc.stdin is not None
        self._proc.stdin.write(np.ascontiguousarray(img).tobytes())

    def finish(self) -> None:
        _, err = self._proc.communicate()
        if self._proc.returncode:
            raise RuntimeError(f"ffmpeg GIF failed: {err.decode(errors='replace')[-300:]}")

    def close(self) -> None:
        if self._proc.poll() is None:  # stopped before finish(): no partial GIF
            self._proc.kill()
            self._proc.communicate()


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
    progress display of one's own, such as the editor's); ``progress`` shows
    :class:`Progress` on stderr. ``make_renderer(anim, size, camera)`` makes the
    renderer (default :class:`~quadwalk.render.gl.Renderer`; a crowd's draws
    several dogs).

    Frames are rendered once, at the first spec's size and the highest frame
    rate asked for; the other outputs get them downscaled (box filter, which
    also antialiases) at their own rates. Sizes must share one aspect ratio.
    A GIF's palette comes from :data:`PALETTE_SAMPLES` frames spread over it,
    rendered first. Each file appears only when complete (all are written
    atomically).
    """
    if not specs:
        return []
    specs = [VideoSpec(FilePath(s.file), tuple(s.size), float(s.fps), s.seconds) for s in specs]
    for s in specs:
        ext = output_format(s.file)
        if ext not in VIDEO_FORMATS:
            raise InputError(f"{s.file}: not a video format (use {', '.join(VIDEO_FORMATS)})")
        w, h = s.size
        if ext == ".mp4" and (w % 2 or h % 2):
            raise InputError(f"MP4 (yuv420p) needs an even width and height, got {w}x{h}")
        frame_indices(anim, s.fps, s.seconds)  # validates fps and seconds
    base = specs[0].size
    for s in specs[1:]:
        if abs(s.size[0] * base[1] - s.size[1] * base[0]) > max(base):
            raise InputError("videos rendered together must share one aspect ratio")
    master_fps = max(s.fps for s in specs)
    master = frame_indices(anim, master_fps)
    # Output frame j of spec s shows master frame pick[s][j] (nearest in time).
    picks = []
    for s in specs:
        n = len(frame_indices(anim, s.fps, s.seconds))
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
        scratch = FilePath(stack.enter_context(tempfile.TemporaryDirectory(prefix="quadwalk-")))
        for k, (s, p) in enumerate(zip(specs, picks, strict=True)):
            tmp = stack.enter_context(atomic_path(s.file))
            if output_format(s.file) == ".mp4":
                wr: Any = _Mp4Writer(tmp, s.size, s.fps, crf)
            else:
                sample = np.unique(p[np.linspace(0, len(p) - 1, PALETTE_SAMPLES).astype(int)])
                palette = scratch / f"palette{k}.png"
                gif_palette([_resize(im, s.size) for im in r.frames(master[sample])], palette)
                wr = _GifWriter(tmp, s.size, s.fps, palette)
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
    size: tuple[int, int] | None = None,
    camera: str = "follow",
    fps: float | None = None,
    progress: bool = True,
    crf: int = 21,
    on_frame: Callable[[int, int], None] | None = None,
    seconds: float | None = None,
) -> RenderResult:
    """Render ``anim`` to an MP4 or GIF file (chosen by the extension of ``out``).

    Parameters
    ----------
    size : (width, height) in pixels; MP4 needs both even. Default
        :data:`DEFAULT_SIZE` (a GIF 640x360).
    camera : ``follow`` | ``top`` | ``fixed`` (see :mod:`quadwalk.render.gl`).
    fps : output frame rate; default 30 for MP4 and 15 for GIF, at most the
        animation's own.
    progress : show a progress bar when stderr is a terminal.
    crf : x264 constant rate factor (lower is better quality, bigger file).
    on_frame : called as ``on_frame(done, total)`` after each frame.
    seconds : only the first this many seconds of the animation (default all).
    """
    out = FilePath(out)
    ext = output_format(out)
    if ext not in VIDEO_FORMATS:
        raise InputError(f"{out}: not a video format (use {', '.join(VIDEO_FORMATS)})")
    if fps is None:
        fps = min(DEFAULT_FPS[ext], anim.fps)
    spec = VideoSpec(out, DEFAULT_SIZE[ext] if size is None else size, float(fps), seconds)
    return render_videos(
        anim, [spec], camera=camera, progress=progress, crf=crf, on_frame=on_frame
    )[0]


def render_still(
    anim: Animation,
    out: str | FilePath,
    *,
    frame: int = 0,
    size: tuple[int, int] | None = None,
    camera: str = "follow",
) -> RenderResult:
    """Render one animation frame to a PNG file (``size`` default 1280x720)."""
    from PIL import Image

    out = FilePath(out)
    if output_format(out) != ".png":
        raise InputError(f"{out}: a still frame is written as .png")
    size = DEFAULT_SIZE[".png"] if size is None else size
    if not 0 <= frame < anim.n_frames:
        raise InputError(Name("frame", "--frame"), f" {frame} out of range 0..{anim.n_frames - 1}")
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
    size: tuple[int, int] | None = None,
    camera: str = "follow",
    fps: float | None = None,
    frame: int | None = None,
    progress: bool = True,
    seconds: float | None = None,
) -> RenderResult:
    """Render to ``out`` by its extension: ``.mp4``/``.gif`` video (the first
    ``seconds``, default all) or a ``.png`` still (``frame``, default the middle
    of the animation); ``size`` default :data:`DEFAULT_SIZE` of the format."""
    ext = output_format(out)
    if ext == ".png":
        if seconds is not None:
            raise InputError(Name("seconds", "--seconds"), " applies to video output only")
        k = anim.n_frames // 2 if frame is None else int(frame)
        return render_still(anim, out, frame=k, size=size, camera=camera)
    if frame is not None:
        raise InputError(Name("frame", "--frame"), " applies to .png output only")
    return render_video(
        anim, out, size=size, camera=camera, fps=fps, progress=progress, seconds=seconds
    )
