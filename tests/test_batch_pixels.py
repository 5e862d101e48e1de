"""Renders for learning from pixels: 2D joint labels, visibility and cameras per frame."""

from __future__ import annotations

import json

import numpy as np
import pytest

from quadwalk.batch.pixels import extrinsics, intrinsics, labels, project, render_labelled
from quadwalk.batch.run import run_batch
from quadwalk.batch.spec import parse_spec
from quadwalk.render.gl import FrameCamera, look_at, perspective


def camera(eye, target, fov=np.pi / 2) -> FrameCamera:
    return FrameCamera(np.array(eye, float), np.array(target, float), np.array([0.0, 0, 1]),
                       fov, 0.05, 100.0)  # fmt: skip


def test_known_points_project_where_a_pinhole_puts_them() -> None:
    cam = camera([0, 0, 1], [1, 0, 1])  # looking along +x: right is -y, down is -z
    K, E = intrinsics(cam, (200, 100)), extrinsics(cam)
    assert K[0, 0] == pytest.approx(50.0) and K[1, 1] == pytest.approx(50.0)
    uv, z = project(np.array([[2, 0, 1], [2, -1, 1], [2, 0, 2], [4, 1, 0]]), K, E)
    np.testing.assert_allclose(z, [2, 2, 2, 4])
    np.testing.assert_allclose(uv, [[100, 50], [125, 50], [100, 25], [87.5, 62.5]])


def test_projection_agrees_with_the_renderers_own_matrices() -> None:
    rng = np.random.default_rng(0)
    cam = camera([3, -4, 2], [0.5, 0.2, 0.3], fov=np.radians(38))
    W, H = 640, 360
    P = rng.uniform(-1, 1, (50, 3)) + np.array([0.5, 0.2, 0.3])
    uv, _ = project(P, intrinsics(cam, (W, H)), extrinsics(cam))
    clip = (perspective(cam.fov, W / H, cam.near, cam.far) @ look_at(cam.eye, cam.target, cam.up)
            @ np.c_[P, np.ones(50)].T).T  # fmt: skip
    ndc = clip[:, :2] / clip[:, 3:]
    np.testing.assert_allclose(uv[:, 0], (ndc[:, 0] + 1) / 2 * W, atol=1e-9)
    np.testing.assert_allclose(uv[:, 1], (1 - ndc[:, 1]) / 2 * H, atol=1e-9)


@pytest.fixture(scope="module")
def anim():
    from quadwalk.animate import walk
    from quadwalk.path import load_path_graph
    from quadwalk.path.io import example_file

    return walk(load_path_graph(example_file("fig2")), speed=1.2, fps=30)


def test_joints_behind_the_camera_are_not_visible(anim) -> None:
    k = 300
    root = anim.root_position[k]
    # A camera 0.5 m in front of the dog's centre looking away from it, at hip height.
    ahead = anim.world_matrices[k, 0, :, 0]
    cam = camera(root + 0.5 * ahead + [0, 0, 0.4], root + 3 * ahead + [0, 0, 0.4])
    lab = labels(anim, np.array([k]), [cam], (320, 240), None)
    names = list(lab["joint_names"])
    behind = lab["depth"][0] < 0
    assert behind[names.index("pelvis")] and behind[names.index("tail4")]
    assert not lab["visible"][0][behind].any() and not lab["in_frame"][0][behind].any()


def warm(img: np.ndarray) -> np.ndarray:
    """The dog's pixels, coat and darker paws alike: red clearly above blue (the ground,
    its shadows, the sky and the path are grey or blue)."""
    x = img.astype(int)
    return x[..., 0] > x[..., 2] + 15


def test_visible_joints_land_on_the_dog_and_far_legs_are_hidden(anim) -> None:
    from scipy.ndimage import binary_dilation

    frames = np.array([100, 400, 700])
    images, lab = render_labelled(anim, frames, (640, 480), "follow")
    names = list(lab["joint_names"])
    assert lab["joints_2d"].shape == (3, len(names), 2) and lab["world_to_camera"].shape == (
        3,
        4,
        4,
    )
    for n, img in enumerate(images):
        # Paw joints sit on the soles, at the ground: a few pixels below the paw's colour.
        paw = np.char.endswith(np.asarray(names), "_paw")
        # (a paw over the blue path line may miss the warm pixels: 3 of 4 must hit).
        for joints, grow, share in ((~paw & ~np.isin(names, ["root"]), 3, 1.0), (paw, 8, 0.75)):
            dog = binary_dilation(warm(img), iterations=grow)
            vis = lab["visible"][n] & joints
            u, v = lab["joints_2d"][n][vis].astype(int).T
            assert dog[v, u].mean() >= share, np.array(names)[vis][~dog[v, u]]
        assert (lab["visible"][n] <= lab["in_frame"][n]).all()
    # The follow camera looks from the dog's left: its right shoulder is behind the chest.
    assert not lab["visible"][:, names.index("RF_scapula")].any()
    assert lab["visible"][:, names.index("LF_paw")].all()


def test_a_batch_with_renders_writes_frames_and_labels(tmp_path) -> None:
    spec = parse_spec({"count": 1, "seed": 4, "fps": [15], "laps": 1, "paths": {"example": 1},
                       "render": {"width": 160, "height": 120, "every": 40}})  # fmt: skip
    run_batch(spec, tmp_path / "set", workers=1, progress=False)
    (item,) = json.loads((tmp_path / "set" / "manifest.json").read_text())["items"]
    files = item["render"]["files"]
    with np.load(tmp_path / "set" / item["render"]["dir"] / "labels.npz") as z:
        frames = z["frame"]
        assert z["joints_2d"].shape == (len(frames), 31, 2) and z["K"].shape == (3, 3)
        assert z["visible"].any() and int(z["width"]) == 160
    assert frames.tolist() == list(range(0, item["frames"], 40))
    assert [f.rsplit("/", 1)[1] for f in files] == [f"frame-{k:06d}.png" for k in frames] + [
        "labels.npz"
    ]
    from PIL import Image

    assert Image.open(tmp_path / "set" / files[0]).size == (160, 120)


def test_mp4_renders_under_two_workers_match_their_labels(tmp_path) -> None:
    import imageio_ffmpeg

    render = {"width": 96, "height": 64, "every": 30, "format": "mp4"}
    doc = {"count": 2, "seed": 4, "shard_size": 1, "fps": [15], "laps": 1, "render": render}
    spec = parse_spec(doc | {"paths": {"example": 1}})
    run_batch(spec, tmp_path / "set", workers=2, progress=False)
    items = json.loads((tmp_path / "set" / "manifest.json").read_text())["items"]
    for item in items:
        d = tmp_path / "set" / item["render"]["dir"]
        gen = imageio_ffmpeg.read_frames(str(d / "frames.mp4"))
        meta = next(gen)
        assert meta["codec"] == "h264" and tuple(meta["size"]) == (96, 64)
        with np.load(d / "labels.npz") as z:
            assert sum(1 for _ in gen) == len(z["frame"]) == len(range(0, item["frames"], 30))
