"""Issue 12, items 6-8: no argument can exhaust the machine.

Huge arguments are refused in one line within a second, naming the argument
and the budget; ``-o`` naming a directory is one line; SIGTERM during a render
leaves no temporary file, and stale temporary files of killed runs are removed
by the next write to the same target. Long walks stream their biggest array
into the .npz instead of holding it (and the world matrices) in memory.
"""

from __future__ import annotations

import json
import os
import re
import signal
import subprocess
import sys
import time
import tracemalloc
from pathlib import Path as FilePath

import numpy as np
import pytest

# The refusals below must not wait for the motion code; importing it here
# keeps its one-off import time out of the in-process timings of the commands
# (demo, export) that import it before they refuse.
import quadwalk.animate
import quadwalk.render.plots
import quadwalk.render.video  # noqa: F401
from quadwalk import animation
from quadwalk.animate import max_speed, walk, walk_many
from quadwalk.animation import load_animation, save_animation
from quadwalk.budget import Budget, BudgetError, parse_memory
from quadwalk.cli import main
from quadwalk.errors import InputError
from quadwalk.gait.patterns import GAITS, get_gait
from quadwalk.util import TEMP_TAG, atomic_path, atomic_write
from quadwalk.walkspec import FASTEST
from walk_tools import EXAMPLES, example

FIG2 = EXAMPLES / "fig2.json"
OPEN = EXAMPLES / "open.json"
QUICK = 1.0  # seconds a refusal may take


def run(capsys, *argv: object) -> tuple[int, str, str, float]:
    t0 = time.perf_counter()
    code = main([str(a) for a in argv])
    took = time.perf_counter() - t0
    out = capsys.readouterr()
    return code, out.out, out.err, took


def one_line_error(err: str) -> str:
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("quadwalk: error: "), err
    return lines[0]


@pytest.fixture(scope="module")
def small_anim(tmp_path_factory) -> FilePath:
    """A short walk's .npz (the open example at 10 fps)."""
    f = tmp_path_factory.mktemp("anim") / "a.npz"
    save_animation(walk(example("open"), fps=10.0), f)
    return f


@pytest.fixture
def big_circles(tmp_path: FilePath) -> FilePath:
    """A closed graph of two 1e5 m circles (1.2e6 m a lap): 184 s, then MemoryError."""
    f = tmp_path / "big.json"
    doc = {
        "circles": [
            {"center": [0.0, 0.0], "radius": 1e5},
            {"center": [3e5, 0.0], "radius": 1e5},
        ],
        "tangents": ["external", "external"],
        "closed": True,
    }
    f.write_text(json.dumps(doc))
    return f


HUGE = [
    (["--laps", "1e9"], ["--laps 1e+09", "frames", "the budget is 1e+06 frames / 2 GB"]),
    (["--laps", "1000"], ["--laps 1000", "3.8e+06 frames", "--max-frames"]),
    (["--fps", "1e9"], ["--fps", "1..1000"]),
    (["--fps", "0.01"], ["--fps", "1..1000"]),
    (["--speed", "1e9"], ["speed 1e+09 m/s", "too fast for a gallop", "fastest gallop is 4.2 m/s"]),
    (["--speed", "0:1,10:1e9"], ["too fast for a gallop"]),
    (["--speed", "1e-9"], ["--speed 1e-09", "frames", "QUADWALK_MAX_FRAMES"]),
    (["--size", "1e6"], ["--size", "0.05..20"]),
    (["--size", "0.001"], ["--size", "0.05..20"]),
    # Few frames, but the timeline's fine grid alone would be gigabytes.
    (["--fps", "1", "--laps", "5000"], ["--laps 5000", "GB", "2 GB"]),
    (["--laps", "100", "--max-frames", "1e5"], ["--laps 100", "1e+05 frames"]),
    (["--laps", "100", "--max-memory", "100M"], ["--laps 100", "100 MB"]),
]


@pytest.mark.parametrize(("extra", "words"), HUGE)
def test_walk_refuses_huge_arguments_in_one_line_within_a_second(
    tmp_path, capsys, extra, words
) -> None:
    out = tmp_path / "w.npz"
    code, _, err, took = run(capsys, "walk", FIG2, "-o", out, *extra)
    line = one_line_error(err)
    assert code == 2
    for w in words:
        assert w in line, line
    assert took < QUICK, f"{took:.2f} s"
    assert list(tmp_path.iterdir()) == []


def test_a_path_graph_too_long_to_walk_names_the_file(tmp_path, capsys, big_circles) -> None:
    for cmd in (["walk", big_circles, "-o", tmp_path / "w.npz"], ["render", big_circles]):
        if cmd[0] == "render":
            cmd += ["-o", tmp_path / "w.mp4"]
        code, _, err, took = run(capsys, *cmd)
        line = one_line_error(err)
        assert code == 2 and took < QUICK, (line, took)
        assert f"{big_circles} (1.23e+06 m long): the walk would be 7.4e+07 frames" in line
    assert sorted(p.name for p in tmp_path.iterdir()) == ["big.json"]


def test_render_refuses_a_huge_frame_rate_before_walking(tmp_path, capsys) -> None:
    code, _, err, took = run(capsys, "render", FIG2, "-o", tmp_path / "x.mp4", "--fps", "1e9")
    assert code == 2 and took < QUICK
    assert "--fps must be in (0, 240], got 1e+09" in one_line_error(err)


def test_the_command_refuses_within_a_second_as_a_process(tmp_path) -> None:
    # The whole process, interpreter start included: no motion code is loaded.
    t0 = time.perf_counter()
    argv = ["walk", FIG2, "-o", tmp_path / "w.npz", "--laps", "1e9"]
    p = subprocess.run(
        [sys.executable, "-m", "quadwalk.cli", *argv],
        capture_output=True,
        text=True,
        timeout=60,
    )
    took = time.perf_counter() - t0
    assert p.returncode == 2, p.stderr
    assert "--laps 1e+09: the walk would be" in one_line_error(p.stderr)
    assert took < QUICK, f"{took:.2f} s"


def test_the_budget_comes_from_the_environment(tmp_path, capsys, monkeypatch) -> None:
    out = tmp_path / "w.npz"
    monkeypatch.setenv("QUADWALK_MAX_FRAMES", "1000")
    code, _, err, _ = run(capsys, "walk", FIG2, "-o", out)
    assert code == 2 and "the budget is 1e+03 frames / 2 GB" in one_line_error(err)
    # The option beats the environment.
    code, _, err, _ = run(capsys, "walk", OPEN, "-o", out, "--max-frames", "5000")
    assert code == 0, err
    monkeypatch.setenv("QUADWALK_MAX_FRAMES", "lots")
    code, _, err, _ = run(capsys, "walk", OPEN, "-o", out)
    assert code == 2 and "QUADWALK_MAX_FRAMES must be a number" in one_line_error(err)
    monkeypatch.delenv("QUADWALK_MAX_FRAMES")
    monkeypatch.setenv("QUADWALK_MAX_MEMORY", "1M")
    code, _, err, _ = run(capsys, "walk", OPEN, "-o", out)
    assert code == 2 and "the budget is 1e+06 frames / 1 MB" in one_line_error(err)


def test_export_render_and_check_refuse_a_file_over_the_budget(tmp_path, capsys) -> None:
    anim = tmp_path / "a.npz"
    code, _, err, _ = run(capsys, "walk", OPEN, "-o", anim)
    assert code == 0, err
    frames = load_animation(anim).n_frames
    for cmd in (
        ["export", anim, "-o", tmp_path / "a.glb"],
        ["export", anim, "-o", tmp_path / "a.bvh"],
        ["render", anim, "-o", tmp_path / "a.mp4"],
        ["check", anim],
        ["plot", anim, "-o", tmp_path / "a.png"],
    ):
        code, _, err, took = run(capsys, *cmd, "--max-frames", "100")
        line = one_line_error(err)
        assert code == 2 and took < QUICK, (cmd, line, took)
        assert f"{anim}: the file holds {frames:.2g} frames" in line
        assert "the budget is 100 frames / 2 GB" in line
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.npz"]


def test_demo_walks_within_the_budget(tmp_path, capsys, monkeypatch) -> None:
    monkeypatch.setenv("QUADWALK_MAX_FRAMES", "1000")
    code, _, err, took = run(capsys, "demo", "--out", tmp_path / "demo")
    assert code == 2 and took < QUICK, took
    assert "the budget is 1e+03 frames" in one_line_error(err)
    assert list((tmp_path / "demo").iterdir()) == []


def test_the_library_refuses_the_same(monkeypatch) -> None:
    graph = example("fig2")
    for kwargs, word in [
        ({"laps": 1e9}, "laps 1e+09: the walk would be"),
        ({"speed": 1e-9}, "speed 1e-09: the walk would be"),
        ({"speed": 1e9}, "speed 1e+09 m/s on L2 is too fast for a gallop"),
        ({"fps": 1e9}, "fps must be 1..1000"),
        ({"size": 1e6}, "size must be 0.05..20"),
        ({"laps": 1e308 * 10}, "laps must be a positive number"),
    ]:
        t0 = time.perf_counter()
        with pytest.raises(InputError, match=re.escape(word)) as e:
            walk(graph, **kwargs)
        assert time.perf_counter() - t0 < QUICK
        assert "\n" not in str(e.value)
    with pytest.raises(BudgetError, match=r"the budget is 1e\+03 frames / 2 GB.*budget=Budget"):
        walk(graph, budget=Budget(max_frames=1000))
    monkeypatch.setenv("QUADWALK_MAX_MEMORY", "1M")
    with pytest.raises(BudgetError, match="1 MB"):
        walk(graph)
    # walk_many poses every dog at once: the budget is for them together.
    monkeypatch.delenv("QUADWALK_MAX_MEMORY")
    dogs = [{"graph": example("open")}] * 3
    with pytest.raises(BudgetError, match=r"3 dogs: the walks would be 5\.9e\+03 frames"):
        walk_many(dogs, budget=Budget(max_frames=5000))
    assert len(walk_many(dogs[:2], budget=Budget(max_frames=5000))) == 2


def test_parse_memory() -> None:
    assert parse_memory("2G") == 2e9
    assert parse_memory("500M") == 5e8
    assert parse_memory("1.5GB") == 1.5e9
    assert parse_memory("4GiB") == 4 * 2**30
    assert parse_memory("2e9") == 2e9
    for bad in ("", "lots", "0", "-1G", "2i", "inf", "1.2.3G"):
        with pytest.raises(InputError, match="--max-memory must be a size"):
            parse_memory(bad)


def test_the_table_of_fastest_speeds_is_the_bisection_s() -> None:
    # The command line refuses from the table without loading the motion code.
    assert set(FASTEST) == set(GAITS)
    for name, v in FASTEST.items():
        assert max_speed(1.0, get_gait(name)) == pytest.approx(v, rel=0.01), name


# ------------------------------------------------------------ -o a directory


@pytest.mark.parametrize(
    ("cmd", "ending"),
    [
        (["walk", FIG2], ".npz"),
        (["export", "ANIM"], ".glb or .bvh"),
        (["render", FIG2], ".mp4, .gif, .png"),
        (["render", "ANIM"], ".mp4, .gif, .png"),
    ],
)
@pytest.mark.parametrize("name", ["out", "out.npz", "out.mp4"])
def test_output_naming_a_directory_is_one_line(
    tmp_path, capsys, small_anim, cmd, ending, name
) -> None:
    out = tmp_path / name
    out.mkdir()
    argv = [small_anim if a == "ANIM" else a for a in cmd]
    code, _, err, took = run(capsys, *argv, "-o", out)
    assert code == 2 and took < QUICK
    want = f"{out}: is a directory, expected a file name ending {ending}"
    assert one_line_error(err) == f"quadwalk: error: {want}"
    assert list(out.iterdir()) == []


def test_every_atomic_writer_refuses_a_directory(tmp_path, capsys) -> None:
    d = tmp_path / "x.csv"
    d.mkdir()
    with pytest.raises(
        InputError, match=r"x\.csv: is a directory, expected a file name ending \.csv"
    ):
        with atomic_write(d, "w"):
            pass
    with pytest.raises(InputError, match="is a directory"), atomic_path(d):
        pass
    code, _, err, _ = run(capsys, "path", FIG2, "--samples", d)
    assert code == 2 and "x.csv: is a directory" in one_line_error(err)
    assert list(tmp_path.iterdir()) == [d] and list(d.iterdir()) == []


# -------------------------------------------------- SIGTERM and stale files


def _wait_for(pattern: str, folder: FilePath, proc: subprocess.Popen, timeout: float = 120):
    deadline = time.monotonic() + timeout
    while not (found := list(folder.glob(pattern))):
        assert proc.poll() is None, proc.communicate()
        assert time.monotonic() < deadline, f"no {pattern} in {timeout} s"
        time.sleep(0.02)
    return found


def test_sigterm_during_a_render_ends_it_within_2s_and_leaves_nothing(tmp_path) -> None:
    out = tmp_path / "x.mp4"
    proc = subprocess.Popen(
        [sys.executable, "-m", "quadwalk.cli", "render", FIG2, "-o", out, "--size", "320x180"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        _wait_for(f".x.{TEMP_TAG}-{proc.pid}-*.mp4", tmp_path, proc)
        time.sleep(0.3)  # frames are being written
        t0 = time.monotonic()
        proc.send_signal(signal.SIGTERM)
        proc.wait(10)
        took = time.monotonic() - t0
    finally:
        if proc.poll() is None:
            proc.kill()
    err = proc.stderr.read()
    assert took < 2.0, f"SIGTERM took {took:.2f} s"
    assert proc.returncode == 128 + signal.SIGTERM, err
    assert err.strip().splitlines()[-1] == "quadwalk: terminated", err
    assert list(tmp_path.iterdir()) == [], list(tmp_path.iterdir())


def _dead_pid() -> int:
    p = subprocess.Popen([sys.executable, "-c", "pass"])
    p.wait()
    return p.pid


def test_a_write_removes_the_stale_temporary_files_of_its_target(tmp_path) -> None:
    dead, alive = _dead_pid(), os.getpid()
    stale = [
        tmp_path / f".w.npz.{TEMP_TAG}-{dead}-abc123_x.part",
        tmp_path / f".w.{TEMP_TAG}-{dead}-q0w9e8r7.npz",
    ]
    kept = [
        tmp_path / f".w.npz.{TEMP_TAG}-{alive}-abc123_x.part",  # a live process's
        tmp_path / f".v.npz.{TEMP_TAG}-{dead}-abc123_x.part",  # another target's
        tmp_path / ".w.npz.h1a2b3c4.part",  # not ours to judge (no pid)
        tmp_path / f".w.{TEMP_TAG}-{dead}-abc.mp4",
    ]
    for f in stale + kept:
        f.write_bytes(b"partial")
    with atomic_write(tmp_path / "w.npz") as f:
        f.write(b"x")
    assert sorted(tmp_path.iterdir()) == sorted([*kept, tmp_path / "w.npz"])
    with atomic_path(tmp_path / "w.mp4") as tmp:
        assert tmp.name.startswith(f".w.{TEMP_TAG}-{alive}-") and tmp.suffix == ".mp4"
        tmp.write_bytes(b"x")
    assert not kept[-1].exists()


def test_a_killed_walk_leaves_a_temporary_file_the_next_write_removes(tmp_path) -> None:
    out = tmp_path / "w.npz"
    proc = subprocess.Popen(
        [sys.executable, "-m", "quadwalk.cli", "walk", FIG2, "-o", out, "--laps", "8"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
    )
    try:
        (left,) = _wait_for(f".w.npz.{TEMP_TAG}-{proc.pid}-*.part", tmp_path, proc)
    finally:
        proc.kill()  # SIGKILL: nothing can clean up
        proc.wait(10)
    assert left.exists() and not out.exists()
    save_animation(walk(example("open"), fps=10.0), out)
    assert list(tmp_path.iterdir()) == [out]


# ----------------------------------------------------------------- streaming


def test_saving_streams_the_joint_positions(tmp_path, monkeypatch) -> None:
    anim = walk(example("fig2"), laps=2.0)
    # Small blocks, so that holding the whole array would show.
    monkeypatch.setattr(animation, "FK_CHUNK", 500)
    full = anim.n_frames * len(anim.skeleton) * 3 * 8  # joint_position, bytes
    assert "joint_position" not in anim.__dict__
    tracemalloc.start()
    try:
        save_animation(anim, tmp_path / "a.npz")
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    # Before: the world matrices (3x the positions) and the local ones, their
    # float64 sources and the positions themselves, all at once (over 7x);
    # now blocks, and numpy's own copy of the rotations (2/3) as it writes them.
    assert peak < 2.5 * full, (peak, full)
    with np.load(tmp_path / "a.npz") as z:
        assert np.array_equal(z["joint_position"], anim.joint_position)
        assert list(z.files)[13:17] == [
            "root_position",
            "joint_rotation",
            "joint_position",
            "foot_names",
        ]
    # The blocks give the same numbers as the whole array.
    fresh = load_animation(tmp_path / "a.npz")
    blocks = np.concatenate([b for _, b in fresh.joint_position_chunks(777)])
    assert np.array_equal(blocks, anim.joint_position)
    assert np.array_equal(fresh.world_matrices, anim.world_matrices)
