"""quadwalk: walk a procedural 3D dog along a path graph.

The package is laid out along the data flow. ``path`` turns a path graph —
numbered circles joined by common internal or external tangents (Mizuno,
Tabuchi & Muraoka) — into an arc-length parameterised sequence of lines and
arcs; ``route`` generates path graphs automatically; ``gait`` and ``body``
decide where the feet go and how the joints turn; ``animate`` combines them
into an :class:`Animation`; ``metrics``, ``export``, ``render`` and ``edit``
read animations; ``cli`` is the thin command line over all of it.

The most used names are here::

    graph = quadwalk.load_path_graph("examples/fig2.json")
    anim = quadwalk.walk(graph, speed=1.0, gait="walk", laps=2)
    print(quadwalk.check(anim).table())
    quadwalk.save_animation(anim, "walk.npz")
"""

from typing import Any

from quadwalk.errors import InputError, QuadwalkError
from quadwalk.path import Circle, Path, PathGraph, build_path, load_path_graph

__version__ = "0.1.0"

# Motion, metrics and exports load on first use: `import quadwalk` for the
# geometry alone stays light.
_LAZY = {
    "walk": "quadwalk.animate",
    "walk_many": "quadwalk.animate",
    "ReachError": "quadwalk.animate",
    "Animation": "quadwalk.animation",
    "load_animation": "quadwalk.animation",
    "save_animation": "quadwalk.animation",
    "check": "quadwalk.metrics",
    "export_gltf": "quadwalk.export.gltf",
    "export_bvh": "quadwalk.export.bvh",
}

__all__ = [
    "Animation",
    "Circle",
    "InputError",
    "Path",
    "PathGraph",
    "QuadwalkError",
    "ReachError",
    "build_path",
    "check",
    "export_bvh",
    "export_gltf",
    "load_animation",
    "load_path_graph",
    "save_animation",
    "walk",
    "walk_many",
]


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        import importlib

        return getattr(importlib.import_module(_LAZY[name]), name)
    raise AttributeError(f"module 'quadwalk' has no attribute {name!r}")
