"""Rendered frames, videos and the render/plot/demo command line."""

from __future__ import annotations

import os
from pathlib import Path as FilePath

import imageio_ffmpeg
import numpy as np
import pytest
from PIL import Image

from quadwalk.animate import walk
from quadwalk.animation import Animation, save_animation
from quadwalk.cli import main
from quadwalk.export.mesh import dog_mesh, skin_vertices
from quadwalk.path import load_path_graph
from quadwalk.render import gl, video
from render_fixtures import FIG2

SIZE = (320, 180)


@pytest.fixture(scope="module")
def anim() -> Animation:
    """About 2.5 s of the real walk on Fig. 2 at 30 fps."""
    return walk(load_path_graph(FIG2), fps=30.0, laps=0.04)


@pytest.fixture(scope="module")
def npz(anim: Animation, tmp_path_factory: pytest.TempPathFactory) -> FilePath:
    f = tmp_path_factory.mktemp("anim") / "walk.npz"
    save_animation(anim, f)
    return f


@pytest.fixture(scope="module")
def frame(anim: Animation) -> np.ndarray:
    with gl.Renderer(anim, SIZE, "follow") as r:
        return r.render(anim.n_frames // 2)


def coat_mask(img: np.ndarray) -> np.ndarray:
    """Pixels of the dog's tan coat: red > green > blue clearly."""
    x = img.astype(int)
    r, g, b = x[..., 0], x[..., 1], x[..., 2]
    return (r > g + 12) & (g > b + 25) & (r > 90)


def test_frame_is_not_blank_and_has_the_scene(frame: np.ndarray) -> None:
    assert frame.shape == (SIZE[1], SIZE[0], 3) and frame.dtype == np.uint8
    assert frame.std() > 10
    top = frame[:3].reshape(-1, 3).mean(0)
    assert top[2] > top[0]  # sky at the top
    assert len(np.unique(frame.reshape(-1, 3), axis=0)) > 200


def test_dog_is_in_the_middle_with_the_follow_camera(frame: np.ndarray) -> None:
    h, w = frame.shape[:2]
    centre = coat_mask(frame[h // 4 : 3 * h // 4, w // 4 : 3 * w // 4])
    assert centre.mean() > 0.05
    # and little coat colour near the edges
    left, right = coat_mask(frame[:, : w // 8]), coat_mask(frame[:, -w // 8 :])
    assert left.mean() < 0.01 and right.mean() < 0.01


@pytest.mark.parametrize("camera", gl.CAMERAS)
def test_every_camera_renders(anim: Animation, camera: str) -> None:
    with gl.Renderer(anim, (160, 96), camera) as r:
        img = r.render(0)
    assert img.std() > 5


def test_msaa_and_fxaa_agree_roughly(anim: Animation, frame: np.ndarray) -> None:
    msaa = gl.render_frame(anim, anim.n_frames // 2, SIZE, "follow", samples=4)
    assert np.abs(msaa.astype(int) - frame.astype(int)).mean() < 6


def test_cpu_skinning_matches_the_mesh_module(anim: Animation) -> None:
    mesh = dog_mesh(anim.skeleton)
    skin = gl.Skin.from_mesh(mesh)
    for k in (0, anim.n_frames - 1):
        ours = skin.skin(gl.bone_matrices(anim, k))[:, :3]
        ref = skin_vertices(mesh, anim, [k])[0]
        assert np.abs(ours - ref).max() < 1e-4


def test_pipelined_frames_equal_single_renders(anim: Animation) -> None:
    with gl.Renderer(anim, (160, 96), "follow") as r:
        piped = list(r.frames([3, 9, 20]))
        single = [r.render(k) for k in (3, 9, 20)]
    for a, b in zip(piped, single, strict=True):
        assert np.array_equal(a, b)


def test_mp4_is_h264_yuv420p_and_decodes(anim: Animation, tmp_path: FilePath) -> None:
    out = tmp_path / "walk.mp4"
    res = video.render_video(anim, out, size=SIZE, fps=15, progress=False)
    gen = imageio_ffmpeg.read_frames(str(out))
    meta = next(gen)
    assert meta["codec"] == "h264"
    assert meta["pix_fmt"].startswith("yuv420p")
    assert tuple(meta["size"]) == SIZE
    frames = [np.frombuffer(f, np.uint8).reshape(SIZE[1], SIZE[0], 3) for f in gen]
    assert len(frames) == res.frames == len(video.frame_indices(anim, 15))
    assert frames[len(frames) // 2].std() > 10


def test_gif_is_readable_and_real_time(anim: Animation, tmp_path: FilePath) -> None:
    out = tmp_path / "walk.gif"
    res = video.render_video(anim, out, size=(160, 90), fps=10, progress=False)
    with Image.open(out) as im:
        assert im.format == "GIF" and im.size == (160, 90)
        assert im.n_frames == res.frames
        total = 0
        for i in range(im.n_frames):
            im.seek(i)
            total += im.info["duration"]
    assert total == pytest.approx(res.frames / 10 * 1000, abs=10)


def test_two_videos_in_one_pass(anim: Animation, tmp_path: FilePath) -> None:
    specs = [
        video.VideoSpec(tmp_path / "a.mp4", (320, 180), 30.0),
        video.VideoSpec(tmp_path / "a.gif", (160, 90), 15.0),
    ]
    rm, rg = video.render_videos(anim, specs, progress=False)
    assert rm.frames == len(video.frame_indices(anim, 30))
    assert rg.frames == len(video.frame_indices(anim, 15))
    assert (tmp_path / "a.mp4").stat().st_size > 0 and (tmp_path / "a.gif").stat().st_size > 0


def test_gif_at_15_fps_keeps_real_time(anim: Animation, tmp_path: FilePath) -> None:
    out = tmp_path / "walk.gif"
    res = video.render_video(anim, out, size=(160, 90), fps=15, progress=False)
    with Image.open(out) as im:
        delays = []
        for i in range(im.n_frames):
            im.seek(i)
            delays.append(im.info["duration"])
    assert len(delays) == res.frames and all(d % 10 == 0 for d in delays)
    assert sum(delays) == pytest.approx(res.frames / 15 * 1000, abs=10)


def test_failed_render_leaves_no_file_and_keeps_the_old_one(
    anim: Animation, tmp_path: FilePath, monkeypatch: pytest.MonkeyPatch
) -> None:
    out = tmp_path / "walk.mp4"
    out.write_bytes(b"old")
    calls = {"n": 0}
    real = gl.Renderer.render

    def boom(self: gl.Renderer, k: int) -> np.ndarray:
        calls["n"] += 1
        if calls["n"] > 5:
            raise KeyboardInterrupt
        return real(self, k)

    monkeypatch.setattr(gl.Renderer, "render", boom)
    monkeypatch.setattr(gl.Renderer, "frames", lambda self, ks: (self.render(k) for k in ks))
    with pytest.raises(KeyboardInterrupt):
        video.render_video(anim, out, size=SIZE, progress=False)
    assert out.read_bytes() == b"old"
    assert sorted(os.listdir(tmp_path)) == ["walk.mp4"]
    (tmp_path / "walk.mp4").unlink()
    with pytest.raises(KeyboardInterrupt):
        video.render_video(anim, tmp_path / "new.gif", size=SIZE, progress=False)
    assert os.listdir(tmp_path) == []


def test_cli_render_png_mp4_and_from_json(npz: FilePath, tmp_path: FilePath) -> None:
    png = tmp_path / "f.png"
    assert main(["render", str(npz), "-o", str(png), "--size", "320x180", "--frame", "10"]) == 0
    with Image.open(png) as im:
        assert im.size == (320, 180)
    mp4 = tmp_path / "f.mp4"
    assert main(["render", str(npz), "-o", str(mp4), "--size", "160x90", "--camera", "top"]) == 0
    assert mp4.stat().st_size > 1000
    json_png = tmp_path / "j.png"
    assert main(["render", str(FIG2), "-o", str(json_png), "--size", "160x90"]) == 0
    assert json_png.exists()


@pytest.mark.parametrize(
    "args, message",
    [
        (["-o", "{tmp}/x.avi"], "unknown output format"),
        (["-o", "/nonexistent-dir/x.mp4"], "does not exist"),
        (["-o", "{tmp}/x.mp4", "--size", "big"], "--size"),
        (["-o", "{tmp}/x.mp4", "--size", "321x180"], "even"),
        (["-o", "{tmp}/x.png", "--frame", "100000"], "out of range"),
        (["-o", "{tmp}/x.mp4", "--fps", "0"], "--fps"),
    ],
)
def test_cli_render_errors_are_one_line_exit_2(
    npz: FilePath,
    tmp_path: FilePath,
    capsys: pytest.CaptureFixture[str],
    args: list[str],
    message: str,
) -> None:
    args = [a.replace("{tmp}", str(tmp_path)) for a in args]
    assert main(["render", str(npz), *args]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and message in err
    assert os.listdir(tmp_path) == []


def test_cli_render_corrupt_npz(tmp_path: FilePath, capsys: pytest.CaptureFixture[str]) -> None:
    bad = tmp_path / "bad.npz"
    bad.write_bytes(b"PK\x03\x04 not really a zip")
    assert main(["render", str(bad), "-o", str(tmp_path / "x.mp4")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "bad.npz" in err
    assert sorted(os.listdir(tmp_path)) == ["bad.npz"]


def test_cli_render_unwritable_directory(
    npz: FilePath, tmp_path: FilePath, capsys: pytest.CaptureFixture[str]
) -> None:
    if os.geteuid() == 0:
        # root ignores permission bits: a path through a regular file fails for everyone
        out = npz / "x.png"
    else:
        d = tmp_path / "ro"
        d.mkdir()
        d.chmod(0o500)
        out = d / "x.png"
    assert main(["render", str(npz), "-o", str(out), "--size", "160x90"]) == 2
    assert capsys.readouterr().err.count("\n") == 1
