"""BVH export, read back with an independent reader (bvhio)."""

from __future__ import annotations

from pathlib import Path as FilePath

import bvhio
import numpy as np
import pytest

from anim_fixtures import fig2_json, synthetic_animation
from quadwalk.animate import walk
from quadwalk.animation import Animation
from quadwalk.errors import InputError
from quadwalk.export.bvh import export_bvh
from quadwalk.path import parse_path_graph


@pytest.fixture(scope="module", params=["synthetic", "walk"])
def anim(request: pytest.FixtureRequest) -> Animation:
    if request.param == "synthetic":
        return synthetic_animation(90, fps=60.0)
    return walk(parse_path_graph(fig2_json()), fps=30.0, laps=0.1)


def _to_z_up(p: np.ndarray, up: str) -> np.ndarray:
    return p if up == "z" else np.stack([p[..., 0], -p[..., 2], p[..., 1]], axis=-1)


@pytest.mark.parametrize(("units", "up"), [("m", "z"), ("cm", "y"), ("cm", "z"), ("m", "y")])
def test_world_joint_positions_read_back_by_bvhio(
    anim: Animation, tmp_path: FilePath, units: str, up: str
) -> None:
    out = tmp_path / "dog.bvh"
    export_bvh(anim, out, units=units, up=up)
    scale = 100.0 if units == "cm" else 1.0
    root = bvhio.readAsHierarchy(str(out))
    joints = {j.Name: j for j, _, _ in root.layout()}
    assert set(anim.skeleton.names) <= set(joints)
    got = np.zeros((anim.n_frames, len(anim.skeleton), 3))
    for f in range(anim.n_frames):
        root.loadPose(f, recursive=True)
        for i, name in enumerate(anim.skeleton.names):
            got[f, i] = joints[name].PositionWorld
    err = np.linalg.norm(_to_z_up(got / scale, up) - anim.joint_position, axis=-1)
    assert err.max() < 1e-3, f"worst joint error {err.max() * 1000:.3f} mm"


def test_header_and_motion_layout(anim: Animation, tmp_path: FilePath) -> None:
    out = tmp_path / "dog.bvh"
    export_bvh(anim, out)
    bvh = bvhio.readAsBvh(str(out))
    assert bvh.FrameCount == anim.n_frames
    assert bvh.FrameTime == pytest.approx(1.0 / anim.fps, rel=1e-6)
    text = out.read_text()
    J = len(anim.skeleton)
    assert text.count("CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation") == 1
    assert text.count("CHANNELS 3 Zrotation Xrotation Yrotation") == J - 1
    leaves = J - len(set(anim.skeleton.parents.tolist()) - {-1})
    assert text.count("End Site") == leaves
    motion = text.split("Frame Time:")[1].strip().splitlines()[1:]
    assert len(motion) == anim.n_frames
    assert all(len(row.split()) == 6 + 3 * (J - 1) for row in motion)
    # offsets are the skeleton's, in metres
    i = text.index("JOINT LF_radius")
    off = [float(x) for x in text[i:].split("OFFSET")[1].split("\n")[0].split()]
    np.testing.assert_allclose(off, anim.skeleton.offsets[anim.skeleton.index("LF_radius")])


def test_angles_are_unwrapped(anim: Animation, tmp_path: FilePath) -> None:
    out = tmp_path / "dog.bvh"
    export_bvh(anim, out)
    rows = out.read_text().split("Frame Time:")[1].strip().splitlines()[1:]
    m = np.array([[float(x) for x in r.split()] for r in rows])
    assert np.abs(np.diff(m[:, 3:], axis=0)).max() < 90.0


def test_bad_options_and_atomicity(anim: Animation, tmp_path: FilePath) -> None:
    out = tmp_path / "dog.bvh"
    out.write_text("old")
    with pytest.raises(InputError, match="units"):
        export_bvh(anim, out, units="mm")
    with pytest.raises(InputError, match="up"):
        export_bvh(anim, out, up="x")
    with pytest.raises(InputError):
        export_bvh(anim, tmp_path / "nope" / "dog.bvh")
    assert out.read_text() == "old"
    assert [p.name for p in tmp_path.iterdir()] == ["dog.bvh"]
