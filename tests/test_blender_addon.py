"""The Blender add-on, installed from its zip into a fresh headless Blender, bakes a walk.

Each case runs tests/blender_scripts/addon_bake.py in a subprocess with its
own empty Blender user folder (``BLENDER_USER_RESOURCES``), so nothing touches
the user's Blender: install the zip, enable it, create Rigify's wolf
meta-rig, run ``quadwalk.bake_walk`` from the panel's settings, and read back
Blender's evaluation of the Action.
"""

from __future__ import annotations

import os
import subprocess
import sys
import zipfile
from pathlib import Path as FilePath

import numpy as np
import pytest

from blender_tools import ROOT, require_bpy, run_blender
from quadwalk.blender import write_addon
from quadwalk.path import build_path, load_path_graph
from quadwalk.rig.skeleton import frame_rotation

FIG2 = ROOT / "examples" / "fig2.json"
SPEED, GAIT, FPS, LAPS = 0.6, "walk", 30, 0.25

#: The wolf meta-rig's leg chains, top to bottom, LF RF LH RH.
LEGS = (
    ("front_thigh.L", "front_shin.L", "front_foot.L", "front_toe.L"),
    ("front_thigh.R", "front_shin.R", "front_foot.R", "front_toe.R"),
    ("thigh.L", "shin.L", "foot.L", "toe.L"),
    ("thigh.R", "shin.R", "foot.R", "toe.R"),
)


@pytest.fixture(scope="module")
def addon_zip(tmp_path_factory: pytest.TempPathFactory) -> FilePath:
    require_bpy()
    return write_addon(tmp_path_factory.mktemp("addon") / "quadwalk_blender.zip")


def _bake(zip_path: FilePath, tmp: FilePath, mode: str, kind: str) -> dict[str, np.ndarray]:
    user = tmp / "blender-user"
    user.mkdir()
    out = tmp / "baked.npz"
    old = os.environ.get("BLENDER_USER_RESOURCES")
    os.environ["BLENDER_USER_RESOURCES"] = str(user)
    try:
        run_blender(
            "addon_bake.py", zip_path, mode, FIG2, out, kind, SPEED, GAIT, FPS, LAPS, timeout=600
        )
    finally:
        if old is None:
            del os.environ["BLENDER_USER_RESOURCES"]
        else:
            os.environ["BLENDER_USER_RESOURCES"] = old
    with np.load(out) as z:
        return {k: z[k] for k in z.files}


@pytest.fixture(scope="module")
def baked(addon_zip: FilePath, tmp_path_factory: pytest.TempPathFactory) -> dict[str, np.ndarray]:
    return _bake(addon_zip, tmp_path_factory.mktemp("bake"), "extension", "wolf")


def _stance_runs(contact: np.ndarray) -> list[slice]:
    """Maximal runs of True in a (F,) bool array, as slices."""
    edges = np.flatnonzero(np.diff(np.concatenate([[0], contact.astype(int), [0]])))
    return [slice(a, b) for a, b in zip(edges[::2], edges[1::2], strict=True)]


def test_the_operator_bakes_one_action_with_curves_for_every_leg_bone(
    baked: dict[str, np.ndarray],
) -> None:
    assert list(baked["result"]) == ["FINISHED"], str(baked["report"])
    assert list(baked["actions"]) == ["quadwalk"]
    curves = set(baked["curves"])
    F = len(baked["frames"])
    assert F > 2 * FPS
    for leg in LEGS:
        for bone in leg[:3]:
            for i in range(4):
                assert f'pose.bones["{bone}"].rotation_quaternion[{i}]' in curves
    assert {f'pose.bones["spine.004"].location[{i}]' for i in range(3)} <= curves
    # one key per frame on every curve, no frame-by-frame keyframe_insert leftovers
    assert set(baked["keys"]) == {F}


def test_stance_feet_stay_planted_in_blenders_evaluation(baked: dict[str, np.ndarray]) -> None:
    names = list(baked["names"])
    contact = baked["contact"]
    F = len(baked["frames"])
    assert contact.shape == (F, 4)
    worst = []
    for k, leg in enumerate(LEGS):
        b = names.index(leg[-1])
        # the contact point (quadwalk.rig: the head of the leg's last bone) as Blender poses it
        tip = baked["pose_world"][:, b, :3, 3]
        runs = [r for r in _stance_runs(contact[:, k]) if r.stop - r.start >= 3]
        assert len(runs) >= 2, f"{leg[-1]}: {len(runs)} stance phases"
        for r in runs:
            seg = tip[r]
            worst.append(np.linalg.norm(seg - seg[0], axis=1).max())
        # and the foot moves between stances: a walk, not a stand
        assert np.ptp(tip[:, :2], axis=0).max() > 0.5
    assert max(worst) <= 1e-3, f"stance slide {max(worst) * 1e3:.3f} mm"


def test_the_root_moves_along_the_path(baked: dict[str, np.ndarray]) -> None:
    names = list(baked["names"])
    hips = [names.index(leg[0]) for leg in LEGS]
    # the body: the mean of the four leg roots (shoulder and hip joints), on the ground, in
    # quadwalk's world: the armature faces -Y (Blender's front view), the walk starts along +x
    body = baked["pose_world"][:, hips][..., :3, 3].mean(axis=1) @ frame_rotation("z", "-y").T
    path = build_path(load_path_graph(FIG2))
    s, dist = path.nearest(body[:, :2])
    assert dist.max() < 0.05, f"body off the path by {dist.max():.3f} m"
    walked = np.ptp(np.unwrap(s, period=path.total_length))
    assert walked == pytest.approx(SPEED * (len(baked["frames"]) - 1) / FPS, rel=0.05)


@pytest.mark.parametrize("mode", ["legacy"])
def test_a_legacy_install_with_a_three_legged_armature_reports_and_bakes_nothing(
    addon_zip: FilePath, tmp_path: FilePath, mode: str
) -> None:
    out = _bake(addon_zip, tmp_path, mode, "wolf-three-legs")
    assert list(out["result"]) == ["CANCELLED"]
    report = str(out["report"])
    assert "\n" not in report.strip() and report.startswith("Error: wolf: ")
    assert "right fore leg (RF)" in report
    assert len(out["actions"]) == 0 and len(out["curves"]) == 0


def test_blenders_extension_validator_accepts_the_zip(tmp_path: FilePath) -> None:
    require_bpy()
    scripts = subprocess.run(
        [sys.executable, "-c", "import bpy; print(bpy.utils.system_resource('SCRIPTS'))"],
        capture_output=True,
        text=True,
        check=True,
    ).stdout.strip()
    tool = FilePath(scripts) / "addons_core" / "bl_pkg" / "cli" / "blender_ext.py"
    wheel = tmp_path / "pygltflib-1.16.3-py3-none-any.whl"
    with zipfile.ZipFile(wheel, "w") as z:
        z.writestr("pygltflib/__init__.py", "")
    for zip_path in (
        write_addon(tmp_path / "plain.zip"),
        write_addon(tmp_path / "wheels.zip", [wheel]),
    ):
        r = subprocess.run(
            [sys.executable, str(tool), "validate", str(zip_path)],
            capture_output=True,
            text=True,
            check=False,
        )
        assert r.returncode == 0 and "Success" in r.stdout, r.stdout + r.stderr
