"""Per-core motion speed: one dog for ten minutes at 60 fps, on one thread.

Run: ``python benchmarks/bench_percore.py [--pupper DIR] [--repeat N]``.
Target (issue 14): more than 500,000 dog-frames/s on one core, about 100x
the Stanford Pupper controller measured in the same run.

Prints, with every numeric library held to one thread (set before numpy is
imported): the first walk of the process (numba's compile, or its load from
the on-disk cache) apart from the warm figure; the warm figure for one dog,
10 minutes at 60 fps, ``gait="auto"``, around ``examples/fig2.json``, split
into planning and posing; the 100-dog :func:`~quadwalk.animate.walk_many`
figure; and, given ``--pupper DIR`` (a checkout of
stanfordroboticsclub/StanfordQuadruped; its controller needs the
``transforms3d`` package), Pupper's controller ticks per second (gait, foot
targets and IK of its four legs, the ``Controller.run`` of its trot) and the
ratio. The process is pinned to one processor (``--cpu``). The "before"
figure of a change is this script run against the older code
(``PYTHONPATH=<old checkout>/src``): it uses the public API only.
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "NUMBA_NUM_THREADS"):
    os.environ[_var] = "1"  # one core: no library may start its own thread pool

import argparse  # noqa: E402
import statistics  # noqa: E402
import sys  # noqa: E402
import threading  # noqa: E402
import time  # noqa: E402
from pathlib import Path as FilePath  # noqa: E402

import numpy as np  # noqa: E402

import quadwalk.animate as animate  # noqa: E402
from quadwalk.cli import example_file  # noqa: E402
from quadwalk.path import build_path, load_path_graph  # noqa: E402
from quadwalk.walkspec import walk_spec  # noqa: E402

MINUTES = 10.0
FPS = 60.0


def timed(fn, repeat: int) -> tuple[float, float, object]:
    """Best and median wall seconds of ``repeat`` calls of ``fn``, and its last result."""
    times, out = [], None
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
    return min(times), statistics.median(times), out


def one_dog(repeat: int) -> float:
    graph = load_path_graph(example_file("fig2"))
    path = build_path(graph)
    laps = MINUTES * 60.0 / path.total_length  # ten minutes at 1 m/s

    def run():
        return animate.walk(graph, speed=1.0, laps=laps)

    threads = threading.active_count()
    t0 = time.perf_counter()
    anim = run()
    first = time.perf_counter() - t0
    spawned = threading.active_count() - threads
    best, med, anim = timed(run, repeat)
    F = anim.n_frames
    print(
        f"1 dog, {MINUTES:g} min at {FPS:g} fps ({F} frames, gait {'+'.join(anim.gait_names)}): "
        f"{F / best:,.0f} dog-frames/s (best of {repeat}; median {F / med:,.0f}); "
        f"first call of the process {first:.3f} s"
        + (f"; {spawned} threads left running" if spawned else "")
    )
    # Where the time goes: planning (timeline, feet, path samples) and posing.
    spec = walk_spec(
        path, speed=1.0, gait="auto", fps=FPS, laps=laps, size=1.0, start_stop=None, budget=None
    )
    t_plan, _, plan = timed(lambda: animate.plan_walk(path, spec, graph), repeat)
    pose = getattr(animate, "pose", None) or animate._pose  # older code: _pose
    t_pose, _, _ = timed(lambda: pose([plan]), repeat)
    print(
        f"  planning {t_plan * 1e3:.1f} ms ({t_plan / best:.0%}), posing {t_pose * 1e3:.1f} ms "
        f"({t_pose / best:.0%}), the rest (arguments, reach check, Animation) "
        f"{max(best - t_plan - t_pose, 0.0) * 1e3:.1f} ms"
    )
    return F / best


def many_dogs(repeat: int) -> None:
    graph = load_path_graph(example_file("fig2"))
    rng = np.random.default_rng(0)
    dogs = [
        {"graph": graph, "speed": float(v), "size": float(z), "laps": 1.0}
        for v, z in zip(rng.uniform(0.7, 1.1, 100), rng.uniform(0.9, 1.2, 100), strict=True)
    ]
    best, med, out = timed(lambda: animate.walk_many(dogs), repeat)
    F = sum(a.n_frames for a in out)
    print(
        f"100 dogs at once, one lap each ({F} frames): {F / best:,.0f} dog-frames/s "
        f"(best of {repeat}; median {F / med:,.0f})"
    )


def pupper_ticks(checkout: FilePath, seconds: float = 3.0) -> float:
    """Ticks per second of Stanford Pupper's trotting controller (gait, feet, leg IK)."""
    sys.path.insert(0, str(checkout))
    try:
        from pupper.Config import Configuration
        from pupper.Kinematics import four_legs_inverse_kinematics
        from src.Command import Command
        from src.Controller import Controller
        from src.State import BehaviorState, State
    except ImportError as e:
        raise SystemExit(
            f"bench_percore: cannot import Pupper's controller from {checkout}: {e} "
            "(it needs the transforms3d package)"
        ) from None
    finally:
        sys.path.remove(str(checkout))
    config = Configuration()
    controller = Controller(config, four_legs_inverse_kinematics)
    state = State()
    state.behavior_state = BehaviorState.TROT
    state.quat_orientation = np.array([1.0, 0.0, 0.0, 0.0])  # level (w, x, y, z)
    command = Command()
    command.horizontal_velocity = np.array([0.2, 0.0])  # m/s forward
    command.yaw_rate = 0.3  # rad/s: a turn, like the dog's loop
    for _ in range(200):  # warm up
        controller.run(state, command)
    n, t0 = 0, time.perf_counter()
    while time.perf_counter() - t0 < seconds:
        for _ in range(500):
            controller.run(state, command)
        n += 500
    return n / (time.perf_counter() - t0)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--pupper", type=FilePath, help="a StanfordQuadruped checkout")
    ap.add_argument("--repeat", type=int, default=5, help="timed runs of each figure")
    ap.add_argument("--cpu", type=int, default=0, help="the one processor to run on")
    args = ap.parse_args()
    if hasattr(os, "sched_setaffinity"):
        os.sched_setaffinity(0, {args.cpu})
        print(f"pinned to processor {args.cpu}")
    # Older quadwalk posed on a thread pool of os.cpu_count() workers: one core, one worker,
    # for the "before" figure (the current code starts no thread).
    os.cpu_count = lambda: 1
    rate = one_dog(args.repeat)
    many_dogs(args.repeat)
    if args.pupper is not None:
        ticks = pupper_ticks(args.pupper)
        print(
            f"Stanford Pupper controller: {ticks:,.0f} ticks/s (foot targets + IK, 4 legs); "
            f"ratio {rate / ticks:.0f}x"
        )


if __name__ == "__main__":
    main()
