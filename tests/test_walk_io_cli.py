"""Issue 3, files and commands: the documented .npz arrays, corrupt files,
``quadwalk walk`` / ``quadwalk check`` (JSON, exit 1 on a broken hard limit,
one-line errors with exit 2), every gait on the Fig. 2 loop, routed paths.
"""

from __future__ import annotations

import json
import math
import re

import numpy as np
import pytest

from quadwalk.animate import walk
from quadwalk.animation import load_animation, save_animation
from quadwalk.cli import main
from quadwalk.errors import InputError
from quadwalk.metrics import check, foot_slide
from quadwalk.path import CCW, PathGraph, path_graph_from_dict, save_path_graph
from walk_tools import EXAMPLES, example


def run(capsys, *argv: str) -> tuple[int, str, str]:
    code = main([str(a) for a in argv])
    out = capsys.readouterr()
    return code, out.out, out.err


# name -> (shape with F, J, M symbolic, dtype kind/size) from animation.py's table
DOCUMENTED = {
    "time": (("F",), "f8"),
    "fps": ((), "f8"),
    "s": (("F",), "f8"),
    "curvature": (("F",), "f8"),
    "lean": (("F",), "f8"),
    "speed": (("F",), "f8"),
    "phase": (("F",), "f8"),
    "segment": (("F",), "i4"),
    "segment_labels": (("M",), "U"),
    "label": (("F",), "U"),
    "joint_names": (("J",), "U"),
    "joint_parents": (("J",), "i4"),
    "joint_offsets": (("J", 3), "f8"),
    "root_position": (("F", 3), "f8"),
    "joint_rotation": (("F", "J", 4), "f4"),
    "joint_position": (("F", "J", 3), "f8"),
    "foot_names": ((4,), "U"),
    "foot_position": (("F", 4, 3), "f8"),
    "contact": (("F", 4), "b1"),
    "duty_factor": ((), "f8"),
    "phase_offsets": ((4,), "f8"),
    "gait": ((), "U"),
    "gait_names": (("K",), "U"),
    "gait_index": (("F",), "i1"),
    "frame_duty": (("F",), "f8"),
    "frame_offsets": (("F", 4), "f8"),
    "size": ((), "f8"),
    "path_json": ((), "U"),
}


def dtype_ok(arr: np.ndarray, want: str) -> bool:
    if want == "U":
        return arr.dtype.kind == "U"
    if want == "b1":
        return arr.dtype == np.bool_
    return arr.dtype == np.dtype(want)


@pytest.fixture(scope="module")
def fig2_anim():
    return walk(example("fig2"), speed=1.0, fps=20.0)


def test_npz_round_trip_keeps_every_documented_array(tmp_path, fig2_anim) -> None:
    anim = fig2_anim
    f = tmp_path / "a.npz"
    save_animation(anim, f)
    with np.load(f, allow_pickle=False) as z:
        d = {k: z[k] for k in z.files}
    F, J, M = anim.n_frames, len(anim.skeleton), len(anim.segment_labels)
    dims = {"F": F, "J": J, "M": M, "K": len(anim.gait_names)}
    for name, (shape, dt) in DOCUMENTED.items():
        assert name in d, name
        want = tuple(dims.get(x, x) for x in shape)
        assert d[name].shape == want, name
        assert dtype_ok(d[name], dt), (name, d[name].dtype)
    # Contents that the table promises.
    assert list(d["foot_names"]) == ["LF", "RF", "LH", "RH"]
    assert d["joint_names"][0] == "root" and d["joint_parents"][0] == -1
    assert all(0 <= p < j for j, p in enumerate(d["joint_parents"]) if j > 0)
    np.testing.assert_allclose(np.linalg.norm(d["joint_rotation"], axis=-1), 1.0, atol=1e-6)
    np.testing.assert_allclose(d["time"], np.arange(F) / 20.0, atol=1e-12)
    assert (d["label"] == d["segment_labels"][d["segment"]]).all()
    assert set(d["label"]) == {
        f"{k}{i}" for i in range(1, 17) for k in "AL" if (i % 2) == (k == "A")
    }
    assert str(d["gait"]) == "auto" and float(d["size"]) == 1.0  # the default: chosen by speed
    assert list(d["gait_names"]) == ["walk"] and not d["gait_index"].any()  # 1 m/s: a walk
    np.testing.assert_allclose(d["frame_duty"], 0.70)
    assert json.loads(str(d["path_json"]))["closed"] is True
    # load -> save again: every array identical.
    back = load_animation(f)
    g = tmp_path / "b.npz"
    save_animation(back, g)
    with np.load(g, allow_pickle=False) as z:
        for name in DOCUMENTED:
            assert np.array_equal(z[name], d[name]), name
    assert check(back).ok


def test_corrupt_or_foreign_npz_is_an_input_error(tmp_path, fig2_anim, capsys) -> None:
    good = tmp_path / "good.npz"
    save_animation(fig2_anim, good)
    raw = good.read_bytes()
    cases = {}
    cases["garbage.npz"] = b"this is not a zip file at all" * 10
    cases["truncated.npz"] = raw[: len(raw) // 2]
    cases["empty.npz"] = b""
    for name, content in cases.items():
        (tmp_path / name).write_bytes(content)
    with np.load(good) as z:
        d = {k: z[k] for k in z.files}
    np.savez(tmp_path / "missing.npz", **{k: v for k, v in d.items() if k != "contact"})
    bad_shape = dict(d)
    bad_shape["foot_position"] = d["foot_position"][:-1]
    np.savez(tmp_path / "shape.npz", **bad_shape)
    np.savez(tmp_path / "other.npz", x=np.arange(3))
    names = [*cases, "missing.npz", "shape.npz", "other.npz", "nonexistent.npz"]
    for name in names:
        with pytest.raises(InputError):
            load_animation(tmp_path / name)
        code, _, err = run(capsys, "check", tmp_path / name)
        assert code == 2, name
        assert len(err.strip().splitlines()) == 1 and err.startswith("quadwalk: error:"), err
        assert name in err


@pytest.mark.parametrize("name", ["fig2", "open", "figure8"])
def test_cli_walk_then_check_json_is_ok(tmp_path, capsys, name) -> None:
    out = tmp_path / f"{name}.npz"
    code, stdout, _ = run(capsys, "walk", EXAMPLES / f"{name}.json", "-o", out, "--fps", "20")
    assert code == 0 and out.exists()
    assert "frames" in stdout
    code, stdout, _ = run(capsys, "check", out, "--json")
    assert code == 0
    doc = json.loads(stdout)
    assert doc["ok"] is True
    metrics = {m["name"]: m for m in doc["metrics"]}
    assert metrics["foot slide"]["value"] <= 1e-6 and metrics["foot slide"]["ok"] is True
    assert metrics["body deviation from path"]["value"] <= 1e-6
    assert all(m["ok"] for m in doc["metrics"])
    # Table form, same verdict.
    code, stdout, _ = run(capsys, "check", out)
    assert code == 0 and "all hard limits met" in stdout


def test_cli_options_reach_the_animation(tmp_path, capsys) -> None:
    out = tmp_path / "t.npz"
    argv = ["walk", EXAMPLES / "fig2.json", "-o", out, "--speed", "1.6", "--gait", "trot"]
    argv += ["--fps", "25", "--laps", "2", "--size", "1.1"]
    code, _, _ = run(capsys, *argv)
    assert code == 0
    a = load_animation(out)
    assert a.gait == "trot" and a.fps == 25.0 and a.skeleton.size == 1.1
    np.testing.assert_allclose(a.speed, 1.6)
    L = 62.57117406336192  # Fig. 2 loop length (issue 2 tests)
    assert a.s[-1] == pytest.approx(2 * L, abs=1.6 / 25.0)


def test_check_exits_1_when_a_stance_foot_slides(tmp_path, capsys, fig2_anim) -> None:
    f = tmp_path / "a.npz"
    save_animation(fig2_anim, f)
    with np.load(f) as z:
        d = {k: z[k] for k in z.files}
    # Pick a long stance of LF and move it by 2 mm from its middle on.
    c = d["contact"][:, 0]
    start = np.flatnonzero(c[1:] & ~c[:-1])[3] + 1
    end = start + np.argmin(c[start:])
    mid = (start + end) // 2
    assert end - mid >= 2
    d["foot_position"][mid:end, 0, 0] += 0.002
    t = tmp_path / "tampered.npz"
    np.savez(t, **d)
    assert foot_slide(load_animation(t)) == pytest.approx(0.002, abs=1e-12)
    code, stdout, _ = run(capsys, "check", t, "--json")
    assert code == 1
    doc = json.loads(stdout)
    assert doc["ok"] is False
    bad = [m["name"] for m in doc["metrics"] if not m["ok"]]
    assert "foot slide" in bad
    code, stdout, _ = run(capsys, "check", t)
    assert code == 1 and "HARD LIMIT BROKEN" in stdout
    # A stance foot lifted off the ground is caught as well.
    d["foot_position"][mid:end, 0, 0] -= 0.002
    d["foot_position"][mid:end, 0, 2] = 0.01
    np.savez(t, **d)
    code, stdout, _ = run(capsys, "check", t, "--json")
    assert code == 1
    assert "stance foot height" in [m["name"] for m in json.loads(stdout)["metrics"] if not m["ok"]]


# --------------------------------------------------------------------------
# Errors: library InputError, CLI one line + exit 2, no file


def tight_graph() -> PathGraph:
    return PathGraph.from_tangents(
        [[0.0, 0.0], [4.0, 3.0], [8.0, 0.0]],
        [1.0, 0.2, 1.0],
        ["internal", "internal"],
        closed=False,
        first_sense=CCW,
    )


BAD_KWARGS = [
    ({"speed": 0.0}, "speed"),
    ({"speed": -1.0}, "speed"),
    ({"speed": math.nan}, "speed"),
    ({"speed": math.inf}, "speed"),
    ({"speed": [(0.0, 1.0), (5.0, -0.5)]}, "speed"),
    ({"speed": [(5.0, 1.0), (1.0, 1.0)]}, "increase"),
    ({"speed": lambda s: 1.0 - 0.2 * s}, "speed"),
    ({"fps": 0.0}, "fps"),
    ({"fps": -30.0}, "fps"),
    ({"fps": math.nan}, "fps"),
    ({"size": 0.0}, "size"),
    ({"size": -1.0}, "size"),
    ({"size": math.nan}, "size"),
    ({"laps": 0.0}, "laps"),
    ({"laps": -2.0}, "laps"),
    ({"laps": math.nan}, "laps"),
    ({"gait": "amble"}, "amble"),
    ({"gait": "gallop"}, "too slow for a gallop"),
]


@pytest.mark.parametrize(("kwargs", "word"), BAD_KWARGS)
def test_bad_parameters_are_input_errors(kwargs, word) -> None:
    with pytest.raises(InputError, match=word) as e:
        walk(example("open"), **kwargs)
    assert "\n" not in str(e.value)


@pytest.mark.parametrize("V", [np.float32(0.75), np.int64(1), np.float64(0.75)])
def test_numpy_scalar_speeds_are_constant_speeds(V) -> None:
    # np.float32 / np.int64 speeds used to raise TypeError ("not iterable").
    anim = walk(example("open"), speed=V, fps=10.0, start_stop=False)
    np.testing.assert_allclose(anim.speed, float(V))
    with pytest.raises(InputError, match="speed"):
        walk(example("open"), speed=type(V)(0))


def test_laps_on_an_open_graph_is_an_input_error() -> None:
    with pytest.raises(InputError, match="laps"):
        walk(example("open"), laps=2.0)


CLI_BAD = [
    (["--speed", "0"], "speed"),
    (["--speed", "-1"], "speed"),
    (["--speed", "nan"], "speed"),
    (["--speed", "inf"], "speed"),
    (["--fps", "0"], "fps"),
    (["--fps", "-5"], "fps"),
    (["--fps", "nan"], "fps"),
    (["--size", "0"], "size"),
    (["--size", "-1"], "size"),
    (["--laps", "0"], "laps"),
    (["--laps", "2"], "laps"),  # open graph
    (["--speed", "2", "--gait", "walk"], "too fast for a walk"),
    (["--speed", "9"], "too fast for a gallop"),  # auto: beyond its fastest gait
    (["--speed", "1", "--gait", "gallop"], "too slow for a gallop"),
]


@pytest.mark.parametrize(("extra", "word"), CLI_BAD)
def test_cli_bad_input_one_line_exit_2_no_file(tmp_path, capsys, extra, word) -> None:
    out = tmp_path / "o.npz"
    code, _, err = run(capsys, "walk", EXAMPLES / "open.json", "-o", out, *extra)
    assert code == 2
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("quadwalk: error:"), err
    assert word in lines[0]
    assert not out.exists()
    assert list(tmp_path.iterdir()) == []


def test_cli_tight_radius_and_bad_files(tmp_path, capsys) -> None:
    tight = tmp_path / "tight.json"
    save_path_graph(tight_graph(), tight)
    out = tmp_path / "o.npz"
    code, _, err = run(capsys, "walk", tight, "-o", out)
    assert code == 2 and len(err.strip().splitlines()) == 1
    assert "radius 0.2 m on A3" in err and "minimum turning radius" in err
    assert not out.exists()
    for argv in (
        ["walk", tmp_path / "nope.json", "-o", out],
        ["walk", EXAMPLES / "open.json", "-o", tmp_path / "o.txt"],
    ):
        code, _, err = run(capsys, *argv)
        assert code == 2 and len(err.strip().splitlines()) == 1, err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["tight.json"]


def test_cli_unknown_gait_exit_2_no_file(tmp_path, capsys) -> None:
    out = tmp_path / "o.npz"
    with pytest.raises(SystemExit) as e:
        main(["walk", str(EXAMPLES / "open.json"), "-o", str(out), "--gait", "amble"])
    assert e.value.code == 2
    err = capsys.readouterr().err
    assert "amble" in err.strip().splitlines()[-1]
    assert not out.exists()


# --------------------------------------------------------------------------
# Every gait on the Fig. 2 loop, several laps


@pytest.mark.parametrize(("gait", "V"), [("walk", 1.0), ("trot", 1.8), ("pace", 1.5)])
def test_every_gait_passes_check_over_three_laps_of_fig2(gait: str, V: float) -> None:
    anim = walk(example("fig2"), speed=V, gait=gait, laps=3.0)  # 60 fps
    L = 62.57117406336192
    assert anim.s[-1] == pytest.approx(3 * L, abs=V / 60.0)
    rep = check(anim)
    assert rep.ok, rep.table()
    assert rep["foot slide"].value == 0.0
    assert rep["step direction error (eq.4)"].value <= 0.01
    assert rep["lean error on steady arcs"].value <= 0.01
    # The loop closes: after each lap the body is back where it started.
    k = [int(np.argmin(np.abs(anim.s - n * L))) for n in (1, 2, 3)]
    for i in k:
        d = np.hypot(*(anim.root_position[i, :2] - anim.root_position[0, :2]))
        assert d <= abs(anim.s[i] - round(anim.s[i] / L) * L) + 1e-9


# --------------------------------------------------------------------------
# Routed paths


@pytest.mark.parametrize(
    ("goal", "via", "kind"),
    [
        ("6,2,90", [], "LSL"),  # pose to pose
        ("10,0,0", ["--via", "3,3", "--via", "6,-2"], "waypoints"),
        ("1,0.5,180", [], "RLR"),  # a U-turn: arc-arc-arc, touching circles
    ],
)
def test_routed_paths_walk_without_slide_or_reach_errors(tmp_path, capsys, goal, via, kind) -> None:
    route = tmp_path / "route.json"
    argv = ["route", "--start", "0,0,0", f"--goal={goal}", *via, "--min-radius", "1.0"]
    code, stdout, err = run(capsys, *argv, "-o", route)
    assert code == 0, err
    assert kind in stdout.splitlines()[0]
    out = tmp_path / "route.npz"
    code, _, err = run(capsys, "walk", route, "-o", out, "--fps", "30")
    assert code == 0, err
    anim = load_animation(out)
    rep = check(anim)
    assert rep.ok, rep.table()
    assert rep["foot slide"].value == 0.0
    assert rep["body deviation from path"].value <= 1e-6
    # It walked the whole route, from the start pose to the goal.
    xy = [float(v) for v in goal.split(",")[:2]]
    assert np.hypot(*anim.root_position[0, :2]) < 1e-9
    assert np.hypot(*(anim.root_position[-1, :2] - xy)) < 1.0 / 30 + 1e-9
    code, _, _ = run(capsys, "check", out)
    assert code == 0


def test_version_and_bare_command_print_help(capsys) -> None:
    from quadwalk import __version__

    with pytest.raises(SystemExit) as e:
        main(["--version"])
    assert e.value.code == 0 and capsys.readouterr().out.strip() == f"quadwalk {__version__}"
    assert main([]) == 0
    assert "usage: quadwalk" in capsys.readouterr().out


def test_negative_coordinates_and_knots_work_as_typed(tmp_path, capsys) -> None:
    # argparse alone takes "-2.5,-3,45" for an option of its own
    out = tmp_path / "r.json"
    code = main(["route", "--start", "-2.5,-3,45", "--goal", "-7,-1.5,-90", "--min-radius", "1",
                 "-o", str(out)])  # fmt: skip
    assert code == 0 and out.exists()
    code = main(["walk", str(EXAMPLES / "open.json"), "-o", str(tmp_path / "w.npz"),
                 "--speed", "-1"])  # fmt: skip
    assert code == 2 and "speed must be a positive number" in capsys.readouterr().err


def test_check_of_a_trot_has_no_walk_rows_and_no_nan(fig2_anim) -> None:
    trot = walk(example("fig2"), speed=1.6, gait="trot", fps=30.0)
    table = check(trot).table()
    assert "walk" not in table and "nan" not in table, table
    assert "never three feet down" in table
    assert "walk needs >= 2" in check(fig2_anim).table()


def test_the_readme_format_example_is_a_valid_graph() -> None:
    text = (EXAMPLES.parent / "README.md").read_text()
    doc = re.search(r"### File format \(JSON\)\s*```json\n(.*?)```", text, re.S)[1]
    path_graph_from_dict(json.loads(doc))  # refused before: one internal tangent, closed
