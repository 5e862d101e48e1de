"""`quadwalk batch`: the spec and its errors, byte-identical items whatever the workers,
the manifest, and a killed run resumed to the same set without partial files."""

from __future__ import annotations

import io
import json
import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path as FilePath

import numpy as np
import pytest

from quadwalk.animate import walk
from quadwalk.animation import load_animation
from quadwalk.batch.run import Progress, make_shard, run_batch, sha256
from quadwalk.batch.spec import DEFAULTS, SpecError, parse_spec
from quadwalk.cli import main
from quadwalk.errors import InputError
from quadwalk.path import parse_path_graph

#: Small, quick items: short walks at a low frame rate, every kind of path.
SMALL = {"count": 6, "seed": 4, "shard_size": 2, "fps": [15], "laps": 1, "speed": {"max": 3.0}}


def tree(d: FilePath) -> dict[str, bytes]:
    """Every file under ``d`` (relative name -> bytes), hidden ones included."""
    return {
        p.relative_to(d).as_posix(): p.read_bytes() for p in sorted(d.rglob("*")) if p.is_file()
    }


def run_cli(capsys, *argv: str) -> tuple[int, str, str]:
    code = main(list(argv))
    cap = capsys.readouterr()
    return code, cap.out, cap.err


def test_count_and_seed_alone_are_a_spec_with_the_documented_defaults() -> None:
    spec = parse_spec({"count": 12, "seed": 7})
    assert spec.count == 12 and spec.seed == 7
    for key, value in DEFAULTS.items():
        assert spec[key] == value, key
    assert spec.n_shards == 3 and list(spec.shard_items(2)) == [8, 9, 10, 11]
    docs = (FilePath(__file__).resolve().parents[1] / "docs" / "batch.md").read_text()
    for key in ("count", "seed", *DEFAULTS, "random.circles", "route.obstacles", "speed.knots"):
        assert f"`{key}`" in docs, f"docs/batch.md does not document {key}"


@pytest.mark.parametrize(
    ("doc", "message"),
    [
        ({"count": 3}, "spec.seed: is required"),
        ({"count": 3, "seed": 1, "sped": {}}, "spec.sped: unknown key (did you mean 'speed'?)"),
        ({"count": 3, "seed": 1, "speed": {"max": -1}}, "spec.speed.max: must be > 0 m/s, got -1"),
        ({"count": 3, "seed": 1, "speed": {"mx": 2}}, "spec.speed.mx: unknown key (did you mean"),
        ({"count": 0, "seed": 1}, "spec.count: must be 1..1e+06, got 0"),
        ({"count": 2.5, "seed": 1}, "spec.count: must be an integer, got 2.5"),
        ({"count": 3, "seed": 1, "gaits": ["trott"]}, "spec.gaits[0]: must be one of auto,"),
        ({"count": 3, "seed": 1, "size": [2, 1]}, "spec.size: low 2 is above high 1"),
        ({"count": 3, "seed": 1, "render": {"camera": "drone"}}, "spec.render.camera: must be"),
        ({"count": 3, "seed": 1, "paths": {"random": 0, "route": 0, "example": 0}}, "spec.paths"),
        ([1, 2], "spec: must be an object"),
    ],
)
def test_a_bad_spec_is_refused_naming_the_key(doc, message) -> None:
    with pytest.raises(SpecError) as e:
        parse_spec(doc)
    assert str(e.value).startswith(message), str(e.value)


def test_cli_bad_spec_one_line_exit_2_and_nothing_written(tmp_path, capsys) -> None:
    spec = tmp_path / "spec.json"
    spec.write_text(json.dumps({"count": 4, "seed": 1, "speed": {"max": -1}}))
    code, _, err = run_cli(capsys, "batch", str(spec), "-o", str(tmp_path / "set"))
    assert code == 2
    assert err.strip().splitlines() == [
        f"quadwalk: error: {spec}: spec.speed.max: must be > 0 m/s, got -1"
    ]
    assert not (tmp_path / "set").exists()
    spec.write_text('{"count": 4, "seed": 1,}')
    code, _, err = run_cli(capsys, "batch", str(spec), "-o", str(tmp_path / "set"))
    assert code == 2 and "malformed JSON at line 1" in err and len(err.strip().splitlines()) == 1


@pytest.fixture(scope="module")
def one_worker(tmp_path_factory) -> FilePath:
    out = tmp_path_factory.mktemp("w1") / "set"
    run_batch(parse_spec(SMALL), out, workers=1, progress=False)
    return out


def test_one_and_two_workers_write_byte_identical_sets(one_worker, tmp_path, capsys) -> None:
    spec = tmp_path / "spec.json"
    spec.write_text(json.dumps(SMALL))
    code, out, err = run_cli(
        capsys, "batch", str(spec), "-o", str(tmp_path / "w2"), "--workers", "2"
    )
    assert code == 0, err
    assert "wrote 6 items in 3 shards" in out
    assert "6/6 items" in err  # the progress line (stderr is not a terminal here)
    a, b = tree(one_worker), tree(tmp_path / "w2")
    assert sorted(a) == sorted(b)
    assert [n for n in a if n.endswith(".npz")] == [
        f"shard-{i // 2:05d}/item-{i:06d}.npz" for i in range(6)
    ]
    assert a == b  # items, shard records and the manifest


def test_manifest_lists_every_item_with_its_file_parameters_and_metrics(one_worker) -> None:
    m = json.loads((one_worker / "manifest.json").read_text())
    assert m["count"] == 6 and m["seed"] == 4 and m["spec"] == parse_spec(SMALL).doc
    assert [r["index"] for r in m["items"]] == list(range(6))
    kinds = set()
    for r in m["items"]:
        f = one_worker / r["file"]
        assert sha256(f) == r["sha256"] and f.stat().st_size == r["bytes"]
        anim = load_animation(f)
        assert anim.n_frames == r["frames"] and anim.fps == 15.0
        assert anim.time[-1] == pytest.approx(r["duration"])
        names = {x["name"] for x in r["metrics"]}
        assert {"foot slide", "body deviation from path", "joint limit excess"} <= names
        assert r["ok"] == all(x["ok"] for x in r["metrics"])
        slide = next(x for x in r["metrics"] if x["name"] == "foot slide")
        assert slide["value"] <= 1e-6
        kinds.add(r["params"]["kind"])
    assert kinds == {"random", "route", "example"}
    # The parameters in the manifest and the graph in the file make the same walk again.
    r = m["items"][1]
    anim = load_animation(one_worker / r["file"])
    p = r["params"]
    speed = [tuple(k) for k in p["speed"]] if isinstance(p["speed"], list) else p["speed"]
    again = walk(parse_path_graph(anim.path_json), speed=speed, gait=p["gait"], fps=p["fps"],
                 laps=p["laps"], size=p["size"], ease_arcs=p["ease_arcs"])  # fmt: skip
    np.testing.assert_array_equal(again.joint_rotation, anim.joint_rotation)
    np.testing.assert_array_equal(again.root_position, anim.root_position)


def test_an_item_depends_on_seed_and_index_only(one_worker, tmp_path) -> None:
    # Shard 2 alone, made first and in a fresh directory, is the same bytes.
    spec = parse_spec(SMALL)
    (tmp_path / "alone").mkdir()
    make_shard(spec.doc, str(tmp_path / "alone"), 2)
    for name in ("item-000004.npz", "item-000005.npz", "shard.json"):
        got = (tmp_path / "alone" / "shard-00002" / name).read_bytes()
        assert got == (one_worker / "shard-00002" / name).read_bytes(), name
    other = parse_spec(SMALL | {"seed": 5})
    make_shard(other.doc, str(tmp_path / "alone"), 0)  # shard 0 of another seed
    assert sha256(tmp_path / "alone" / "shard-00000" / "item-000000.npz") != sha256(
        one_worker / "shard-00000" / "item-000000.npz"
    )


def test_another_spec_in_the_same_directory_is_refused(one_worker, capsys, tmp_path) -> None:
    spec = tmp_path / "spec.json"
    spec.write_text(json.dumps(SMALL | {"seed": 9}))
    before = tree(one_worker)
    code, _, err = run_cli(capsys, "batch", str(spec), "-o", str(one_worker), "--workers", "1")
    assert code == 2 and "holds a data set of another spec" in err
    assert tree(one_worker) == before


def _complete(d: FilePath) -> None:
    """Every visible file under ``d`` is complete: each shard directory matches its
    shard.json byte for byte, and there is no manifest until the end."""
    for shard in sorted(d.glob("shard-*")):
        doc = json.loads((shard / "shard.json").read_text())
        files = {r["file"]: r for r in doc["items"]}
        assert sorted(p.name for p in shard.iterdir()) == sorted(
            [FilePath(f).name for f in files] + ["shard.json"]
        )
        for f, r in files.items():
            assert sha256(d / f) == r["sha256"]


def _running(pid: int) -> bool:
    try:
        stat = FilePath(f"/proc/{pid}/stat").read_text()
    except OSError:
        return False
    return stat.rpartition(")")[2].split()[0] != "Z"


def test_a_killed_run_resumes_to_the_same_set_without_partial_files(one_worker, tmp_path) -> None:
    spec = tmp_path / "spec.json"
    spec.write_text(json.dumps(SMALL))
    out = tmp_path / "set"
    code = "import sys; from quadwalk.cli import main; sys.exit(main(sys.argv[1:]))"
    argv = [sys.executable, "-c", code, "batch", str(spec), "-o", str(out), "--workers", "2"]
    env = os.environ | {"PYTHONPATH": str(FilePath(__file__).resolve().parents[1] / "src")}
    proc = subprocess.Popen(argv, env=env, start_new_session=True, stderr=subprocess.DEVNULL)
    try:
        t0 = time.monotonic()
        while not list(out.glob("shard-*")) and time.monotonic() - t0 < 120:
            time.sleep(0.05)
        assert list(out.glob("shard-*")), "no shard was finished within 120 s"
    finally:
        os.killpg(proc.pid, signal.SIGKILL)  # the driver and its workers, mid-shard
        proc.wait()
    # SIGKILL lands a moment later in the workers than in the driver we waited for.
    pids = [int(t.name.rsplit("-", 1)[1].split(".")[0]) for t in out.glob(".shard-*.tmp")]
    t0 = time.monotonic()
    while any(_running(p) for p in pids) and time.monotonic() - t0 < 10:
        time.sleep(0.05)
    done = {p.name: p.stat().st_mtime_ns for p in out.glob("shard-*")}
    assert 1 <= len(done) < 3, done  # killed part-way
    assert not (out / "manifest.json").exists()
    _complete(out)
    r = run_batch(parse_spec(SMALL), out, workers=2, progress=False)
    assert r.shards_kept == len(done) and r.shards_made == 3 - len(done)
    for name, mtime in done.items():  # finished shards were not made again
        assert (out / name).stat().st_mtime_ns == mtime
    assert [p.name for p in out.iterdir() if p.name.startswith(".")] == []
    assert tree(out) == tree(one_worker)


def test_sigterm_stops_the_workers_and_leaves_only_complete_shards(tmp_path) -> None:
    spec = tmp_path / "spec.json"
    spec.write_text(json.dumps(SMALL | {"count": 12}))  # far from done at the first shard
    out = tmp_path / "set"
    code = "import sys; from quadwalk.cli import main; sys.exit(main(sys.argv[1:]))"
    argv = [sys.executable, "-c", code, "batch", str(spec), "-o", str(out), "--workers", "2"]
    env = os.environ | {"PYTHONPATH": str(FilePath(__file__).resolve().parents[1] / "src")}
    proc = subprocess.Popen(
        argv, env=env, start_new_session=True, stderr=subprocess.PIPE, text=True
    )
    try:
        t0 = time.monotonic()
        while not list(out.glob("shard-*")) and time.monotonic() - t0 < 120:
            time.sleep(0.05)
        proc.terminate()  # the driver only: it stops its workers itself
        _, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
    assert proc.returncode == 143 and "quadwalk: terminated" in err
    assert [p.name for p in out.iterdir() if p.name.startswith(".")] == []
    assert not (out / "manifest.json").exists()
    _complete(out)


def test_an_incomplete_shard_directory_is_made_again(one_worker, tmp_path) -> None:
    import shutil

    out = tmp_path / "set"
    shutil.copytree(one_worker, out)
    (out / "manifest.json").unlink()
    victim = out / "shard-00001" / "item-000003.npz"
    victim.write_bytes(victim.read_bytes()[:1000])  # truncated behind our back
    (out / ".shard-00002.elsewhere-1.tmp").mkdir()  # another host's: not ours to remove
    r = run_batch(parse_spec(SMALL), out, workers=1, progress=False)
    assert (r.shards_kept, r.shards_made) == (2, 1)
    assert (out / ".shard-00002.elsewhere-1.tmp").is_dir()
    (out / ".shard-00002.elsewhere-1.tmp").rmdir()
    assert tree(out) == tree(one_worker)


class Tty(io.StringIO):
    def isatty(self) -> bool:
        return True


def test_progress_bar_on_a_terminal_and_lines_in_a_log(monkeypatch) -> None:
    clock = iter([0.0, 2.0, 2.05, 4.0, 8.0])
    monkeypatch.setattr(time, "perf_counter", lambda: next(clock))
    tty = Tty()
    bar = Progress(10, done=2, stream=tty)
    bar.update(4)  # 6/10 after 2 s: 4 made, 2 items/s, 2 s left
    assert (
        tty.getvalue()
        == "\r"
        + "batch ["
        + "#" * 14
        + " " * 10
        + "] 6/10 items 2.00 items/s ETA 0:00:02 (elapsed 0:00:02)"
    )
    bar.update(1)  # 0.05 s later: not redrawn (10 redraws a second at most)
    assert tty.getvalue().count("\r") == 1
    log = io.StringIO()
    bar = Progress(10, stream=log, interval=5.0)
    bar.update(5)  # the first line at once, then every 5 s and at the end
    assert log.getvalue().splitlines() == [
        "batch [############            ] 5/10 items 1.25 items/s ETA 0:00:04 (elapsed 0:00:04)"
    ]


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"workers": 0}, "--workers must be an integer 1..1024, got 0"),
        ({"engine": "dask"}, "--engine must be one of local, ray, got 'dask'"),
        ({"address": "ray://x:10001"}, "--address applies to --engine ray only"),
    ],
)
def test_bad_engine_arguments_are_refused_before_any_file(tmp_path, kwargs, message) -> None:
    with pytest.raises(InputError, match=re.escape(message)):
        run_batch(parse_spec(SMALL), tmp_path / "set", progress=False, **kwargs)
    assert not (tmp_path / "set").exists()


def test_progress_counts_items_not_only_shards(tmp_path) -> None:
    tty = Tty()
    run_batch(parse_spec(SMALL | {"count": 3, "shard_size": 3}), tmp_path / "s", stream=tty)
    shown = re.findall(r"\] (\d)/3 items", tty.getvalue())
    assert shown[-1] == "3" and set(shown) > {"3"}, shown  # items of the one shard, as made
    assert "ETA" in tty.getvalue()
