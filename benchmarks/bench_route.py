"""Route benchmarks: ``python benchmarks/bench_route.py``.

Prints the time for shortest Dubins paths of 100,000 random pose pairs (target
<= 0.06 s, best of several runs), then the median time of routing across a
40 x 40 m field (R = 0.5 m, margin 0.2 m) among

* 200 obstacle circles (target < 0.5 s),
* 200 thin triangles (sides 0.5-2 m, 0.05-0.25 m high; target < 2 s),
* 100 star-shaped polygons of 5-20 vertices (target < 1 s),
* one non-convex polygon of 2000 vertices (target < 2 s),

with the work they take against the budget of :mod:`quadwalk.route.obstacles`.
Before issue 12 the polygon cases took 35.6 s, 75.9 s and 244 s (and up to
2.9 GB): every polygon was covered by up to 64 circles.
"""

from __future__ import annotations

import statistics
import time
from collections.abc import Callable

import numpy as np

from quadwalk.route import Obstacles, route_around_obstacles, scenes, shortest_dubins
from quadwalk.route import obstacles as obstacles_module
from timing import best_of

START, GOAL = list(scenes.START), list(scenes.GOAL)
circles, thin_triangles = scenes.circles, scenes.thin_triangles
star_polygons, wiggly_polygon = scenes.star_polygons, scenes.wiggly_polygon


def median_ms(fn: Callable[[], object], repeat: int = 5) -> float:
    """Median wall time of ``repeat`` calls, milliseconds (after one warm-up)."""
    fn()
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return 1e3 * statistics.median(times)


def collision_tests(obstacles: Obstacles) -> int:
    """Collision tests one routing counts against MAX_COLLISION_TESTS."""
    seen = []
    init = obstacles_module._Guard.__init__

    def spy(self, *args) -> None:
        init(self, *args)
        seen.append(self)

    obstacles_module._Guard.__init__ = spy
    try:
        route_around_obstacles(START, GOAL, 0.5, obstacles, margin=0.2)
    finally:
        obstacles_module._Guard.__init__ = init
    return seen[-1].tests


def main() -> None:
    rng = np.random.default_rng(0)
    n = 100_000
    a = np.c_[rng.uniform(-10, 10, (n, 2)), rng.uniform(-np.pi, np.pi, n)]
    b = np.c_[rng.uniform(-10, 10, (n, 2)), rng.uniform(-np.pi, np.pi, n)]
    shortest_dubins(a, b, 1.0)
    t = best_of(lambda: shortest_dubins(a, b, 1.0), 7)
    print(f"dubins: {n} pose pairs in {t:.4f} s (target <= 0.06 s)")

    budget = obstacles_module.MAX_COLLISION_TESTS
    for name, obstacles, target in (
        ("200 circles", circles(), 500),
        ("200 thin triangles", thin_triangles(), 2000),
        ("100 polygons", star_polygons(), 1000),
        ("one 2000-vertex polygon", wiggly_polygon(), 2000),
    ):
        r = route_around_obstacles(START, GOAL, 0.5, obstacles, margin=0.2)
        ms = median_ms(lambda o=obstacles: route_around_obstacles(START, GOAL, 0.5, o, margin=0.2))
        used = collision_tests(obstacles) / budget
        print(
            f"obstacles: {name}: median {ms:.0f} ms (target < {target} ms); "
            f"{len(r.radii)} route circles, {used:.0%} of the collision budget; "
            f"route {r.length:.3f} m along {len(r.graph.circles) - 2} circles"
        )


if __name__ == "__main__":
    main()
