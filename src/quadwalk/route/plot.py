"""Figure of a generated route over its obstacles and waypoints."""

from __future__ import annotations

from pathlib import Path as FilePath
from typing import TYPE_CHECKING

import numpy as np

from quadwalk.path.graph import build_path
from quadwalk.route.obstacles import Obstacles
from quadwalk.route.plan import RoutePlan

if TYPE_CHECKING:
    from matplotlib.axes import Axes

OBSTACLE_COLOR = "#8a8f99"
INFLATED_COLOR = "#d0783a"
WAYPOINT_COLOR = "#b3261e"


def plot_route(plan: RoutePlan, obstacles: Obstacles | None = None, ax: Axes | None = None) -> Axes:
    """Draw a route: the path graph (Fig. 3 style), obstacles filled grey with
    their inflated clearance circles dashed, and waypoints as red crosses."""
    from quadwalk.render.plots import new_figure, plot_path_graph

    if ax is None:
        _, ax = new_figure()
    path = build_path(plan.graph)
    theta = np.linspace(0.0, 2 * np.pi, 181)
    ring = np.stack([np.cos(theta), np.sin(theta)], axis=-1)
    if obstacles is not None:
        for c, r in zip(obstacles.centers, obstacles.radii, strict=True):
            xy = c + r * ring
            ax.fill(xy[:, 0], xy[:, 1], color=OBSTACLE_COLOR, alpha=0.55, lw=0, zorder=0.5)
        for P in obstacles.polygons:
            ax.fill(P[:, 0], P[:, 1], color=OBSTACLE_COLOR, alpha=0.55, lw=0, zorder=0.5)
    centers, radii = plan.inflated
    on_polygon = np.zeros(len(radii), bool)
    for P in plan.polygons:
        outline = inflated_outline(P, plan.polygon_margin)
        ax.plot(outline[:, 0], outline[:, 1], color=INFLATED_COLOR, lw=0.6, ls=":", zorder=0.6)
        # Vertex circles are drawn by the outline.
        on_polygon |= (np.abs(centers[:, None] - P[None]).max(axis=-1) == 0).any(axis=1)
    for c, r in zip(centers[~on_polygon], radii[~on_polygon], strict=True):
        xy = c + r * ring
        ax.plot(xy[:, 0], xy[:, 1], color=INFLATED_COLOR, lw=0.6, ls=":", zorder=0.6)
    plot_path_graph(plan.graph, path, ax)
    if plan.mode == "corners":
        line = np.vstack([path.start[0], plan.via, path.end[-1]])
        ax.plot(*line.T, color=WAYPOINT_COLOR, lw=0.8, ls="--", alpha=0.6, zorder=2.5)
    if len(plan.via):
        ax.plot(*plan.via.T, "x", color=WAYPOINT_COLOR, ms=9, mew=2.2, zorder=6, label="waypoints")
        for i, v in enumerate(plan.via, 1):
            ax.annotate(
                f"W{i}",
                v,
                xytext=(6, 6),
                textcoords="offset points",
                color=WAYPOINT_COLOR,
                fontsize=9,
                zorder=6,
            )
    ax.set_title(f"Route ({plan.mode}): {plan.detail}\nlength {plan.length:.3f} m", fontsize=10)
    ax.relim()
    ax.autoscale_view()
    return ax


def inflated_outline(P: np.ndarray, margin: float, step: float = 0.1) -> np.ndarray:
    """The outer side of a polygon inflated by ``margin``: each edge moved out
    by ``margin`` and each convex corner rounded (reflex corners and pockets
    narrower than the margin are drawn as they come, overlapping).

    Parameters
    ----------
    P : array, shape (k, 2)
        Vertices, metres.
    margin : float
        Metres.
    step : float
        Radians between points on the corner arcs.

    Returns
    -------
    outline : array, shape (n, 2)
        A closed polyline, metres.
    """
    P = np.asarray(P, float)
    P = P[np.any(P != np.roll(P, -1, axis=0), axis=1)]
    area = 0.5 * float(
        np.dot(P[:, 0], np.roll(P[:, 1], -1)) - np.dot(P[:, 1], np.roll(P[:, 0], -1))
    )
    e = np.roll(P, -1, axis=0) - P
    u = e / np.linalg.norm(e, axis=1, keepdims=True)
    out = np.sign(area) * np.c_[u[:, 1], -u[:, 0]]  # outward normals
    pts = []
    for i in range(len(P)):
        a0 = np.arctan2(*out[i - 1][::-1])
        sweep = np.arctan2(np.cross(out[i - 1], out[i]), np.dot(out[i - 1], out[i]))
        n = max(2, int(abs(sweep) / step) + 2) if sweep * np.sign(area) > 0 else 2
        t = a0 + np.linspace(0.0, sweep, n)
        pts.append(P[i] + margin * np.c_[np.cos(t), np.sin(t)])
    xy = np.concatenate(pts)
    return np.vstack([xy, xy[:1]])


def save_route_plot(plan: RoutePlan, out: str | FilePath, obstacles: Obstacles | None) -> None:
    """Draw :func:`plot_route` into a new figure and save it atomically."""
    from quadwalk.render.plots import new_figure, save_figure

    fig, ax = new_figure()
    plot_route(plan, obstacles, ax)
    save_figure(fig, out)
