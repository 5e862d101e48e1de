"""Path evaluation speed: position + heading + curvature at 1,000,000 arc lengths.

Run: ``python benchmarks/bench_path.py``. Target: under 50 ms on a 2-core machine.
"""

from __future__ import annotations

import numpy as np

from quadwalk.cli import example_file
from quadwalk.path import build_path, load_path_graph
from timing import best_of


def main() -> None:
    path = build_path(load_path_graph(example_file("fig2")))
    rng = np.random.default_rng(0)
    n = 1_000_000
    s_sorted = np.linspace(0.0, path.total_length, n)
    s_random = rng.uniform(0.0, 3 * path.total_length, n)
    path.evaluate(s_sorted[:10])  # warm the cached per-segment arrays
    t_sorted = best_of(lambda: path.evaluate(s_sorted), repeat=7)
    t_random = best_of(lambda: path.evaluate(s_random), repeat=7)
    pts = rng.uniform(-12, 12, (10_000, 2))
    t_near = best_of(lambda: path.nearest(pts), repeat=3)
    print(f"fig2 path: {len(path)} segments, {path.total_length:.2f} m")
    print(f"evaluate 1M s (sorted, one lap):    {t_sorted * 1e3:7.1f} ms  (target < 50 ms)")
    print(f"evaluate 1M s (random, three laps): {t_random * 1e3:7.1f} ms")
    print(f"nearest s for 10k points:           {t_near * 1e3:7.1f} ms")


if __name__ == "__main__":
    main()
