"""Stick-figure views of the skeleton: side and front, in the dog's own frame."""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np

from quadwalk.animation import Animation
from quadwalk.render.palette import LEG_COLORS

if TYPE_CHECKING:
    from matplotlib.figure import Figure


def _bone_color(name: str) -> str:
    return LEG_COLORS.get(name[:2], "#333333")


def body_frame_coordinates(anim: Animation, frame: int) -> np.ndarray:
    """Joint positions of one frame in the dog's frame, shape (J, 3), metres.

    x along the body (pelvis to chest, on the ground), y to its left, z up,
    origin at the root.
    """
    P = anim.joint_position[frame]
    sk = anim.skeleton
    d = P[sk.index("chest"), :2] - P[sk.index("pelvis"), :2]
    u = d / np.linalg.norm(d)
    v = np.array([-u[1], u[0]])
    rel = P[:, :2] - P[0, :2]
    return np.column_stack([rel @ u, rel @ v, P[:, 2]])


def plot_stick_figures(anim: Animation, frames: Sequence[int]) -> Figure:
    """Side (top row) and front (bottom row) stick figures at ``frames``.

    Legs are coloured LF red, RF blue, LH orange, RH cyan; feet in contact
    are drawn filled.
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    n = len(frames)
    fig = Figure(figsize=(2.6 * n, 5.2), dpi=110)
    FigureCanvasAgg(fig)
    sk = anim.skeleton
    size = sk.size
    for i, f in enumerate(frames):
        X = body_frame_coordinates(anim, int(f))
        for row, (a, b, lim) in enumerate(((0, 2, (-0.75, 0.75)), (1, 2, (-0.35, 0.35)))):
            ax = fig.add_subplot(2, n, row * n + i + 1)
            for j, p in enumerate(sk.parents):
                if p > 0:
                    ax.plot(
                        [X[p, a], X[j, a]],
                        [X[p, b], X[j, b]],
                        "-",
                        lw=2,
                        color=_bone_color(sk.names[j]),
                        solid_capstyle="round",
                    )
            for k, leg in enumerate(("LF", "RF", "LH", "RH")):
                j = sk.index(f"{leg}_paw")
                ax.plot(
                    X[j, a],
                    X[j, b],
                    "o",
                    ms=5,
                    color=LEG_COLORS[leg],
                    mfc=LEG_COLORS[leg] if anim.contact[f, k] else "white",
                )
            ax.axhline(0.0, color="#5b8a3c", lw=1)
            ax.set_aspect("equal")
            ax.set_xlim(lim[0] * size, lim[1] * size)
            ax.set_ylim(-0.03 * size, 0.75 * size)
            ax.tick_params(labelsize=7)
            if row == 0:
                ax.set_title(
                    f"t={anim.time[f]:.2f} s {anim.label[f]}\n"
                    f"lean {np.degrees(anim.lean[f]):+.1f}°",
                    fontsize=8,
                )
    fig.suptitle(
        "Side view (top, facing right) and front view (bottom, from ahead; "
        "the dog's left is to the right)",
        fontsize=9,
    )
    return fig


def stick_frames(anim: Animation, per_part: int = 3) -> list[int]:
    """Frames worth showing: ``per_part`` across half a stride in the middle of
    the longest straight stretch and of the tightest arc."""
    k = np.abs(anim.curvature)
    cycle = anim.fps / max(float(np.median(np.gradient(anim.phase))) * anim.fps, 1e-9)
    step = max(1, round(cycle / (2 * per_part)))
    parts = [k == 0]
    if k.max() > 0:
        parts.append(k == k.max())
    picks: list[int] = []
    for mask in parts:
        idx = np.flatnonzero(mask)
        if idx.size == 0:
            continue
        # The middle of the longest run of consecutive frames.
        run = max(np.split(idx, np.flatnonzero(np.diff(idx) > 1) + 1), key=len)
        mid = int(run[len(run) // 2])
        picks += [min(anim.n_frames - 1, mid + i * step) for i in range(per_part)]
    return picks
