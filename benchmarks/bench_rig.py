"""Driving a user's rig: read, find chains, drive round Fig. 2, write the .glb back.

Run: ``python benchmarks/bench_rig.py``. The rig is Rigify's wolf meta-rig
(190 bones, from the script in the bpy wheel, skinned to a box per bone by
tests/rig_fixtures.py), walking examples/fig2.json at 1 m/s, 60 fps. Prints
the wall time of each stage (best of 3) and the frames posed per second.
"""

from __future__ import annotations

import sys
import tempfile
from pathlib import Path as FilePath

HERE = FilePath(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent / "tests"))

from quadwalk.cli import example_file  # noqa: E402
from quadwalk.path import load_path_graph  # noqa: E402
from quadwalk.rig import drive, find_chains, read_rig, write_gltf_clip  # noqa: E402
from quadwalk.rig.limits import max_speed  # noqa: E402
from rig_fixtures import build_rig, rigify_metarig  # noqa: E402
from timing import best_of  # noqa: E402


def main() -> None:
    graph = load_path_graph(example_file("fig2"))
    with tempfile.TemporaryDirectory() as d:
        src = build_rig(FilePath(d) / "wolf.glb", rigify_metarig("Animals/wolf"))
        rig = read_rig(src)
        chains = find_chains(rig)
        t_read = best_of(lambda: find_chains(read_rig(src)))
        motion = drive(rig, chains, graph, speed=1.0, gait="walk", fps=60)
        t_drive = best_of(lambda: drive(rig, chains, graph, speed=1.0, gait="walk", fps=60))
        out = FilePath(d) / "wolf_walk.glb"
        t_write = best_of(lambda: write_gltf_clip(src, motion, out))
        t_limit = best_of(lambda: max_speed(rig, chains, "walk"), repeat=1)
        F, B = motion.local_rotation.shape[:2]
        print(f"rig: Rigify wolf meta-rig, {B} bones; walk: {F} frames ({motion.time[-1]:.1f} s)")
        print(f"read + find chains  {t_read * 1e3:8.1f} ms")
        print(f"drive (plan + pose) {t_drive * 1e3:8.1f} ms  ({F / t_drive:,.0f} frames/s)")
        print(f"write .glb          {t_write * 1e3:8.1f} ms  ({out.stat().st_size / 1e6:.1f} MB)")
        print(f"fastest walk search {t_limit * 1e3:8.1f} ms  (bisection, refusals only)")


if __name__ == "__main__":
    main()
