"""Render speed: frames per second at 640x480 and 1280x720 (FXAA, as videos are
rendered; and 4x MSAA, as stills are), and the wall time of the whole
``quadwalk demo``.

    python benchmarks/bench_render.py            # fps + demo
    python benchmarks/bench_render.py --no-demo  # fps only

Target: >= 30 fps at 640x480 on the 2-core development machine (Mesa llvmpipe).
"""

from __future__ import annotations

import argparse
import tempfile
import time

from quadwalk.animate import walk
from quadwalk.path import load_path_graph
from quadwalk.path.io import example_file
from quadwalk.render.gl import Renderer


def render_fps(anim, size: tuple[int, int], samples: int, n: int = 120) -> float:
    """Best of three runs of ``n`` pipelined frames."""
    with Renderer(anim, size, "follow", samples=samples) as r:
        r.render(0)
        best = 0.0
        for rep in range(3):
            t0 = time.perf_counter()
            for _ in r.frames(range(rep * n, (rep + 1) * n)):
                pass
            best = max(best, n / (time.perf_counter() - t0))
    return best


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--no-demo", action="store_true", help="skip the demo timing")
    args = ap.parse_args()
    anim = walk(load_path_graph(example_file("fig2")), fps=30.0)
    for size in ((640, 480), (1280, 720)):
        for samples, label in ((0, "FXAA"), (4, "4x MSAA")):
            fps = render_fps(anim, size, samples)
            print(f"render {size[0]}x{size[1]} {label:8}: {fps:6.1f} fps")
    if not args.no_demo:
        from quadwalk.demo import run_demo

        with tempfile.TemporaryDirectory() as d:
            t0 = time.perf_counter()
            res = run_demo(d, log=lambda s: None, progress=False)
            wall = time.perf_counter() - t0
        steps = ", ".join(f"{k} {v:.1f} s" for k, v in res.seconds.items() if v >= 0.5)
        print(f"quadwalk demo wall time: {wall:.1f} s ({steps})")


if __name__ == "__main__":
    main()
