"""Route stage: automatic paths, all returned as ordinary path graphs.

It owns path *generation* (the paper's open problem, §5): the shortest forward
path with a minimum turning radius from one pose to another (the six Dubins
words, vectorised over many pose pairs), routes through waypoints with free
headings (dynamic programming over discretised headings, refined locally) or
with rounded polyline corners, and shortest routes around circular and polygonal
obstacles through the graph of their common tangents, within a work budget
(:class:`WorkLimitError`) and cancellable (:class:`CancelledError`). Every result is a
:class:`~quadwalk.path.PathGraph` of directed circles joined by common tangents,
so :func:`~quadwalk.path.build_path` and everything downstream work on it
unchanged.
"""

from quadwalk.errors import CancelledError, WorkLimitError
from quadwalk.route.chain import Turn, chain_to_graph
from quadwalk.route.dubins import (
    WORDS,
    DubinsPaths,
    dubins_path_graph,
    dubins_turns,
    dubins_words,
    shortest_dubins,
)
from quadwalk.route.obstacles import (
    Obstacles,
    load_obstacles,
    obstacles_from_json,
    route_around_obstacles,
    routes_between,
)
from quadwalk.route.waypoints import corner_route, waypoint_route

__all__ = [
    "WORDS",
    "CancelledError",
    "DubinsPaths",
    "Obstacles",
    "Turn",
    "WorkLimitError",
    "chain_to_graph",
    "corner_route",
    "dubins_path_graph",
    "dubins_turns",
    "dubins_words",
    "load_obstacles",
    "obstacles_from_json",
    "route_around_obstacles",
    "routes_between",
    "shortest_dubins",
    "waypoint_route",
]
