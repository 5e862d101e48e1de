"""Draw docs/img/senses.png: travel senses, external and internal tangents, and
what the first sense does to circles listed counter-clockwise round a course.

Run from the repository root: ``python tools/senses_figure.py [OUT.png]``.
"""

from __future__ import annotations

import math
import sys
from pathlib import Path as FilePath

from quadwalk.path import CCW, CW, PathGraph, build_path
from quadwalk.path.graph import half_turn_arcs
from quadwalk.render.plots import new_figure, plot_path_graph, save_figure

SQUARE = [(0.0, 0.0), (6.0, 0.0), (6.0, 6.0), (0.0, 6.0)]  # listed counter-clockwise


def panels() -> list[tuple[str, PathGraph]]:
    """(title, graph) of each panel, left to right, top to bottom."""
    pair = [(0.0, 0.0), (5.0, 0.5)]
    start, end = math.radians(200.0), math.radians(-20.0)
    ext = PathGraph.from_tangents(pair, [1.2, 1.0], ["external"], first_sense=CW,
                                  start_angle=start, end_angle=end)  # fmt: skip
    intl = PathGraph.from_tangents(pair, [1.2, 1.0], ["internal"], first_sense=CW,
                                   start_angle=start, end_angle=math.radians(160.0))  # fmt: skip
    out = [
        ("external tangent: C1 cw, C2 cw (same sense)", ext),
        ("internal tangent: C1 cw, C2 ccw (senses differ)", intl),
    ]
    for sense, name in ((CW, "cw"), (CCW, "ccw")):
        g = PathGraph.from_tangents(SQUARE, [1.0] * 4, ["external"] * 4, closed=True,
                                    first_sense=sense)  # fmt: skip
        big = half_turn_arcs(build_path(g))
        loops = f"every arc {math.degrees(big[0][1]):.0f}°: loops" if big else "arcs 90°"
        out.append((f"C1..C4 listed ccw, first_sense {name!r}: {loops}", g))
    return out


def main(out: str = "docs/img/senses.png") -> None:
    fig, _ = new_figure((12.0, 8.6))
    fig.clear()
    axes = fig.subplots(2, 2, height_ratios=[0.42, 1.0]).ravel()
    for ax, (title, graph) in zip(axes, panels(), strict=True):
        plot_path_graph(graph, build_path(graph), ax)
        ax.set_title(title, fontsize=10)
    fig.suptitle(
        "Travel sense, external and internal tangents (thick: the path; faint dashed: the "
        "other tangents)",
        fontsize=11,
    )
    save_figure(fig, FilePath(out))
    print(f"wrote {out}")


if __name__ == "__main__":
    main(*sys.argv[1:])
