"""Export speed: glTF (.glb) and BVH for 10 minutes of 60 fps motion (36,000 frames).

Run: ``python benchmarks/bench_export.py``. The motion is the real walk on the
bundled Fig. 2 path, as many laps as make 600 s, trimmed to exactly 36,000
frames. Prints the wall time of each export (best of 3) and the file sizes.
"""

from __future__ import annotations

import dataclasses
import tempfile
import time
from pathlib import Path as FilePath

from quadwalk.animate import walk
from quadwalk.animation import Animation
from quadwalk.cli import example_file
from quadwalk.export.bvh import export_bvh
from quadwalk.export.gltf import export_gltf
from quadwalk.export.mesh import dog_mesh
from quadwalk.path import build_path, load_path_graph
from timing import best_of

FPS = 60.0
FRAMES = 36_000


def ten_minutes() -> Animation:
    graph = load_path_graph(example_file("fig2"))
    length = build_path(graph).total_length
    anim = walk(graph, fps=FPS, laps=1.02 * FRAMES / FPS / length)  # 1 m/s
    assert anim.n_frames >= FRAMES, anim.n_frames
    f = slice(0, FRAMES)
    return dataclasses.replace(
        anim,
        **{
            k: getattr(anim, k)[f]
            for k in (
                "time", "s", "curvature", "lean", "speed", "phase", "segment",
                "root_position", "joint_rotation", "foot_position", "contact",
            )
        },
    )  # fmt: skip


def main() -> None:
    t0 = time.perf_counter()
    anim = ten_minutes()
    t_walk = time.perf_counter() - t0
    t0 = time.perf_counter()
    mesh = dog_mesh(anim.skeleton)
    t_mesh = time.perf_counter() - t0
    print(f"motion: {anim.n_frames} frames at {anim.fps:g} fps ({anim.n_frames / anim.fps:.0f} s)")
    print(f"  walk generation {t_walk:.2f} s, dog mesh {t_mesh * 1000:.0f} ms "
          f"({mesh.n_triangles} triangles)")  # fmt: skip
    with tempfile.TemporaryDirectory() as d:
        glb = FilePath(d) / "dog.glb"
        bvh = FilePath(d) / "dog.bvh"
        t = best_of(lambda: export_gltf(anim, glb))
        print(f"glTF export: {t:.2f} s  ({glb.stat().st_size / 2**20:.1f} MiB)")
        t = best_of(lambda: export_gltf(anim, glb, mesh=mesh))
        print(f"glTF export, mesh prebuilt: {t:.2f} s")
        t = best_of(lambda: export_bvh(anim, bvh))
        print(f"BVH export:  {t:.2f} s  ({bvh.stat().st_size / 2**20:.1f} MiB)")


if __name__ == "__main__":
    main()
