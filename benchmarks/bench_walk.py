"""Motion generation speed and memory: dog-frames per second around the Fig. 2 loop.

Run: ``python benchmarks/bench_walk.py``. Targets: >= 200,000 dog-frames/s
and <= 1 kB per dog-frame on a 2-core machine.
"""

from __future__ import annotations

import time
import tracemalloc

import numpy as np

from quadwalk.animate import walk, walk_many
from quadwalk.cli import example_file
from quadwalk.path import build_path, load_path_graph


def result_bytes(anim) -> int:
    """Bytes the Animation holds per frame-dependent array (its own storage)."""
    names = (
        "time",
        "s",
        "curvature",
        "lean",
        "speed",
        "phase",
        "segment",
        "root_position",
        "joint_rotation",
        "foot_position",
        "contact",
    )
    return sum(getattr(anim, n).nbytes for n in names)


def bench(label: str, fn, frames_of) -> None:
    fn()  # warm up
    best = np.inf
    for _ in range(3):
        t0 = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t0)
    frames = frames_of(out)
    tracemalloc.start()
    out = fn()
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    anims = out if isinstance(out, list) else [out]
    held = sum(result_bytes(a) for a in anims)
    print(
        f"{label}: {frames} dog-frames in {best:.3f} s = {frames / best:,.0f} dog-frames/s; "
        f"result {held / frames:.0f} B/dog-frame, peak while generating "
        f"{peak / frames:.0f} B/dog-frame"
    )


def main() -> None:
    graph = load_path_graph(example_file("fig2"))
    path = build_path(graph)
    laps = 600.0 / path.total_length  # ten minutes at 1 m/s
    bench(
        "1 dog, 10 min at 60 fps", lambda: walk(graph, speed=1.0, laps=laps), lambda a: a.n_frames
    )
    rng = np.random.default_rng(0)
    dogs = [
        {"graph": graph, "speed": float(v), "size": float(z), "laps": 1.0}
        for v, z in zip(rng.uniform(0.7, 1.1, 100), rng.uniform(0.9, 1.2, 100), strict=True)
    ]
    bench(
        "100 dogs at once, one lap each",
        lambda: walk_many(dogs),
        lambda out: sum(a.n_frames for a in out),
    )


if __name__ == "__main__":
    main()
