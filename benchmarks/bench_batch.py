"""Data set throughput: items/s of `quadwalk batch` with 1 and 2 local workers and with
Ray at 2 workers, side by side in one run, on the same spec.

Run: ``python benchmarks/bench_batch.py [--count 24] [--rounds 2]``. Each round makes
the set three times in fresh directories, in turn (1 worker, 2 workers, Ray), so a
change of load on a shared machine hits all three alike; the figures are medians
over rounds. Wall times are end to end as a user sees them (spawning and importing in
the workers included); Ray's cluster is started once, before the rounds, as a cluster
would be (its start-up is printed apart). The three sets are checked byte-identical.
Target: the 2-worker/1-worker ratio approaches the number of cores. On a shared
machine it cannot pass what the scheduler gives two busy processes over one, which the
benchmark measures (a pure-Python spin, at the start and at the end) and prints beside it.
"""

from __future__ import annotations

import argparse
import os
import statistics
import tempfile
import time
from pathlib import Path as FilePath

from quadwalk.batch.run import ray_runtime_env, run_batch
from quadwalk.batch.spec import parse_spec


def _spin(seconds: float, q) -> None:
    t0, n = time.perf_counter(), 0
    while time.perf_counter() - t0 < seconds:
        n += 1
    q.put(n)


def attainable(workers: int = 2, seconds: float = 2.0) -> float:
    """How much more CPU ``workers`` busy processes get here than one, now: on an idle
    machine the number of cores, on a shared one (fair-share scheduling per session,
    as Linux's autogroup does) as little as 1. The ceiling of the batch's ratio."""
    import multiprocessing as mp

    def run(k: int) -> int:
        q = mp.Queue()
        ps = [mp.Process(target=_spin, args=(seconds, q)) for _ in range(k)]
        for p in ps:
            p.start()
        for p in ps:
            p.join()
        return sum(q.get() for _ in range(k))

    return run(workers) / run(1)


def tree(d: FilePath) -> dict[str, bytes]:
    return {p.relative_to(d).as_posix(): p.read_bytes() for p in sorted(d.rglob("*.npz"))}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--count", type=int, default=24, help="items (default 24)")
    ap.add_argument("--rounds", type=int, default=2, help="rounds (default 2)")
    ap.add_argument("--no-ray", action="store_true", help="local engines only")
    args = ap.parse_args()
    spec = parse_spec({"count": args.count, "seed": 1, "shard_size": 2, "fps": [30], "laps": 1})
    runs: dict[str, list[float]] = {"local, 1 worker": [], "local, 2 workers": []}
    ray = None
    if not args.no_ray:
        import ray

        t0 = time.perf_counter()
        ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False,
                 logging_level="WARNING", runtime_env=ray_runtime_env())  # fmt: skip
        print(f"Ray local cluster (2 CPUs) started in {time.perf_counter() - t0:.1f} s")
        runs["ray, 2 workers"] = []
    load = os.getloadavg()[0]
    ceiling = attainable()
    print(f"{args.count} items, shards of 2, {os.cpu_count()} cores, load average {load:.1f}")
    try:
        with tempfile.TemporaryDirectory() as tmp:
            for r in range(args.rounds):
                sets = {}
                for label in runs:
                    out = FilePath(tmp) / f"{r}-{label.replace(' ', '').replace(',', '-')}"
                    engine = "ray" if label.startswith("ray") else "local"
                    workers = 1 if "1 worker" in label else 2
                    t0 = time.perf_counter()
                    run_batch(spec, out, workers=workers, engine=engine, progress=False)
                    runs[label].append(time.perf_counter() - t0)
                    sets[label] = tree(out)
                first = next(iter(sets.values()))
                assert all(s == first for s in sets.values()), "the sets differ"
    finally:
        if ray is not None:
            ray.shutdown()
    med = {k: statistics.median(v) for k, v in runs.items()}
    print(f"{'engine':18} {'wall s':>8} {'items/s':>8}   (rounds: wall s)")
    for k, t in med.items():
        each = ", ".join(f"{x:.1f}" for x in runs[k])
        print(f"{k:18} {t:8.2f} {args.count / t:8.2f}   ({each})")
    one, two = med["local, 1 worker"], med["local, 2 workers"]
    ideal = min(2, os.cpu_count() or 1)
    print(f"scaling 2 workers / 1 worker: {one / two:.2f}x (ideal {ideal}; 2 busy processes "
          f"got {ceiling:.2f}x the CPU of one here at the start)")  # fmt: skip
    if "ray, 2 workers" in med:
        t = med["ray, 2 workers"]
        print(f"Ray overhead at 2 workers: {t / two - 1:+.1%} wall time against local")
    print("item files byte-identical across all engines and worker counts: yes")
    print(f"load average {load:.1f} at the start, {os.getloadavg()[0]:.1f} at the end; 2 busy "
          f"processes got {attainable():.2f}x the CPU of one at the end")  # fmt: skip


if __name__ == "__main__":
    main()
