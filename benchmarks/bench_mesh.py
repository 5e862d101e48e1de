"""The default dog's skin: build time (distance field, marching cubes, smoothing, weights),
size, and the speed of its linear blend skinning (one frame, as the renderer does it, and
a block of frames, as the exporters' checks do).

    python benchmarks/bench_mesh.py

Targets: a build under 1-2 s on the 2-core development machine (then cached per
skeleton shape); 10k-40k triangles.
"""

from __future__ import annotations

import time

import numpy as np

from quadwalk.animate import walk
from quadwalk.demo import example_graph_file
from quadwalk.export.mesh import Skin, bone_matrices, dog_mesh, skinning_matrices
from quadwalk.export.mesh import _unit_mesh as unit_mesh
from quadwalk.path import load_path_graph


def best_of(fn, n: int = 3) -> float:
    """Best wall time of ``n`` calls, seconds."""
    best = float("inf")
    for _ in range(n):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best


def main() -> None:
    dog_mesh()  # imports and first build out of the way

    def build() -> None:
        unit_mesh.cache_clear()
        dog_mesh()

    t_build = best_of(build)
    t_cached = best_of(dog_mesh, 5)
    m = dog_mesh()
    print(f"mesh build        : {t_build * 1e3:7.1f} ms (cached: {t_cached * 1e3:.2f} ms)")
    print(f"mesh size         : {m.n_vertices} vertices, {m.n_triangles} triangles")
    anim = walk(load_path_graph(example_graph_file("fig2")), fps=30.0, laps=0.2)
    skin = Skin.from_mesh(m, len(anim.skeleton))
    B = bone_matrices(anim, anim.n_frames // 2)
    t1 = best_of(lambda: skin.skin(B), 20)
    A = skinning_matrices(anim, np.arange(16))
    t16 = best_of(lambda: skin.skin(A), 5)
    print(f"skin one frame    : {t1 * 1e3:7.2f} ms")
    print(f"skin 16 frames    : {t16 * 1e3:7.2f} ms ({t16 / 16 * 1e3:.2f} ms a frame)")


if __name__ == "__main__":
    main()
