"""quadwalk: walk a procedural 3D dog along a path graph.

The package is laid out along the data flow. ``path`` turns a path graph —
numbered circles joined by common internal or external tangents (Mizuno,
Tabuchi & Muraoka) — into an arc-length parameterised sequence of lines and
arcs; ``render`` draws what the other stages produce; ``cli`` is the thin
command line over all of it.
"""

from quadwalk.errors import InputError, QuadwalkError
from quadwalk.path import Circle, Path, PathGraph, build_path, load_path_graph

__all__ = [
    "Circle",
    "InputError",
    "Path",
    "PathGraph",
    "QuadwalkError",
    "build_path",
    "load_path_graph",
]
__version__ = "0.1.0"
