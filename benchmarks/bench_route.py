"""Route benchmarks: ``python benchmarks/bench_route.py``.

Prints the time for shortest Dubins paths of 100,000 random pose pairs (target
<= 0.06 s) and for routing among 200 obstacle circles (target < 0.5 s); best of
several runs.
"""

from __future__ import annotations

import numpy as np

from quadwalk.route import Obstacles, route_around_obstacles, shortest_dubins
from timing import best_of


def main() -> None:
    rng = np.random.default_rng(0)
    n = 100_000
    a = np.c_[rng.uniform(-10, 10, (n, 2)), rng.uniform(-np.pi, np.pi, n)]
    b = np.c_[rng.uniform(-10, 10, (n, 2)), rng.uniform(-np.pi, np.pi, n)]
    shortest_dubins(a, b, 1.0)
    t = best_of(lambda: shortest_dubins(a, b, 1.0), 7)
    print(f"dubins: {n} pose pairs in {t:.4f} s (target <= 0.06 s)")

    centers = []
    while len(centers) < 200:
        c = rng.uniform(-20, 20, 2)
        if min(np.linalg.norm(c - [-21, -21]), np.linalg.norm(c - [21, 21])) > 3:
            centers.append(c)
    obstacles = Obstacles(np.array(centers), rng.uniform(0.2, 0.8, 200))
    start, goal = [-21.0, -21.0, 0.0], [21.0, 21.0, 0.5]

    def route():
        return route_around_obstacles(start, goal, 0.5, obstacles, margin=0.2)

    r = route()
    t = best_of(route, 5)
    print(
        f"obstacles: 200 circles in {t:.4f} s (target < 0.5 s); "
        f"route {r.length:.3f} m along {len(r.graph.circles) - 2} obstacles"
    )


if __name__ == "__main__":
    main()
