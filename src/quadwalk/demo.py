"""``quadwalk demo``: the main job on the bundled Fig. 2 path graph.

Walks the dog one lap, writes the animation (.npz), glTF (.glb), BVH, the
plots, an MP4 and a small GIF into one directory, and returns the motion
metrics. Every file goes through the atomic writers, so an interrupted demo
leaves only complete files.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path as FilePath
from typing import Any

from quadwalk.errors import InputError

#: The demo's video settings: the MP4 is the whole lap; the GIF every third MP4
#: frame at half size over the first GIF_SECONDS, a few MB for a README or a chat
#: (a GIF of a moving camera costs about 24 kB a frame at this size).
MP4_SIZE = (854, 480)
MP4_FPS = 30.0
GIF_SIZE = (427, 240)
GIF_FPS = 10.0
GIF_SECONDS = 15.0


@dataclass
class DemoResult:
    """What the demo wrote (``files``: (path, description)), the metrics report
    (``report``, with a ``table()``), and wall seconds per step."""

    files: list[tuple[FilePath, str]] = field(default_factory=list)
    report: Any = None
    seconds: dict[str, float] = field(default_factory=dict)


def say(line: str) -> None:
    """Print one line at once, also when stdout is a pipe or a file (a log, CI),
    where Python would otherwise hold it back until the demo ends."""
    print(line, flush=True)


def run_demo(
    out: str | FilePath = "quadwalk-demo",
    *,
    log: Callable[[str], None] = say,
    mp4_size: tuple[int, int] = MP4_SIZE,
    progress: bool = True,
) -> DemoResult:
    """Run the demo into directory ``out`` (created if missing).

    ``log`` gets a line per step; ``progress`` shows the render's progress and
    time left on stderr (a bar on a terminal, a line every 10 s elsewhere).
    """
    from quadwalk.animate import walk
    from quadwalk.animation import save_animation
    from quadwalk.export.bvh import export_bvh
    from quadwalk.export.gltf import export_gltf
    from quadwalk.path import load_path_graph
    from quadwalk.path.io import example_file
    from quadwalk.render.plots import PLOT_KINDS, plot_animation
    from quadwalk.render.video import VideoSpec, render_videos

    out = FilePath(out)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise InputError(f"{out}: cannot create the output directory: {e.strerror}") from None
    res = DemoResult()

    def step(name: str, fn: Callable[[], Any]) -> Any:
        t0 = time.perf_counter()
        value = fn()
        res.seconds[name] = time.perf_counter() - t0
        return value

    log(f"walking one lap of Fig. 2 into {out}/ ...")
    graph = load_path_graph(example_file("fig2"))
    anim = step("walk", lambda: walk(graph, fps=60.0, laps=1.0))
    log(
        f"walked one lap of Fig. 2: {anim.s[-1] - anim.s[0]:.2f} m in {anim.time[-1]:.1f} s, "
        f"{anim.n_frames} frames at {anim.fps:g} fps"
    )

    def wrote(path: FilePath, what: str) -> None:
        res.files.append((path, what))
        log(f"wrote {path}  ({what}, {path.stat().st_size / 1e6:.2f} MB)")

    f = out / "fig2.npz"
    step("npz", lambda: save_animation(anim, f))
    wrote(f, "animation")
    f = out / "fig2.glb"
    step("glb", lambda: export_gltf(anim, f))
    wrote(f, "glTF 2.0, skinned dog + walk clip")
    f = out / "fig2.bvh"
    step("bvh", lambda: export_bvh(anim, f))
    wrote(f, "BVH skeleton motion")
    for kind in PLOT_KINDS:
        f = out / f"{kind}.png"
        step(f"plot {kind}", lambda f=f, kind=kind: plot_animation(anim, kind, f))
        wrote(f, f"plot: {kind}")
    mp4, gif = out / "fig2.mp4", out / "fig2.gif"
    specs = [VideoSpec(mp4, mp4_size, MP4_FPS), VideoSpec(gif, GIF_SIZE, GIF_FPS, GIF_SECONDS)]
    log(
        f"rendering {mp4.name} ({mp4_size[0]}x{mp4_size[1]}, {anim.time[-1]:.0f} s at "
        f"{MP4_FPS:g} fps) and {gif.name}: the longest step, with its own time estimate"
    )
    rm, rg = step("video", lambda: render_videos(anim, specs, progress=progress))
    wrote(mp4, f"H.264 video {rm.size[0]}x{rm.size[1]}, {rm.frames} frames at {rm.fps:g} fps")
    wrote(gif, f"GIF {rg.size[0]}x{rg.size[1]}, {rg.frames} frames at {rg.fps:g} fps")

    from quadwalk.metrics import check

    log("measuring the motion ...")
    res.report = step("metrics", lambda: check(anim))
    return res
