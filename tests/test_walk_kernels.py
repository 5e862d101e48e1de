"""The compiled kernels (quadwalk.kernels) give the walk the numpy code gave it.

Joint positions and foot positions agree with the numpy code the kernels
replaced (posing.pose_numpy, which short walks still run, and the foot
schedule kept in tests/pose_reference.py) to 1e-9 m and the stored float32
rotations to one float32 rounding, on every gait and on dogs of several
sizes; the path queries agree with numpy to the bit; walks long enough to
load the kernels give the numbers short ones give.
"""

from __future__ import annotations

import subprocess
import sys
import textwrap
import threading

import numpy as np
import pytest

import quadwalk.animate as animate
import quadwalk.kernels  # noqa: F401  (loaded: large path queries take the compiled loops)
from pose_reference import reference_foot_schedule
from quadwalk import compiled
from quadwalk.animate.posing import pose_compiled, pose_numpy
from quadwalk.budget import UNLIMITED
from quadwalk.compiled import COMPILE_FROM
from quadwalk.path import build_path
from quadwalk.walkspec import walk_spec
from walk_tools import example, stadium

F32 = float(np.finfo(np.float32).eps)  # one float32 rounding of a number below 1

CASES = {
    "walk, size 2": ("fig2", "walk", 0.8, 2.0, 1.0),
    "trot, size 0.7": ("fig2", "trot", 1.5, 0.7, 1.0),
    "canter": ("stadium", "canter", 3.0, 1.0, 1.0),
    "gallop, size 1.3": ("stadium", "gallop", 4.5, 1.3, 1.0),
    "auto, fig2": ("fig2", "auto", 1.0, 1.0, 2.0),
    "auto, a speed profile, standing start and stop": (
        "open",
        "auto",
        [(0.0, 0.6), (8.0, 2.6), (16.0, 1.0)],
        1.0,
        1.0,
    ),
    "trot, size 0.5, standing start and stop": ("open", "trot", 1.0, 0.5, 1.0),
}


def plan_of(name: str) -> tuple[animate.Plan, object]:
    where, gait, speed, size, laps = CASES[name]
    graph = stadium(8.0, 30.0) if where == "stadium" else example(where)
    path = build_path(graph)
    spec = walk_spec(
        path,
        speed=speed,
        gait=gait,
        fps=60.0,
        laps=laps,
        size=size,
        start_stop=None,
        budget=UNLIMITED,
        refuse_too_fast=False,
    )
    return animate.plan_walk(path, spec, graph), path


@pytest.mark.parametrize("name", list(CASES))
def test_the_posing_kernel_agrees_with_the_numpy_pose(name: str) -> None:
    plan, _ = plan_of(name)
    Q, ratio = pose_compiled(plan)
    Q_ref, ratio_ref = pose_numpy(plan)
    assert Q.dtype == np.float32 and Q.shape == Q_ref.shape
    assert np.abs(Q.astype(float) - Q_ref).max() <= F32
    assert np.abs(ratio - ratio_ref).max() <= 1e-12
    new = animate.animation(plan, Q, {})
    ref = animate.animation(plan, Q_ref, {})
    assert np.abs(new.joint_position - ref.joint_position).max() <= 1e-9
    # And the pose is a real one: the paws reach the planned feet.
    paws = new.joint_position[:, plan.skeleton.paw_indices]
    reach = np.linalg.norm(paws - plan.feet.position, axis=-1)
    assert np.median(reach) < 1e-3 * plan.skeleton.size


@pytest.mark.parametrize("name", list(CASES))
def test_the_feet_kernel_agrees_with_the_numpy_schedule(name: str) -> None:
    plan, path = plan_of(name)
    size = plan.skeleton.size
    ref = reference_foot_schedule(
        path,
        plan.timeline,
        None,
        animate.FOOTPRINT_X * size,
        animate.FOOTPRINT_Y * size,
        animate.CLEARANCE * size,
    )
    feet = plan.feet
    assert np.abs(feet.position - ref.position).max() <= 1e-9
    np.testing.assert_array_equal(feet.contact, ref.contact)
    np.testing.assert_array_equal(feet.swing, ref.swing)
    np.testing.assert_array_equal(feet.leg_phase, ref.leg_phase)
    for a, b in zip(feet.footholds, ref.footholds, strict=True):
        np.testing.assert_array_equal(a, b)
    assert feet.contact.mean() > 0.2 and (feet.position[..., 2] > 0).any()


@pytest.mark.parametrize("where", ["fig2", "open"])
def test_compiled_path_queries_are_numpys_to_the_bit(where: str) -> None:
    path = build_path(example(where))
    L = path.total_length
    rng = np.random.default_rng(3)
    # Runs along the path (as the walk asks) and scattered samples, past both ends.
    s = np.concatenate(
        [np.linspace(-2.0, 3 * L + 2.0, 20_000), rng.uniform(-L, 3 * L, 10_000), path.s1]
    )
    s = np.stack([s, s[::-1] + 0.3], axis=-1)  # a 2-d query, as the spine's
    big = path.evaluate(s, extend=True)  # compiled: above the size threshold
    # The numpy code answers queries in small pieces.
    pieces = [path.evaluate(c, extend=True) for c in np.array_split(s, 200)]
    for field in ("position", "heading", "curvature", "segment"):
        small = np.concatenate([getattr(p, field) for p in pieces])
        np.testing.assert_array_equal(getattr(big, field), small, err_msg=field)
    np.testing.assert_array_equal(path.heading_at(s), big.heading)
    np.testing.assert_array_equal(path.curvature_at(s, extend=True), big.curvature)
    seg, t, _lap = path.locate(s)
    assert (t >= 0).all() and (t <= path.length[seg] + 1e-12).all()


def test_long_walks_take_the_kernels_and_give_the_numpy_numbers(monkeypatch) -> None:
    plan, _ = plan_of("auto, fig2")
    assert len(plan.heading) < COMPILE_FROM  # this one is posed by numpy ...
    monkeypatch.setattr(compiled, "COMPILE_FROM", 1)  # ... unless the bar is lowered
    (Q,), (ratio,) = animate.pose([plan])
    Q_ref, ratio_ref = pose_numpy(plan)
    assert np.abs(Q.astype(float) - Q_ref).max() <= F32
    assert np.abs(ratio - ratio_ref).max() <= 1e-12
    monkeypatch.setattr(compiled, "COMPILE_FROM", 10**9)
    (Q2,), _ = animate.pose([plan])
    np.testing.assert_array_equal(Q2, Q_ref)


def test_a_short_walk_does_not_import_numba() -> None:
    # A new process pays a few tenths of a second for numba: not for a one-lap walk.
    code = textwrap.dedent(
        """
        import sys
        from quadwalk.animate import walk
        from quadwalk.cli import example_file
        from quadwalk.path import load_path_graph

        a = walk(load_path_graph(example_file("fig2")))
        assert a.n_frames > 1000, a.n_frames
        assert "numba" not in sys.modules and "quadwalk.kernels" not in sys.modules
        """
    )
    run = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=600)
    assert run.returncode == 0, run.stderr


def test_walk_poses_on_the_calling_thread_only(monkeypatch) -> None:
    # The one-core figure is one thread's: walk() starts none.
    def refuse(self) -> None:
        raise AssertionError(f"walk() started a thread: {self!r}")

    monkeypatch.setattr(compiled, "COMPILE_FROM", 1)  # with the kernels
    animate.walk(example("fig2"), laps=0.05)  # they are loaded (or compiled) first
    monkeypatch.setattr(threading.Thread, "start", refuse)
    anim = animate.walk(example("fig2"), laps=0.2)
    assert anim.n_frames > 10


def test_an_uncachable_kernel_is_compiled_in_memory_with_a_warning(tmp_path) -> None:
    # Where numba finds no cache directory it refuses cache=True; the kernels then
    # compile for this process only, and the walk is the same.
    code = textwrap.dedent(
        """
        import sys
        import warnings

        import numba
        import numpy as np

        real = numba.njit

        def njit(*args, **kw):
            if kw.get("cache"):
                raise RuntimeError("cannot cache function 'f': no locator available")
            return real(*args, **kw)

        numba.njit = njit
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            import quadwalk.kernels  # noqa: F401
        assert any("cannot cache" in str(w.message) for w in caught), caught
        from quadwalk import compiled
        from quadwalk.animate import walk
        from quadwalk.cli import example_file
        from quadwalk.path import load_path_graph

        compiled.COMPILE_FROM = 1  # this short walk by the kernels
        a = walk(load_path_graph(example_file("fig2")), laps=0.1)
        np.save(sys.argv[1], a.joint_position)
        """
    )
    out = tmp_path / "joint_position.npy"
    run = subprocess.run(
        [sys.executable, "-c", code, str(out)], capture_output=True, text=True, timeout=600
    )
    assert run.returncode == 0, run.stderr
    here = animate.walk(example("fig2"), laps=0.1).joint_position
    np.testing.assert_array_equal(np.load(out), here)
