"""The README's picture of a driven rig: Rigify's wolf meta-rig walking Fig. 2.

Run by hand: ``python tests/rig_picture.py docs/img/rig-wolf.png``. The wolf is
built from the meta-rig script in the bpy wheel (tests/rig_fixtures.py), driven
at 1 m/s, written back as .glb and read back: every bone drawn comes from the
forward kinematics of the written file (tests/test_rig.py's ``file_fk``).
Left: the whole path from above, a skeleton every 1.5 s. Right: one stride seen
from the side in the body's frame, feet down marked.
"""

from __future__ import annotations

import sys
import tempfile
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

import quadwalk
from quadwalk.rig import drive, find_chains, read_rig, write_gltf_clip
from rig_fixtures import build_rig, rigify_metarig
from test_rig import FIG2, file_fk


def main(out: str) -> None:
    with tempfile.TemporaryDirectory() as d:
        src = build_rig(Path(d) / "wolf.glb", rigify_metarig("Animals/wolf"))
        rig = read_rig(src)
        chains = find_chains(rig)
        motion = drive(rig, chains, quadwalk.load_path_graph(FIG2), speed=1.0, gait="walk",
                       fps=30)  # fmt: skip
        dst = Path(d) / "wolf_walk.glb"
        write_gltf_clip(src, motion, dst)
        names, P = file_fk(dst)
    idx = [names.index(n) for n in rig.names]
    P = P[:, idx] @ rig.world.T  # the file's world -> quadwalk's (z up), the path's own
    legs = {b: leg.name for leg in chains.legs for b in leg.bones}
    colour = {"LF": "#d95f02", "LH": "#d95f02", "RF": "#1b9e77", "RH": "#1b9e77"}
    path = motion.plan.path
    line = path.evaluate(np.linspace(0.0, path.total_length, 3000)).position
    fig = plt.figure(figsize=(12, 8))
    grid = fig.add_gridspec(2, 2, height_ratios=(1.6, 1), width_ratios=(1, 1.25))
    whole, zoom, side = fig.add_subplot(grid[0, 0]), fig.add_subplot(grid[0, 1]), None
    side = fig.add_subplot(grid[1, :])

    def skeleton(ax: plt.Axes, f: int, x: np.ndarray, y: np.ndarray, lw: float) -> None:
        for b, p in enumerate(rig.parents):
            if p >= 0:
                ax.plot(x[[p, b]], y[[p, b]], lw=lw, color=colour.get(legs.get(b, ""), "#444"))

    whole.plot(line[:, 0], line[:, 1], color="0.75", lw=1.0)
    for f in range(0, len(motion.time), 45):
        skeleton(whole, f, P[f, :, 0], P[f, :, 1], 0.6)
    whole.set_aspect("equal")
    whole.set_title("Rigify wolf meta-rig on Fig. 2 at 1 m/s, every 1.5 s", fontsize=10)
    # A close look at the tightest turn.
    mid = int(np.argmax(np.abs(motion.plan.curvature)))
    frames = np.arange(max(0, mid - 60), min(len(motion.time), mid + 61), 20)
    zoom.plot(line[:, 0], line[:, 1], color="0.75", lw=1.0)
    for f in frames:
        skeleton(zoom, f, P[f, :, 0], P[f, :, 1], 0.9)
    for i in range(4):
        down = motion.contact[frames[0] : frames[-1], i]
        pts = P[frames[0] : frames[-1], chains.legs[i].foot][down]
        zoom.plot(pts[:, 0], pts[:, 1], "k.", ms=2)
    box = P[frames].reshape(-1, 3)
    zoom.set_xlim(box[:, 0].min() - 0.3, box[:, 0].max() + 0.3)
    zoom.set_ylim(box[:, 1].min() - 0.3, box[:, 1].max() + 0.3)
    zoom.set_aspect("equal")
    zoom.set_title("the tightest turn, every 0.67 s; dots: feet down", fontsize=10)
    f0 = 120
    for k, f in enumerate(range(f0, f0 + 20, 4)):
        h = motion.plan.heading[f]
        c, s = np.cos(h), np.sin(h)
        rel = P[f, :, :2] - motion.plan.position[f]
        skeleton(side, f, rel[:, 0] * c + rel[:, 1] * s + 2.1 * k, P[f, :, 2], 1.1)
        for i, leg in enumerate(chains.legs):
            if motion.contact[f, i]:
                x = (rel[leg.foot, 0] * c + rel[leg.foot, 1] * s) + 2.1 * k
                side.plot(x, P[f, leg.foot, 2], "k.", ms=6)
    side.axhline(0.0, color="0.6", lw=0.6)
    side.set_aspect("equal")
    side.set_title("side view in the body's frame, 0.13 s apart; dots: feet down", fontsize=10)
    side.set_yticks([0, 0.5, 1.0])
    side.set_xticks([])
    fig.tight_layout()
    fig.savefig(out, dpi=90)


if __name__ == "__main__":
    main(sys.argv[1] if len(sys.argv) > 1 else "rig-wolf.png")
