"""Matplotlib figures: the path graph as in the paper's Fig. 3, and plots of
an animation: footprints, the footfall (gait) diagram, lean along the path
and stride lengths. Everything is drawn on Agg figures made directly (no
pyplot state) and saved through :func:`save_figure` (atomic)."""

from __future__ import annotations

from pathlib import Path as FilePath
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from quadwalk.animation import Animation
from quadwalk.body.skeleton import LEGS
from quadwalk.constants import G
from quadwalk.errors import InputError
from quadwalk.path.graph import PathGraph, candidate_tangents
from quadwalk.path.segments import Path
from quadwalk.render.palette import LEG_COLORS
from quadwalk.util import atomic_path

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

PATH_COLOR = "#1f3b73"
FAINT = "#b8bcc4"
FIGURE_FORMATS = (".png", ".svg", ".pdf")


def new_figure(size: tuple[float, float] = (9.0, 7.0)) -> tuple[Figure, Axes]:
    # The Agg canvas directly: no pyplot state machine, no display needed.
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=size, dpi=110)
    FigureCanvasAgg(fig)
    return fig, fig.add_subplot()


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
        _, ax = new_figure()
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


# ----------------------------------------------------------------- animation plots

PLOT_KINDS = ("path", "footprints", "gait", "speed", "lean", "stride", "stick")


def footholds(anim: Animation) -> list[tuple[NDArray[np.float64], NDArray[np.intp]]]:
    """Stance footholds per leg, in :data:`LEGS` order.

    Each entry is ``(positions (N, 3) m, mid-stance frame (N,))``: the foot's
    mean position over each stance interval (a planted foot does not move, so
    that is where it stood) and the frame in the middle of the stance.
    """
    c = np.asarray(anim.contact, bool)
    F = len(c)
    out = []
    for leg in range(c.shape[1]):
        x = np.concatenate([[False], c[:, leg], [False]]).astype(np.int8)
        d = np.diff(x)
        start, end = np.flatnonzero(d == 1), np.flatnonzero(d == -1)  # [start, end)
        if len(start) == 0:
            out.append((np.zeros((0, 3)), np.zeros(0, np.intp)))
            continue
        csum = np.vstack([np.zeros((1, 3)), np.cumsum(anim.foot_position[:, leg], axis=0)])
        mean = (csum[end] - csum[start]) / (end - start)[:, None]
        out.append((mean, np.minimum((start + end - 1) // 2, F - 1)))
    return out


def _anim_path(anim: Animation) -> tuple[PathGraph, Path] | None:
    return None if anim.path is None else (anim.path_graph, anim.path)


def _draw_footholds(anim: Animation, ax: Axes, ms: float = 3.0) -> None:
    for leg, (pos, _) in zip(LEGS, footholds(anim), strict=True):
        ax.plot(
            pos[:, 0],
            pos[:, 1],
            ls="none",
            marker="o",
            ms=ms,
            mew=0,
            color=LEG_COLORS[leg],
            label=leg,
            zorder=6,
        )


def plot_path_with_footprints(anim: Animation, ax: Axes | None = None) -> Axes:
    """The walked path graph as in the paper's Fig. 3 with every stance foothold,
    coloured by leg."""
    if ax is None:
        _, ax = new_figure((10.0, 7.5))
    scene = _anim_path(anim)
    if scene is not None:
        plot_path_graph(*scene, ax)
    else:
        ax.plot(*anim.root_position[:, :2].T, color=PATH_COLOR, lw=2)
        ax.set_aspect("equal")
    _draw_footholds(anim, ax, ms=2.0)
    ax.legend(loc="upper right", title="footholds", fontsize=8, markerscale=2)
    return ax


def plot_footprints(anim: Animation, ax: Axes | None = None, *, window: float = 2.4) -> Axes:
    """Footprints close up around the tightest arc the dog walked: inner legs
    step short, outer legs long (paper Fig. 1). ``window`` is the side, m."""
    if ax is None:
        _, ax = new_figure((8.0, 8.0))
    k = int(np.argmax(np.abs(anim.curvature)))
    centre = anim.root_position[k, :2]
    scene = _anim_path(anim)
    if scene is not None:
        graph, path = scene
        th = np.linspace(0, 2 * np.pi, 361)
        for c, r in zip(graph.centers, graph.radii, strict=True):
            ax.plot(c[0] + r * np.cos(th), c[1] + r * np.sin(th), color=FAINT, lw=1.0)
        L = path.total_length
        s = np.linspace(0.0, np.nextafter(L, 0), max(2, int(L / 0.01)))
        p = path.evaluate(s).position
    else:
        p = anim.root_position[:, :2]
    # The body centre walks the path exactly (eq. 3): one solid line is both.
    ax.plot(*p.T, color=PATH_COLOR, lw=2.5, alpha=0.8, zorder=3, label="path = body centre")
    for leg, (pos, _) in zip(LEGS, footholds(anim), strict=True):
        ax.plot(
            pos[:, 0],
            pos[:, 1],
            ls="-",
            lw=0.6,
            marker="o",
            ms=5,
            color=LEG_COLORS[leg],
            label=leg,
            zorder=6,
        )
    half = window / 2
    ax.set_xlim(centre[0] - half, centre[0] + half)
    ax.set_ylim(centre[1] - half, centre[1] + half)
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    label = anim.label[k]
    ax.set_title(f"Footholds on {label} (curvature {anim.curvature[k]:+.2f} 1/m), coloured by leg")
    ax.legend(loc="upper right", fontsize=8)
    ax.grid(True, color="#eeeeee", lw=0.6, zorder=0)
    return ax


#: Colour of each gait in the speed and footfall plots.
GAIT_COLORS = {
    "walk": "#4c9be8", "trot": "#59b36b", "pace": "#9b6bd1", "canter": "#f0a33a",
    "gallop": "#e0533d", "transverse-gallop": "#b8336a", "transition": "#bbbbbb",
}  # fmt: skip


def _gait_window(anim: Animation, cycles: float) -> slice:
    """Frames of ``cycles`` gait cycles: from the first full cycle, or, when the gait
    changes, around the first change (a third of the window before it)."""
    phase = anim.phase
    change = np.flatnonzero(np.diff(anim.gait_index.astype(np.int64)) != 0)
    if change.size:
        p0 = phase[change[0] + 1] - cycles / 3.0
        t0_i = int(np.searchsorted(phase, max(p0, phase[0])))
    else:
        t0_i = int(np.searchsorted(phase, np.floor(phase[0]) + 1.0))
    if t0_i >= len(phase) - 1:
        t0_i = 0
    t1_i = int(np.searchsorted(phase, phase[t0_i] + cycles))
    return slice(t0_i, min(max(t1_i, t0_i + 2), len(phase)))


def plot_gait(anim: Animation, ax: Axes | None = None, *, cycles: float | None = None) -> Axes:
    """Hildebrand-style footfall diagram: one row per leg (LF RF LH RH), dark
    bars while the foot is on the ground, over ``cycles`` gait cycles (default 4,
    or 7 around the first gait change, shaded by the planned gait)."""
    changes = len(set(anim.gait_index.tolist())) > 1
    cycles = cycles if cycles is not None else (7.0 if changes else 4.0)
    if ax is None:
        _, ax = new_figure((10.0, 3.6))
    sl = _gait_window(anim, cycles)
    tt = anim.time[sl]
    dt = 1.0 / anim.fps
    rows = len(LEGS)
    for row in range(rows):
        c = np.asarray(anim.contact[sl, row], bool)
        x = np.concatenate([[False], c, [False]]).astype(np.int8)
        d = np.diff(x)
        start, end = np.flatnonzero(d == 1), np.flatnonzero(d == -1)
        bars = [(tt[a], tt[b - 1] - tt[a] + dt) for a, b in zip(start, end, strict=True)]
        y = rows - 1 - row
        ax.broken_barh(bars, (y - 0.35, 0.7), facecolors="#2b2b2b")
        ax.broken_barh(
            [(tt[0], tt[-1] - tt[0] + dt)], (y - 0.35, 0.7), facecolors="#ececec", zorder=0
        )
    if changes:
        names = anim.frame_gait[sl]
        edges = np.flatnonzero(names[1:] != names[:-1]) + 1
        for a, b in zip(np.r_[0, edges], np.r_[edges, len(names)], strict=True):
            ax.axvspan(tt[a], tt[b - 1] + dt, ymin=0.96, ymax=1.0, lw=0,
                       color=GAIT_COLORS.get(str(names[a]), "#888888"))  # fmt: skip
            ax.text(0.5 * (tt[a] + tt[b - 1]), rows - 0.45, str(names[a]), ha="center",
                    va="bottom", fontsize=8)  # fmt: skip
    ax.set_yticks(range(rows), list(reversed(LEGS)))
    ax.set_xlim(tt[0], tt[-1] + dt)
    ax.set_ylim(-0.6, rows - 0.1 + (0.35 if changes else 0.0))
    ax.set_xlabel("time (s)")
    if changes:
        ax.set_title(
            f"Footfall diagram ({anim.gait}): {' -> '.join(dict.fromkeys(anim.frame_gait[sl]))}"
            f"; duty factor {anim.frame_duty[sl][0]:.2f} -> {anim.frame_duty[sl][-1]:.2f}"
            " (stance dark)"
        )
    else:
        off = " ".join(f"{leg} {o:.2f}" for leg, o in zip(LEGS, anim.phase_offsets, strict=True))
        ax.set_title(
            f"Footfall diagram ({anim.gait}): duty factor {anim.duty_factor:.2f}; "
            f"phase offsets {off} (stance dark)"
        )
    return ax


def plot_speed(anim: Animation, ax: Axes | None = None) -> Axes:
    """Speed along ``s``, coloured by the gait each stride's footfalls name, with the
    speeds of ``auto``'s Froude thresholds (up solid, down dashed) for this dog."""
    from quadwalk.gait.select import AUTO_GAITS, AUTO_THRESHOLDS
    from quadwalk.strides import strides
    from quadwalk.walkspec import HIP_HEIGHT

    if ax is None:
        _, ax = new_figure((11.0, 4.2))
    st = strides(anim.contact, anim.time, anim.speed)
    ax.plot(anim.s, anim.speed, color="#222222", lw=1.2, label="body speed", zorder=3)
    for name in dict.fromkeys(st.gait):
        k = st.gait == name
        for a, b in zip(st.start[k], st.end[k], strict=True):
            ax.axvspan(anim.s[a], anim.s[b], color=GAIT_COLORS.get(str(name), "#888"),
                       alpha=0.35, lw=0)  # fmt: skip
        ax.plot([], [], lw=8, alpha=0.35, color=GAIT_COLORS.get(str(name), "#888"),
                label=str(name))  # fmt: skip
    h = HIP_HEIGHT * anim.skeleton.size
    for k, (up, down) in enumerate(AUTO_THRESHOLDS):
        for fr, ls in ((up, "-"), (down, "--")):
            v = float(np.sqrt(fr * G * h))
            ax.axhline(v, color="#777777", lw=0.7, ls=ls, zorder=1)
        ax.text(anim.s[0], float(np.sqrt(up * G * h)), f" {AUTO_GAITS[k]}->{AUTO_GAITS[k + 1]}"
                f" Fr {up:g}", fontsize=7, va="bottom", color="#555555")  # fmt: skip
    ax.set_xlabel("s (m along the path)")
    ax.set_ylabel("speed (m/s)")
    ax.set_xlim(anim.s[0], anim.s[-1])
    ax.set_ylim(0, max(1.0, float(anim.speed.max()) * 1.15))
    ax.set_title(f"Speed and gait along the path ({anim.gait}): stride by stride, from the "
                 "footfalls")  # fmt: skip
    ax.legend(ncols=6, fontsize=8, loc="upper right")
    ax.grid(True, color="#eeeeee", lw=0.6, zorder=0)
    return ax


def plot_lean(anim: Animation, axes: tuple[Axes, Axes] | None = None) -> tuple[Axes, Axes]:
    """Lean angle and curvature along ``s``, with eq. 5, atan(V² κ / g), overlaid."""
    from quadwalk.body.torso import steady_lean  # imports scipy.signal: only when drawn

    if axes is None:
        fig, _ = new_figure((11.0, 6.0))
        fig.clear()
        top, bottom = fig.subplots(2, 1, sharex=True, height_ratios=[2, 1])
    else:
        top, bottom = axes
    s = anim.s
    eq5 = steady_lean(anim.speed, anim.curvature)
    top.plot(s, np.degrees(eq5), color="#b3261e", lw=1.2, ls="--", label="eq. 5: atan(V²κ/g)")
    top.plot(s, np.degrees(anim.lean), color=PATH_COLOR, lw=1.8, label="torso lean")
    top.axhline(0, color="#999999", lw=0.6)
    top.set_ylabel("lean (deg, + left)")
    top.legend(loc="upper right", fontsize=8)
    top.set_title("Torso lean into the turns along the path")
    bottom.plot(s, anim.curvature, color="#1b6e20", lw=1.2)
    bottom.axhline(0, color="#999999", lw=0.6)
    bottom.set_ylabel("curvature (1/m)")
    bottom.set_xlabel("s (m)")
    # Segment labels at the middle of each visit.
    seg = anim.segment
    change = np.flatnonzero(np.diff(seg) != 0) + 1
    starts = np.concatenate([[0], change])
    ends = np.concatenate([change, [len(seg)]])
    for a, b in zip(starts, ends, strict=True):
        label = anim.segment_labels[seg[a]]
        if label.startswith("A"):
            for ax in (top, bottom):
                ax.axvspan(s[a], s[b - 1], color="#f3e6e4", lw=0, zorder=0)
        bottom.text(
            (s[a] + s[b - 1]) / 2,
            1.02,
            label,
            transform=bottom.get_xaxis_transform(),
            ha="center",
            va="bottom",
            fontsize=7,
            color="#555b66",
        )
    for ax in (top, bottom):
        ax.grid(True, color="#eeeeee", lw=0.6)
    return top, bottom


def stride_lengths(anim: Animation) -> dict[str, tuple[NDArray[np.float64], NDArray[np.intp]]]:
    """Stride length of every leg: distance between successive footholds (m)
    and the segment index (at the later foothold's mid-stance) it belongs to."""
    out = {}
    for leg, (pos, mid) in zip(LEGS, footholds(anim), strict=True):
        d = np.linalg.norm(np.diff(pos[:, :2], axis=0), axis=1)
        out[leg] = (d, anim.segment[mid[1:]].astype(np.intp))
    return out


def segment_stride_means(anim: Animation) -> NDArray[np.float64]:
    """Mean stride length of every leg on every path segment, shape (4, M), metres.

    A stride (from one foothold's mid-stance to the next) counts on each segment
    the body travels along meanwhile, weighted by the distance travelled there:
    a segment shorter than a stride (Fig. 2's A3 is 0.29 m) still gets every
    leg's strides across it. NaN where a leg has no stride over a segment.
    """
    M = len(anim.segment_labels)
    ds = np.abs(np.diff(anim.s, prepend=anim.s[:1]))
    out = np.full((len(LEGS), M), np.nan)
    for i, (pos, mid) in enumerate(footholds(anim)):
        if len(mid) < 2:
            continue
        d = np.linalg.norm(np.diff(pos[:, :2], axis=0), axis=1)
        # Frame f (mid[k] < f <= mid[k+1]) moves the body during stride k.
        f = np.arange(mid[0] + 1, mid[-1] + 1)
        k = np.searchsorted(mid, f, side="left") - 1
        W = np.bincount(k * M + anim.segment[f], weights=ds[f], minlength=len(d) * M)
        W = W.reshape(len(d), M)
        total = W.sum(axis=0)
        out[i] = np.divide(d @ W, total, out=np.full(M, np.nan), where=total > 0)
    return out


def plot_stride(anim: Animation, ax: Axes | None = None) -> Axes:
    """Mean stride length per leg on each path segment (grouped bars), by
    :func:`segment_stride_means`."""
    if ax is None:
        _, ax = new_figure((12.0, 4.8))
    labels = anim.segment_labels
    M = len(labels)
    means = segment_stride_means(anim)
    x = np.arange(M)
    width = 0.2
    lo, hi = np.inf, -np.inf
    for i, leg in enumerate(LEGS):
        mean = means[i]
        ax.bar(x + (i - 1.5) * width, mean, width, color=LEG_COLORS[leg], label=leg)
        if np.isfinite(mean).any():
            lo, hi = min(lo, np.nanmin(mean)), max(hi, np.nanmax(mean))
    if np.isfinite(lo) and hi > lo:
        pad = 0.25 * (hi - lo)
        ax.set_ylim(max(0.0, lo - 2 * pad), hi + pad)
    ax.set_xticks(x, labels)
    ax.set_xlabel("path segment (arcs A, lines L)")
    ax.set_ylabel("mean stride length (m)")
    ax.set_title("Stride length per leg on each segment: inner legs step short on arcs")
    ax.legend(ncols=4, fontsize=8, loc="lower right")
    ax.grid(True, axis="y", color="#eeeeee", lw=0.6)
    return ax


def plot_animation(anim: Animation, kind: str, out: str | FilePath) -> None:
    """Draw one of :data:`PLOT_KINDS` for ``anim`` and save it atomically."""
    if kind not in PLOT_KINDS:
        raise InputError(f"unknown plot kind {kind!r} (use {', '.join(PLOT_KINDS)})", field="kind")
    out = FilePath(out)
    if out.suffix.lower() not in FIGURE_FORMATS:
        raise InputError(
            f"{out}: unknown figure format {out.suffix!r} (use {', '.join(FIGURE_FORMATS)})"
        )
    if kind == "stick":
        from quadwalk.render.stick import plot_stick_figures, stick_frames

        save_figure(plot_stick_figures(anim, stick_frames(anim)), out)
        return
    if kind == "path":
        ax = plot_path_with_footprints(anim)
    elif kind == "footprints":
        ax = plot_footprints(anim)
    elif kind == "gait":
        ax = plot_gait(anim)
    elif kind == "speed":
        ax = plot_speed(anim)
    elif kind == "lean":
        ax = plot_lean(anim)[0]
    else:
        ax = plot_stride(anim)
    save_figure(ax.figure, out)
