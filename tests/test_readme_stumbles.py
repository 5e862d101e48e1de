"""The first hour's stumbles (issue 13), each pinned by a test that fails without its fix."""

from __future__ import annotations

import io
import json
import math
import subprocess
import sys
from pathlib import Path as FilePath

import numpy as np
import pytest

from quadwalk.animate import walk
from quadwalk.animation import Animation
from quadwalk.body.skeleton import LEGS
from quadwalk.cli import main
from quadwalk.path import build_path, load_path_graph
from quadwalk.path.graph import sense_warnings
from quadwalk.path.io import path_graph_from_dict
from quadwalk.render import plots, video
from quadwalk.route.obstacles import load_obstacles, points_in_polygon
from quadwalk.route.plan import plan_route

ROOT = FilePath(__file__).resolve().parents[1]


def test_the_obstacle_example_route_has_no_empty_arcs() -> None:
    """Stumble 7: the README's obstacle route ran straight past a polygon corner
    circle as an arc of 0° (A7)."""
    obstacles = load_obstacles(ROOT / "examples" / "obstacles.json")
    margin = 0.15 + 0.05  # the CLI's default --half-width + --clearance
    plan = plan_route((0, 0, 0), (12, 1, 0), 0.8, obstacles=obstacles, margin=margin)
    path = build_path(plan.graph)
    sweeps = np.abs(path.sweep[path.is_arc])
    assert len(sweeps) >= 4 and sweeps.min() >= 1e-6, np.degrees(sweeps)
    # Still the same route: from the start pose to the goal pose, as long as planned.
    assert math.isclose(path.total_length, plan.length, rel_tol=1e-9)
    ends = path.evaluate(np.array([0.0, path.total_length]))
    np.testing.assert_allclose(ends.position, [[0, 0], [12, 1]], atol=1e-9)
    np.testing.assert_allclose(np.cos(ends.heading), [1, 1], atol=1e-9)
    # ... and still clear of every obstacle by the margin.
    s = np.linspace(0.0, path.total_length, 20001)
    p = path.evaluate(s).position
    gap = np.linalg.norm(p[:, None] - obstacles.centers[None], axis=-1) - obstacles.radii
    assert gap.min() >= margin - 1e-9
    for poly in obstacles.polygons:
        assert not points_in_polygon(p, poly).any()


def test_a_straight_dubins_route_is_one_line() -> None:
    plan = plan_route((0, 0, 0), (10, 0, 0), 1.0)
    path = build_path(plan.graph)
    assert path.labels == ("L2",) and math.isclose(path.total_length, 10.0)


@pytest.fixture(scope="module")
def fig2_lap() -> Animation:
    return walk(load_path_graph(ROOT / "examples" / "fig2.json"), fps=30.0, laps=1.0)


def test_stride_plot_has_every_legs_bar_on_every_segment(fig2_lap: Animation) -> None:
    """Stumble 10: A3 (0.29 m, shorter than a stride) had no RF/RH bars."""
    ax = plots.plot_stride(fig2_lap)
    bars = {c.get_label(): c for c in ax.containers}
    assert sorted(bars) == sorted(LEGS)
    M = len(fig2_lap.segment_labels)
    bottom = ax.get_ylim()[0]
    for leg in LEGS:
        heights = np.array([r.get_height() for r in bars[leg]])
        assert len(heights) == M and np.all(np.isfinite(heights)), (leg, heights)
        assert np.all(heights > bottom), (leg, heights)  # above the axis: visible
    # A3 is counter-clockwise: the left legs are inside and step shorter there.
    a3 = fig2_lap.segment_labels.index("A3")
    h = {leg: bars[leg][a3].get_height() for leg in LEGS}
    assert max(h["LF"], h["LH"]) < min(h["RF"], h["RH"])


def test_footprints_legend_shows_the_lines_as_drawn(fig2_lap: Animation) -> None:
    """Stumble 10: the legend's body centre was dotted while the plot showed it
    solid (the path line drawn over it)."""
    ax = plots.plot_footprints(fig2_lap)
    root = fig2_lap.root_position[:: max(1, fig2_lap.n_frames // 300), :2]
    on_root = []  # the lines drawn along the body centre's track
    for line in ax.get_lines():
        xy = np.asarray(line.get_xydata(), float)
        d = np.linalg.norm(root[:, None] - xy[None], axis=-1).min(axis=1)
        if np.percentile(d, 90) < 0.02:
            on_root.append(line)
    assert on_root
    top = max(on_root, key=lambda ln: ln.get_zorder())  # the one a reader sees
    leg = ax.get_legend()
    legend = {t.get_text(): h for t, h in zip(leg.get_texts(), leg.legend_handles, strict=True)}
    assert top.get_label() in legend, top.get_label()
    shown = legend[top.get_label()]
    assert shown.get_linestyle() == top.get_linestyle()
    assert shown.get_color() == top.get_color()


def test_gif_keeps_the_rendered_colours_without_banding(
    fig2_lap: Animation, tmp_path: FilePath
) -> None:
    """Stumble 5: the GIF took one frame's median-cut palette, undithered (banding:
    a 5x5-blurred GIF frame was 1.3 levels off the render on average; now < 0.5)."""
    from PIL import Image, ImageFilter

    from quadwalk.render.gl import Renderer

    size, fps = (320, 180), 10.0
    out = tmp_path / "walk.gif"
    spec = video.VideoSpec(out, size, fps, seconds=3.0)
    (res,) = video.render_videos(fig2_lap, [spec], progress=False)
    shown = video.frame_indices(fig2_lap, fps, 3.0)
    assert res.frames == len(shown) == 31
    picks = [3, 15, 30]
    with Renderer(fig2_lap, size, "follow") as r:
        truth = [Image.fromarray(im.copy()) for im in r.frames(shown[picks])]

    def blur(im: Image.Image) -> np.ndarray:
        return np.asarray(im.filter(ImageFilter.BoxBlur(2)), float)

    with Image.open(out) as gif:
        assert gif.n_frames == res.frames
        for j, want in zip(picks, truth, strict=True):
            gif.seek(j)
            got = gif.convert("RGB")
            assert np.abs(blur(got) - blur(want)).mean() < 0.5


def test_gif_defaults_are_small(fig2_lap: Animation) -> None:
    assert video.DEFAULT_SIZE[".gif"][0] <= 640 and video.DEFAULT_FPS[".gif"] <= 15


class _Log(io.StringIO):
    """A stream that is not a terminal (a log file, a CI pipe)."""

    def isatty(self) -> bool:
        return False


class _Terminal(io.StringIO):
    def isatty(self) -> bool:
        return True


def test_render_progress_in_a_log_prints_a_line_every_10_s_with_the_time_left() -> None:
    """Stumble 4: nothing was printed for minutes when the output was not a terminal."""
    t = [100.0]
    log = _Log()
    bar = video.Progress(480, "fig2.mp4", log, clock=lambda: t[0])
    for done in range(1, 481):  # 16 frames a second for 30 s
        t[0] += 0.0625
        bar.update(done)
    bar.close()
    lines = log.getvalue().splitlines()
    assert len(lines) == 3, lines  # at 10, 20 and 30 s
    assert lines[0] == "fig2.mp4:  33% (160/480 frames), 16.0 fps, about 20 s left"
    assert "about 10 s left" in lines[1] and "100%" in lines[2]


def test_short_renders_stay_quiet_in_a_log_and_a_terminal_gets_an_estimate() -> None:
    t = [0.0]
    log = _Log()
    bar = video.Progress(30, "x.gif", log, clock=lambda: t[0])
    for done in range(1, 31):
        t[0] += 0.1
        bar.update(done)
    assert log.getvalue() == ""
    term = _Terminal()
    bar = video.Progress(3000, "x.mp4", term, clock=lambda: t[0])
    for done in range(1, 3001):
        t[0] += 0.0625
        bar.update(done)
    bar.close()
    assert "about 2 min 55 s left" in term.getvalue() and term.getvalue().endswith("\n")


def test_the_demo_says_each_step_at_once_into_a_pipe(tmp_path: FilePath) -> None:
    """Stumble 4: print() into a pipe was held back until the demo ended. The
    README's short demo (0.1 lap, small videos) in a process whose stdout is a
    pipe: its first line arrives while it still works."""
    from test_readme_commands import SHORT_DEMO

    proc = subprocess.Popen(
        [sys.executable, "-c", SHORT_DEMO], cwd=tmp_path, text=True,
        stdout=subprocess.PIPE, stderr=subprocess.DEVNULL,
    )  # fmt: skip
    try:
        assert proc.stdout is not None
        first = proc.stdout.readline()
        assert first.startswith("walking one lap of Fig. 2 into quadwalk-demo/")
        assert proc.poll() is None  # said at once, not at the end
        rest = proc.stdout.read().splitlines()
    finally:
        if proc.poll() is None:
            proc.kill()
        proc.wait()
    assert proc.returncode == 0
    assert any(line.startswith("rendering fig2.mp4") for line in rest)
    assert rest[-1].startswith("demo finished in")


SQUARE = {
    "circles": [{"center": c, "radius": 1.0} for c in ([0, 0], [6, 0], [6, 6], [0, 6])],
    "tangents": ["external"] * 4,
    "closed": True,
}


def test_loops_from_the_wrong_first_sense_are_named_with_the_fix(
    tmp_path: FilePath, capsys: pytest.CaptureFixture[str]
) -> None:
    """Stumble 8: circles listed counter-clockwise with the default clockwise first
    sense loop 270° round every circle, with no hint."""
    graph = path_graph_from_dict(SQUARE)
    (warning,) = sense_warnings(graph)
    assert warning.startswith("A1 270°, A3 270°, A5 270°, A7 270° sweep more than a half-turn")
    assert "first_sense 'ccw'" in warning and "would avoid them" in warning
    assert sense_warnings(path_graph_from_dict(SQUARE | {"first_sense": "ccw"})) == []
    for name in ("fig2", "figure8", "open"):
        assert sense_warnings(load_path_graph(ROOT / "examples" / f"{name}.json")) == [], name
    f = tmp_path / "square.json"
    f.write_text(json.dumps(SQUARE))
    assert main(["path", str(f)]) == 0
    assert f"warning: {warning}" in capsys.readouterr().out.splitlines()
    assert main(["path", str(f), "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["warnings"] == [warning]


def test_walking_a_looping_graph_warns_on_stderr(
    tmp_path: FilePath, capsys: pytest.CaptureFixture[str]
) -> None:
    f = tmp_path / "square.json"
    f.write_text(json.dumps(SQUARE))
    assert main(["walk", str(f), "-o", str(tmp_path / "w.npz"), "--fps", "20"]) == 0
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 1 and err[0].startswith("warning: A1 270°") and "'ccw'" in err[0]


def test_the_walked_path_is_built_once_from_the_animation(fig2_lap: Animation) -> None:
    """One of each: metrics, glTF, renderer and plots read ``Animation.path``."""
    import dataclasses

    from quadwalk.metrics import path_of

    path = fig2_lap.path
    assert path is fig2_lap.path and path_of(fig2_lap) is path
    assert fig2_lap.path_graph == load_path_graph(ROOT / "examples" / "fig2.json")
    assert math.isclose(path.total_length, 62.571, abs_tol=1e-3)
    bare = dataclasses.replace(fig2_lap, path_json="")
    assert bare.path is None and bare.path_graph is None


def test_render_seconds_cuts_a_gif_short(
    fig2_lap: Animation, tmp_path: FilePath, capsys: pytest.CaptureFixture[str]
) -> None:
    from PIL import Image

    from quadwalk.animation import save_animation

    npz = tmp_path / "walk.npz"
    save_animation(fig2_lap, npz)
    out = tmp_path / "walk.gif"
    assert main(["render", str(npz), "-o", str(out), "--seconds", "1", "--size", "160x90"]) == 0
    with Image.open(out) as im:
        assert im.size == (160, 90) and im.n_frames == 16  # 0 .. 1 s at 15 fps
    assert main(["render", str(npz), "-o", str(tmp_path / "x.gif"), "--seconds", "0"]) == 2
    assert "--seconds must be a number > 0, got 0" in capsys.readouterr().err
