"""Plots of an animation, and the `quadwalk plot` / `quadwalk demo` commands."""

from __future__ import annotations

import os
from pathlib import Path as FilePath

import numpy as np
import pytest
from PIL import Image

from quadwalk.animate import walk
from quadwalk.animation import Animation, save_animation
from quadwalk.cli import main
from quadwalk.path import load_path_graph
from quadwalk.render import plots
from render_fixtures import FIG2, synthetic_animation


@pytest.fixture(scope="module")
def anim() -> Animation:
    return walk(load_path_graph(FIG2), fps=30.0, laps=0.2)


@pytest.fixture(scope="module")
def npz(anim: Animation, tmp_path_factory: pytest.TempPathFactory) -> FilePath:
    f = tmp_path_factory.mktemp("anim") / "walk.npz"
    save_animation(anim, f)
    return f


@pytest.mark.parametrize("kind", plots.PLOT_KINDS)
@pytest.mark.parametrize("ext", [".png", ".svg"])
def test_every_kind_is_written(anim: Animation, tmp_path: FilePath, kind: str, ext: str) -> None:
    out = tmp_path / f"{kind}{ext}"
    plots.plot_animation(anim, kind, out)
    assert out.stat().st_size > 1000
    if ext == ".png":
        with Image.open(out) as im:
            assert np.asarray(im.convert("L")).std() > 5
    assert os.listdir(tmp_path) == [out.name]


def test_plots_work_on_a_synthetic_animation(tmp_path: FilePath) -> None:
    a = synthetic_animation(seconds=3.0)
    for kind in plots.PLOT_KINDS:
        plots.plot_animation(a, kind, tmp_path / f"{kind}.png")


def test_footholds_are_stance_positions(anim: Animation) -> None:
    fh = plots.footholds(anim)
    assert len(fh) == 4
    for leg, (pos, mid) in enumerate(fh):
        assert len(pos) >= 3
        assert np.all(anim.contact[mid, leg])
        # a planted foot does not move: the mean is where it stood at mid-stance
        assert np.abs(pos - anim.foot_position[mid, leg]).max() < 1e-3


def test_inner_legs_step_shorter_on_arcs(anim: Animation) -> None:
    strides = plots.stride_lengths(anim)
    labels = np.asarray(anim.segment_labels)
    on_arc = {k: labels[seg] for k, (_, seg) in strides.items()}
    # A1 is clockwise (a right turn): the right legs are inside.
    right = np.concatenate([strides[k][0][on_arc[k] == "A1"] for k in ("RF", "RH")])
    left = np.concatenate([strides[k][0][on_arc[k] == "A1"] for k in ("LF", "LH")])
    assert len(right) and len(left)
    assert right.mean() < left.mean()


def test_unknown_kind_and_format(anim: Animation, tmp_path: FilePath) -> None:
    with pytest.raises(ValueError, match="unknown plot kind"):
        plots.plot_animation(anim, "pie", tmp_path / "x.png")
    with pytest.raises(ValueError, match="unknown figure format"):
        plots.plot_animation(anim, "gait", tmp_path / "x.jpg")
    assert os.listdir(tmp_path) == []


def test_cli_plot(npz: FilePath, tmp_path: FilePath, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "gait.svg"
    assert main(["plot", str(npz), "--kind", "gait", "-o", str(out)]) == 0
    assert out.read_text().lstrip().startswith("<?xml")
    assert main(["plot", str(npz), "--kind", "lean", "-o", str(tmp_path / "x.gif")]) == 2
    assert capsys.readouterr().err.count("\n") == 1
    assert main(["plot", str(tmp_path / "missing.npz"), "-o", str(tmp_path / "y.png")]) == 2


def test_demo_writes_everything(
    tmp_path: FilePath, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    """The demo's wiring, on a short walk and small videos (the full demo is
    timed in benchmarks/bench_render.py)."""
    import quadwalk.animate
    import quadwalk.demo

    real_walk = quadwalk.animate.walk
    monkeypatch.setattr(
        quadwalk.animate, "walk", lambda g, **kw: real_walk(g, **(kw | {"laps": 0.03}))
    )
    monkeypatch.setattr(quadwalk.demo, "MP4_SIZE", (320, 180))
    monkeypatch.setattr(quadwalk.demo, "GIF_SIZE", (160, 90))
    out = tmp_path / "demo"
    res = quadwalk.demo.run_demo(out, mp4_size=(320, 180), progress=False, log=lambda s: None)
    names = sorted(p.name for p, _ in res.files)
    assert names == sorted(
        ["fig2.npz", "fig2.glb", "fig2.bvh", "fig2.mp4", "fig2.gif"]
        + [f"{k}.png" for k in plots.PLOT_KINDS]
    )
    assert sorted(os.listdir(out)) == names
    assert "foot slide" in res.report.table()
