"""``quadwalk route``: files it writes pass ``quadwalk path``; bad input is one
line and exit status 2."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from conftest import EXAMPLES
from quadwalk.cli import main
from quadwalk.path import build_path, load_path_graph


def run(capsys, *argv: str) -> tuple[int, str, str]:
    code = main(list(argv))
    out = capsys.readouterr()
    return code, out.out, out.err


@pytest.mark.parametrize(
    "extra",
    [
        [],
        ["--via", "3,3", "--via", "6,-2"],
        ["--via", "3,3", "--via", "6,-2", "--corners"],
    ],
)
def test_route_writes_a_path_graph_that_builds(tmp_path, capsys, extra) -> None:
    out = tmp_path / "route.json"
    plot = tmp_path / "route.png"
    code, stdout, _ = run(
        capsys,
        "route",
        "--start",
        "0,0,0",
        "--goal",
        "10,1,90",
        "--min-radius",
        "0.8",
        *extra,
        "-o",
        str(out),
        "--plot",
        str(plot),
    )
    assert code == 0
    assert plot.stat().st_size > 10_000
    graph = load_path_graph(out)
    path = build_path(graph)
    end = path.evaluate(path.total_length)
    if "--corners" not in extra:
        np.testing.assert_allclose(end.position, [10, 1], atol=1e-9)
        assert abs(math.remainder(float(end.heading) - math.pi / 2, 2 * math.pi)) < 1e-9
    length = float(stdout.split("length ")[1].split(" m")[0])
    assert path.total_length == pytest.approx(length, abs=1e-6)
    code, stdout, _ = run(capsys, "path", str(out))
    assert code == 0 and "total length" in stdout


def test_route_around_obstacles(tmp_path, capsys) -> None:
    obs = tmp_path / "obs.json"
    obs.write_text(
        json.dumps(
            [
                {"center": [3, 0.2], "radius": 0.8},
                {"polygon": [[6, -1], [7, -1], [7, 1], [6, 1]]},
            ]
        )
    )
    out = tmp_path / "r.json"
    code, _, _ = run(
        capsys,
        "route",
        "--start",
        "0,0,0",
        "--goal",
        "10,0,0",
        "--min-radius",
        "0.5",
        "--obstacles",
        str(obs),
        "-o",
        str(out),
    )
    assert code == 0
    path = build_path(load_path_graph(out))
    s = np.linspace(0, path.total_length, 20000)
    p = path.evaluate(s).position
    assert np.linalg.norm(p - [3, 0.2], axis=1).min() >= 0.8 + 0.2 - 1e-9
    assert path.total_length > 10.0


def test_route_through_waypoints_around_obstacles(tmp_path, capsys) -> None:
    out = tmp_path / "r.json"
    obstacles = str(EXAMPLES / "obstacles.json")
    argv = ["--start", "0,0,0", "--goal", "12,1,0", "--min-radius", "0.8", "--obstacles",
            obstacles, "--via", "5,0.9", "--via", "9,4", "-o", str(out)]  # fmt: skip
    code, printed, _ = run(capsys, "route", *argv)
    assert code == 0 and "through 2 waypoints" in printed
    path = build_path(load_path_graph(out))
    _, dist = path.nearest([[5, 0.9], [9, 4]])
    assert np.all(dist < 1e-7)
    bad = ["--via", "3.2,0.3"]  # inside the first circle
    code, _, err = run(capsys, "route", *argv[:8], *bad)
    assert code == 2 and "--via #1 (3.2, 0.3) is inside obstacle 1" in err


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (
            ["--start", "0,0", "--goal", "5,0,0", "--min-radius", "1"],
            "--start: expected x,y,heading_deg",
        ),
        (["--start", "0,0,0", "--goal", "5,a,0", "--min-radius", "1"], "--goal: expected numbers"),
        (
            ["--start", "0,0,nan", "--goal", "5,0,0", "--min-radius", "1"],
            "--start: numbers must be finite",
        ),
        (["--start", "0,0,0", "--goal", "5,0,0", "--min-radius", "0"], "--min-radius must be"),
        (["--start", "0,0,0", "--goal", "5,0,0", "--min-radius", "-2"], "--min-radius must be"),
        (["--start", "0,0,0", "--goal", "0,0,0", "--min-radius", "1"], "same pose"),
        (["--start", "0,0,0", "--goal", "5,0,0", "--min-radius", "1", "--via", "1"], "--via #1"),
        (
            [
                "--start",
                "0,0,0",
                "--goal",
                "5,0,0",
                "--min-radius",
                "1",
                "--obstacles",
                "/nonexistent.json",
            ],
            "no such file",
        ),
        (
            ["--start", "0,0,0", "--goal", "5,0,0", "--min-radius", "1", "--clearance", "-1"],
            "--clearance",
        ),
    ],
)
def test_bad_input_is_one_line_exit_2(capsys, argv, message) -> None:
    code, _, err = run(capsys, "route", *argv)
    assert code == 2
    assert err.count("\n") == 1
    assert message in err


def test_goal_inside_an_obstacle_names_it(tmp_path, capsys) -> None:
    obs = tmp_path / "obs.json"
    argv = ["--start", "0,0,0", "--goal", "5,0.2,0", "--min-radius", "0.5", "--obstacles", str(obs)]
    obs.write_text('[{"center": [9, 9], "radius": 1}, {"center": [5, 0], "radius": 0.5}]')
    code, _, err = run(capsys, "route", *argv)
    assert code == 2
    assert "goal (5, 0.2) is inside obstacle 2" in err
    obs.write_text('[{"center": [9, 9], "radius": 1},')
    code, _, err = run(capsys, "route", *argv)
    assert code == 2 and "malformed JSON at line 1" in err


@pytest.mark.parametrize(
    ("obstacles", "argv", "message"),
    [
        (None, ["--start", "1" + "0" * 400 + ",0,0"], "--start: x and y must be within 1e+06 m"),
        (None, ["--goal", "5,0,1e400"], "--goal: the heading must be within 1e+06 degrees"),
        (None, ["--via", "2e6,1"], "--via #1: x and y must be within 1e+06 m, got '2e6,1'"),
        (None, ["--min-radius", "1e400"], "--min-radius must be a finite number > 0 and at most"),
        (None, ["--min-radius", "1e5"], "at most 10000 m, got 100000"),
        ('[{"center": [3, 0], "radius": 1' + "0" * 400 + "}]",
         [], "obstacle 1: radius must be > 0 and at most 10000 m, got 1e+400"),
        ('[{"center": [3, -1' + "0" * 400 + '], "radius": 1}]',
         [], "obstacle 1: center must be a number in [-1e+06, 1e+06] m, got -1e+400"),
        ('[{"polygon": [[0, 5], [1, 5], [1, 1' + "0" * 5000 + "]]}]", [], "malformed JSON"),
        (json.dumps([{"polygon": [[math.cos(t), 5 + math.sin(t)]
                                  for t in np.linspace(0, 6, 21_000)]}]),
         [], "21000 polygon vertices: at most 20000"),
    ],
)  # fmt: skip
def test_numbers_of_any_size_are_one_line_errors(tmp_path, capsys, obstacles, argv, message):
    base = {"--start": "0,0,0", "--goal": "8,0,0", "--min-radius": "0.5"}
    for flag, value in zip(argv[::2], argv[1::2], strict=True):
        base[flag] = value
    args = [x for kv in base.items() for x in kv]
    if obstacles is not None:
        f = tmp_path / "obs.json"
        f.write_text(obstacles)
        args += ["--obstacles", str(f)]
    code, _, err = run(capsys, "route", *args)
    assert code == 2
    assert err.count("\n") == 1 and len(err) < 300, err[:500]
    assert message in err
