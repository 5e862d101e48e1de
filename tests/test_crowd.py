"""`quadwalk crowd`: several dogs in one scene, one valid glTF of all of them, one video,
and the closest approach between dogs."""

from __future__ import annotations

import json
from pathlib import Path as FilePath

import imageio_ffmpeg
import numpy as np
import pytest

from gltf_tools import GLB, ensure_node_modules, run_node, y_up_to_z_up
from quadwalk.batch.crowd import load_scene, parse_scene, walk_crowd, write_crowd
from quadwalk.cli import main
from quadwalk.errors import InputError

#: Two dogs on one loop (fig2), the second 6 m ahead; a third trots a figure eight.
SCENE = {
    "name": "test crowd",
    "fps": 15,
    "dogs": [
        {"graph": "fig2", "speed": 1.2},
        {"graph": "fig2", "speed": 1.2, "size": 0.8, "start": 6.0},
        {"graph": "figure8", "speed": 2.0, "gait": "trot", "delay": 1.0, "laps": 0.3},
    ],
}


@pytest.fixture(scope="module")
def crowd():
    return walk_crowd(parse_scene(SCENE))


@pytest.fixture(scope="module")
def glb(crowd, tmp_path_factory) -> FilePath:
    out = tmp_path_factory.mktemp("crowd") / "crowd.glb"
    write_crowd(crowd, out)
    return out


def test_every_dog_walks_on_the_scene_frames(crowd) -> None:
    a, b, c = crowd.anims
    assert a.n_frames == b.n_frames == c.n_frames
    np.testing.assert_allclose(a.time, np.arange(a.n_frames) / 15)
    # The second dog is at 6 m at time 0, already walking; the third stands 1 s first.
    assert b.s[0] == pytest.approx(6.0, abs=1.2 / 15 + 1e-9) and b.speed[0] > 1.0
    assert np.all(c.speed[:15] == 0) and np.all(c.s[:16] == c.s[0]) and c.speed[16] > 0
    assert b.skeleton.size == 0.8
    # The shorter walks hold their last pose to the end of the longest.
    assert c.s[-1] == c.s[-2]


def test_closest_approach_is_the_least_distance_of_any_two_dogs(crowd) -> None:
    c = crowd.closest
    best = (np.inf, None, None)
    for i in range(3):
        for j in range(i + 1, 3):
            for k in range(crowd.n_frames):  # the slow, obvious way
                d = np.hypot(
                    *(crowd.anims[i].root_position[k, :2] - crowd.anims[j].root_position[k, :2])
                )
                if d < best[0]:
                    best = (d, (i, j), k)
    assert c.distance == pytest.approx(best[0], abs=1e-12)
    assert c.dogs == best[1] and c.frame == best[2] and c.time == pytest.approx(best[2] / 15)
    assert 0 < c.distance < 6.0


def test_one_glb_with_every_dog_passes_the_khronos_validator(crowd, glb) -> None:
    ensure_node_modules()
    report = run_node("validate.mjs", str(glb))
    issues = report["issues"]
    assert issues["numErrors"] == 0, json.dumps(issues["messages"][:10], indent=1)
    assert issues["numWarnings"] == 0, json.dumps(issues["messages"][:10], indent=1)
    assert report["info"]["hasSkins"] and report["info"]["animationCount"] == 1
    f = GLB(glb)
    names = [n.name for n in f.doc.nodes]
    J = len(crowd.anims[0].skeleton)
    for d in range(3):
        ours = [n for n in names if n.startswith(f"dog{d}_")]
        assert len(ours) == J + 2  # joints, the skinned mesh, the path
        assert f"dog{d}_root" in ours or f"dog{d}_{crowd.anims[d].skeleton.names[0]}" in ours
    assert len(f.doc.skins) == 3 and len(f.doc.animations) == 1
    # Each dog's root track in the file is that dog's, read back independently.
    (clip,) = f.doc.animations
    for d, anim in enumerate(crowd.anims):
        root = f.node_index(f"dog{d}_{anim.skeleton.names[0]}")
        (ch,) = [
            c for c in clip.channels if c.target.node == root and c.target.path == "translation"
        ]
        t = y_up_to_z_up(f.accessor(clip.samplers[ch.sampler].output))
        np.testing.assert_allclose(t, anim.root_position, atol=1e-5)
    extras = f.doc.scenes[0].extras["closest_approach"]
    assert extras["distance_m"] == pytest.approx(crowd.closest.distance)


def coat(img: np.ndarray) -> np.ndarray:
    x = img.astype(int)
    return (x[..., 0] > x[..., 1] + 12) & (x[..., 1] > x[..., 2] + 25) & (x[..., 0] > 90)


def test_cli_writes_the_glb_a_video_and_a_still_of_all_dogs(tmp_path, capsys) -> None:
    scene = tmp_path / "scene.json"
    small = SCENE | {"dogs": [d | {"laps": 0.1} for d in SCENE["dogs"]]}
    scene.write_text(json.dumps(small))
    outs = [tmp_path / "c.glb", tmp_path / "c.mp4", tmp_path / "c.png"]
    argv = ["crowd", str(scene), "--size", "320x240", "--fps", "5"]
    code = main([*argv, *(x for o in outs for x in ("-o", str(o)))])
    out = capsys.readouterr().out
    assert code == 0 and all(o.is_file() for o in outs)
    assert "closest approach:" in out and " m between dog" in out
    gen = imageio_ffmpeg.read_frames(str(outs[1]))
    meta = next(gen)
    assert meta["codec"] == "h264" and tuple(meta["size"]) == (320, 240)
    frames = [np.frombuffer(f, np.uint8).reshape(240, 320, 3) for f in gen]
    crowd = walk_crowd(load_scene(scene))
    assert len(frames) == int(np.floor((crowd.n_frames - 1) / 15 * 5 + 1e-9)) + 1
    from PIL import Image

    still = np.asarray(Image.open(outs[2]).convert("RGB"))
    # Three dogs: the coat's pixels fall in three separate blobs.
    from scipy import ndimage

    labels, _ = ndimage.label(ndimage.binary_dilation(coat(still), iterations=3))
    sizes = np.bincount(labels.ravel())[1:]
    assert (sizes > 10).sum() >= 3, sizes


@pytest.mark.parametrize(
    ("doc", "message"),
    [
        ({"dogs": []}, "scene.dogs: must be a list of 1..50 dogs"),
        (
            {"dogs": [{"graph": "fig2", "sped": 1}]},
            "scene.dogs[0].sped: unknown key (did you mean 'speed'?)",
        ),
        ({"dogs": [{"speed": 1}]}, "scene.dogs[0].graph: is required"),
        ({"dogs": [{"graph": "fig2", "size": 0}]}, "scene.dogs[0].size: must be a number 0.05..20"),
        ({"dogs": [{"graph": "nowhere.json"}]}, "nowhere.json: no such file"),
        ({"dogs": [{"graph": "fig2"}], "fsp": 3}, "scene.fsp: unknown key (did you mean 'fps'?)"),
    ],
)
def test_a_bad_scene_is_refused_naming_the_key(doc, message) -> None:
    with pytest.raises(InputError) as e:
        parse_scene(doc)
    assert message in str(e.value)


def test_cli_bad_scene_one_line_exit_2_and_nothing_written(tmp_path, capsys) -> None:
    scene = tmp_path / "scene.json"
    scene.write_text(json.dumps({"dogs": [{"graph": "fig2", "gait": "hop"}]}))
    code = main(["crowd", str(scene), "-o", str(tmp_path / "c.glb")])
    err = capsys.readouterr().err
    assert code == 2 and len(err.strip().splitlines()) == 1 and "scene.dogs[0].gait" in err
    assert list(tmp_path.iterdir()) == [scene]


def test_cli_bad_output_refused_before_any_work(tmp_path, capsys) -> None:
    code = main(["crowd", "fig2-missing.json", "-o", str(tmp_path / "c.glb"),
                 "-o", str(tmp_path / "c.txt")])  # fmt: skip
    err = capsys.readouterr().err
    assert code == 2 and "c.txt: unknown output format '.txt'" in err
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("mode", ["fixed", "follow", "top"])
def test_every_dog_is_in_view_of_every_crowd_camera(crowd, mode) -> None:
    from quadwalk.batch.crowd import crowd_camera
    from quadwalk.batch.pixels import extrinsics, intrinsics, project
    from quadwalk.render.gl import FrameCamera

    tr = crowd_camera(crowd, mode)
    W, H = 640, 360
    for k in range(0, crowd.n_frames, 10):
        cam = FrameCamera(tr.eye[k], tr.target[k], tr.up, tr.fov, 0.05, tr.far)
        roots = np.array([a.root_position[k] for a in crowd.anims])
        uv, z = project(roots, intrinsics(cam, (W, H)), extrinsics(cam))
        assert (z > 0).all()
        assert ((uv >= 0) & (uv < [W, H])).all(), (mode, k, uv)
