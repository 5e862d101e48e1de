"""Path stage: circles, common tangents and the path graph; Line/Arc segments
evaluated by arc length on whole arrays; the JSON file format.

It owns the geometry of the paper's §3: a :class:`PathGraph` of numbered,
directed circles joined by internal or external tangents becomes, through
:func:`build_path`, a G1-continuous :class:`Path` of arcs ``A(2i-1)`` and lines
``L(2i)`` that answers position, heading, curvature and segment for any array
of arc lengths, and the nearest arc length for any array of points.
"""

from quadwalk.path.geometry import directed_tangents, perp
from quadwalk.path.graph import CCW, CW, Circle, PathGraph, build_path
from quadwalk.path.io import (
    load_path_graph,
    parse_path_graph,
    path_graph_from_dict,
    path_graph_to_dict,
    save_path_graph,
)
from quadwalk.path.segments import Path, PathPoints

__all__ = [
    "CCW",
    "CW",
    "Circle",
    "Path",
    "PathGraph",
    "PathPoints",
    "build_path",
    "directed_tangents",
    "load_path_graph",
    "parse_path_graph",
    "path_graph_from_dict",
    "path_graph_to_dict",
    "perp",
    "save_path_graph",
]
