"""Matplotlib figures: the path graph as in the paper's Fig. 3."""

from __future__ import annotations

from pathlib import Path as FilePath
from typing import TYPE_CHECKING

import numpy as np

from quadwalk.errors import InputError
from quadwalk.path.geometry import directed_tangents
from quadwalk.path.graph import PathGraph
from quadwalk.path.segments import Path
from quadwalk.util import atomic_path

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

PATH_COLOR = "#1f3b73"
FAINT = "#b8bcc4"
FIGURE_FORMATS = (".png", ".svg", ".pdf")


def _new_figure(size: tuple[float, float] = (9.0, 7.0)) -> tuple[Figure, Axes]:
    # The Agg canvas directly: no pyplot state machine, no display needed.
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=size, dpi=110)
    FigureCanvasAgg(fig)
    return fig, fig.add_subplot()


def candidate_tangents(graph: PathGraph) -> np.ndarray:
    """All four common tangents of every neighbouring pair, shape (K, 2, 2).

    Each row is a segment ``[[x0, y0], [x1, y1]]``; pairs where a tangent does
    not exist contribute nothing.
    """
    n = len(graph.circles)
    m = n if graph.closed else n - 1
    ia = np.arange(m)
    ib = (ia + 1) % n
    C, R = graph.centers, graph.radii
    segs = []
    for sa, sb in ((1, 1), (-1, -1), (1, -1), (-1, 1)):
        p_a, p_b, _, ok = directed_tangents(
            C[ia], R[ia], np.full(m, sa), C[ib], R[ib], np.full(m, sb)
        )
        segs.append(np.stack([p_a[ok], p_b[ok]], axis=1))
    return np.concatenate(segs, axis=0)


def plot_path_graph(
    graph: PathGraph, path: Path, ax: Axes | None = None, *, step: float = 0.02
) -> Axes:
    """Draw the path graph like the paper's Fig. 3.

    Circles are drawn faint and numbered C1..Cn at their centres, every
    candidate common tangent between neighbours faint, and the chosen path
    thick with its arcs and lines labelled (A1, L2, ...) and arrows showing the
    direction of travel.
    """
    if ax is None:
        _, ax = _new_figure()
    theta = np.linspace(0.0, 2 * np.pi, 361)
    span = np.ptp(
        np.concatenate(
            [graph.centers + graph.radii[:, None], graph.centers - graph.radii[:, None]]
        ),
        axis=0,
    ).max()
    for i, c in enumerate(graph.circles, 1):
        ax.plot(
            c.center[0] + c.radius * np.cos(theta),
            c.center[1] + c.radius * np.sin(theta),
            color=FAINT,
            lw=1.0,
            zorder=1,
        )
        ax.plot(*c.center, marker="+", color=FAINT, ms=6, zorder=1)
        ax.annotate(
            f"C{i}",
            c.center,
            ha="center",
            va="center",
            fontsize=10,
            color="#555b66",
            zorder=2,
            xytext=(0, -11),
            textcoords="offset points",
        )
    for seg in candidate_tangents(graph):
        ax.plot(seg[:, 0], seg[:, 1], color=FAINT, lw=0.7, ls="--", zorder=1)

    L = path.total_length
    s = np.linspace(0.0, L, max(2, int(np.ceil(L / step)) + 1))
    if path.closed:
        s[-1] = np.nextafter(L, 0.0)  # stay on the last segment instead of wrapping
    pts = path.evaluate(s).position
    ax.plot(pts[:, 0], pts[:, 1], color=PATH_COLOR, lw=3.0, solid_capstyle="round", zorder=3)

    # Lines are marked before their middle so crossing tangents (a figure
    # eight) keep their labels apart.
    mid = path.s0 + np.where(path.is_arc, 0.5, 0.4) * path.length
    at = path.evaluate(mid)
    normal = np.stack([-np.sin(at.heading), np.cos(at.heading)], axis=-1)
    offset = 0.035 * span
    for j, label in enumerate(path.labels):
        if path.length[j] <= 1e-9:
            continue
        p, h = at.position[j], at.heading[j]
        d = 0.02 * span * np.array([np.cos(h), np.sin(h)])
        ax.annotate(
            "",
            xy=p + d,
            xytext=p - d,
            zorder=4,
            arrowprops={"arrowstyle": "-|>", "color": PATH_COLOR, "lw": 0, "mutation_scale": 16},
        )
        # Arcs are labelled outside their circle, lines on their left.
        side = -np.sign(path.curvature[j]) if path.is_arc[j] else 1.0
        q = p + side * offset * normal[j]
        ax.text(
            q[0],
            q[1],
            label,
            ha="center",
            va="center",
            fontsize=9,
            zorder=5,
            color="#b3261e" if path.is_arc[j] else "#1b6e20",
            fontweight="bold",
        )
    ax.plot(*path.start[0], marker="o", color=PATH_COLOR, ms=7, zorder=5)
    if not path.closed:
        ax.plot(*path.end[-1], marker="s", color=PATH_COLOR, ms=7, zorder=5)
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    kind = "closed" if graph.closed else "open"
    ax.set_title(f"Path graph: {len(graph.circles)} circles, {kind}, length {L:.2f} m")
    ax.grid(True, color="#eeeeee", lw=0.6, zorder=0)
    return ax


def save_figure(fig: Figure, out: str | FilePath) -> None:
    """Save a figure atomically; the format follows the extension (png, svg, pdf)."""
    out = FilePath(out)
    if out.suffix.lower() not in FIGURE_FORMATS:
        raise InputError(
            f"{out}: unknown figure format {out.suffix!r} (use {', '.join(FIGURE_FORMATS)})"
        )
    with atomic_path(out) as tmp:
        fig.savefig(tmp, bbox_inches="tight", format=out.suffix.lower().lstrip("."))
