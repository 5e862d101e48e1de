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

from blender_tools import ROOT, build_rig, require_bpy, run_blender, session_rig_dir
from quadwalk.blender import write_addon
from quadwalk.path import build_path, load_path_graph

FIG2 = ROOT / "examples" / "fig2.json"
GAIT, FPS, LAPS = "walk", 30, 0.25

#: (install mode, armature, speed m/s): Rigify's wolf meta-rig made in Blender, and the
#: dachshund test rig as Blender's glTF importer brings it in (its bones re-oriented).
CASES = {"wolf": ("extension", "wolf", 0.6), "dachshund": ("legacy", "dachshund", 0.5)}


@pytest.fixture(scope="module")
def addon_zip(tmp_path_factory: pytest.TempPathFactory) -> FilePath:
    require_bpy()
    return write_addon(tmp_path_factory.mktemp("addon") / "quadwalk_blender.zip")


def _bake(
    zip_path: FilePath, tmp: FilePath, mode: str, kind: str, speed: float, hide: str = ""
) -> dict[str, np.ndarray]:
    user = tmp / "blender-user"
    user.mkdir()
    out = tmp / "baked.npz"
    env = {"BLENDER_USER_RESOURCES": str(user), "QUADWALK_TEST_HIDE": hide}
    old = {k: os.environ.get(k) for k in env}
    os.environ.update(env)
    try:
        run_blender(
            "addon_bake.py", zip_path, mode, FIG2, out, kind, speed, GAIT, FPS, LAPS, timeout=600
        )
    finally:
        for k, v in old.items():
            if v is None:
                del os.environ[k]
            else:
                os.environ[k] = v
    with np.load(out) as z:
        return {k: z[k] for k in z.files}


@pytest.fixture(scope="module", params=list(CASES))
def baked(
    request: pytest.FixtureRequest, addon_zip: FilePath, tmp_path_factory: pytest.TempPathFactory
) -> dict[str, np.ndarray]:
    mode, kind, speed = CASES[request.param]
    if kind != "wolf":
        kind = str(build_rig(kind, session_rig_dir(tmp_path_factory)).glb)
    out = _bake(addon_zip, tmp_path_factory.mktemp("bake"), mode, kind, speed)
    out["speed"] = np.array(speed)
    return out


def _stance_runs(contact: np.ndarray) -> list[slice]:
    """Maximal runs of True in a (F,) bool array, as slices."""
    edges = np.flatnonzero(np.diff(np.concatenate([[0], contact.astype(int), [0]])))
    return [slice(a, b) for a, b in zip(edges[::2], edges[1::2], strict=True)]


def _legs(baked: dict[str, np.ndarray]) -> list[list[str]]:
    """Each leg's bones, top to foot, by the armature's parents (LF RF LH RH)."""
    names = list(baked["names"])
    parents = {}
    for b, p in zip(names, baked["parents"], strict=True):
        parents[b] = names[p] if p >= 0 else None
    legs = []
    for top, foot in zip(baked["tops"], baked["feet"], strict=True):
        chain = [str(foot)]
        while chain[-1] != top:
            chain.append(parents[chain[-1]])
        legs.append(chain[::-1])
    return legs


def test_the_operator_bakes_one_action_with_curves_for_every_leg_bone(
    baked: dict[str, np.ndarray],
) -> None:
    assert list(baked["result"]) == ["FINISHED"], str(baked["report"])
    assert list(baked["actions"]) == ["quadwalk"]
    curves = set(baked["curves"])
    F = len(baked["frames"])
    assert F > 2 * FPS
    legs = _legs(baked)
    assert all(len(leg) >= 3 for leg in legs)
    for leg in legs:
        for bone in leg[:-1]:  # the foot bone keeps its attitude: it may turn or not
            for i in range(4):
                assert f'pose.bones["{bone}"].rotation_quaternion[{i}]' in curves
    root = str(baked["names"][list(baked["parents"]).index(-1)])
    assert {f'pose.bones["{root}"].location[{i}]' for i in range(3)} <= curves
    # one key per frame on every curve, no frame-by-frame keyframe_insert leftovers
    assert set(baked["keys"]) == {F}
    assert float(baked["seconds"]) < 120
    # the quadwalk the zip carries, not the one on this process's path
    assert "/quadwalk_blender/vendor/quadwalk/" in str(baked["quadwalk_file"])


def test_stance_feet_stay_planted_in_blenders_evaluation(baked: dict[str, np.ndarray]) -> None:
    names = list(baked["names"])
    contact = baked["contact"]
    F = len(baked["frames"])
    assert contact.shape == (F, 4)
    worst = []
    for k, foot in enumerate(baked["feet"]):
        # the contact point (quadwalk.rig: the head of the leg's last bone) as Blender poses it
        b = names.index(foot)
        head = baked["pose_world"][:, b, :3, 3]
        # and the bone's tail (the toe's tip on the ground), carried: M(f) · M_rest⁻¹ · p_rest
        local = np.linalg.solve(baked["rest_world"][b], np.append(baked["tails_rest"][b], 1.0))
        tip = (baked["pose_world"][:, b] @ local)[:, :3]
        runs = [r for r in _stance_runs(contact[:, k]) if r.stop - r.start >= 3]
        assert len(runs) >= 5, f"{foot}: {len(runs)} stance phases"
        for r in runs:
            for q in (head, tip):
                worst.append(np.linalg.norm(q[r] - q[r][0], axis=1).max())
        # and the foot moves between stances: a walk, not a stand
        assert np.ptp(tip[:, :2], axis=0).max() > 2.0
    assert max(worst) <= 1e-3, f"stance slide {max(worst) * 1e3:.3f} mm"


def test_the_body_moves_along_the_path(baked: dict[str, np.ndarray]) -> None:
    names = list(baked["names"])
    tops = [names.index(t) for t in baked["tops"]]
    # the body: the mean of the four leg roots (shoulder and hip joints), in Blender's world
    # as it is: the path's own (x, y), though the armature faces -Y (Blender's front view)
    top = baked["pose_world"][:, tops][..., :3, 3]
    body = top.mean(axis=1)
    path = build_path(load_path_graph(FIG2))
    s, dist = path.nearest(body[:, :2])
    assert dist.max() < 0.05, f"body off the path by {dist.max():.3f} m"
    np.testing.assert_allclose(path.evaluate(s).position, body[:, :2], atol=0.05)
    # the baked root bone rides the path too, and the rig sets off along the path's heading
    root = list(baked["parents"]).index(-1)
    assert path.nearest(baked["pose_world"][:, root, :2, 3])[1].max() < 0.15
    fwd = top[0, :2, :2].mean(axis=0) - top[0, 2:, :2].mean(axis=0)
    off = np.angle(np.exp(1j * (np.arctan2(fwd[1], fwd[0]) - path.evaluate(s[:1]).heading[0])))
    assert abs(np.degrees(off)) < 5.0, f"sets off {np.degrees(off):.1f} degrees off the path"
    walked = np.ptp(np.unwrap(s, period=path.total_length))
    speed = float(baked["speed"])
    assert walked == pytest.approx(speed * (len(baked["frames"]) - 1) / FPS, rel=0.05)


@pytest.mark.parametrize("mode", ["legacy"])
def test_a_legacy_install_with_a_three_legged_armature_reports_and_bakes_nothing(
    addon_zip: FilePath, tmp_path: FilePath, mode: str
) -> None:
    out = _bake(addon_zip, tmp_path, mode, "wolf-three-legs", 0.6)
    assert list(out["result"]) == ["CANCELLED"]
    report = str(out["report"])
    assert "\n" not in report.strip() and report.startswith("Error: wolf: ")
    assert "right fore leg (RF)" in report
    assert len(out["actions"]) == 0 and len(out["curves"]) == 0


def test_a_blender_without_pygltflib_is_told_which_module_to_add(
    addon_zip: FilePath, tmp_path: FilePath
) -> None:
    out = _bake(addon_zip, tmp_path, "extension", "wolf", 0.6, hide="pygltflib")
    assert list(out["result"]) == ["CANCELLED"]
    report = str(out["report"]).strip()
    assert "\n" not in report and "'pygltflib'" in report and "--wheel" in report
    assert len(out["actions"]) == 0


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
