"""Blender pose keys (quadwalk.blender.keys) and the add-on zip, without Blender.

The keys are checked against Blender's own pose formula written out here:
armature-space pose ``P = P_parent · (M_parent⁻¹ · M) · T(loc) · R(quat)``.
"""

from __future__ import annotations

import tomllib
import zipfile
from pathlib import Path as FilePath

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from quadwalk.blender import ADDON_PACKAGE, write_addon
from quadwalk.blender.keys import pose_keys
from quadwalk.cli import main
from quadwalk.errors import InputError


def _random_rig(rng: np.random.Generator, B: int) -> tuple[np.ndarray, np.ndarray]:
    parents = np.array([-1] + [int(rng.integers(0, b)) for b in range(1, B)])
    M = np.tile(np.eye(4), (B, 1, 1))
    M[:, :3, :3] = Rotation.random(B, random_state=rng).as_matrix()
    M[:, :3, 3] = rng.normal(size=(B, 3))
    return M, parents


def _blender_pose(M, parents, wxyz, loc, root):
    """Armature-space pose matrices (F, B, 4, 4) as Blender computes them."""
    F, B = wxyz.shape[:2]
    basis = np.tile(np.eye(4), (F, B, 1, 1))
    basis[..., :3, :3] = (
        Rotation.from_quat(np.roll(wxyz, -1, axis=-1).reshape(-1, 4))
        .as_matrix()
        .reshape(F, B, 3, 3)
    )
    basis[:, root, :3, 3] = loc
    P = np.empty((F, B, 4, 4))
    for b in range(B):  # parents come first; a loop over bones, not frames
        rest = M[b] if parents[b] < 0 else np.linalg.solve(M[parents[b]], M[b])
        P[:, b] = rest @ basis[:, b] if parents[b] < 0 else P[:, parents[b]] @ rest @ basis[:, b]
    return P


def test_pose_keys_reproduce_the_motion_through_blenders_pose_formula() -> None:
    rng = np.random.default_rng(7)
    B, F = 9, 25
    M, parents = _random_rig(rng, B)
    q = Rotation.random(F * B, random_state=rng).as_quat().reshape(F, B, 4)
    t = rng.normal(size=(F, 3))
    wxyz, loc = pose_keys(M, parents, q, t, root=0)
    P = _blender_pose(M, parents, wxyz, loc, 0)
    # the motion's own forward kinematics: local rotations in the rest frames
    local = np.tile(np.eye(4), (F, B, 1, 1))
    local[..., :3, :3] = Rotation.from_quat(q.reshape(-1, 4)).as_matrix().reshape(F, B, 3, 3)
    for b in range(B):
        off = M[b, :3, 3] if parents[b] < 0 else np.linalg.solve(M[parents[b]], M[b])[:3, 3]
        local[:, b, :3, 3] = t if b == 0 else off
    expect = np.empty_like(local)
    for b in range(B):
        expect[:, b] = local[:, b] if parents[b] < 0 else expect[:, parents[b]] @ local[:, b]
    np.testing.assert_allclose(P, expect, atol=1e-9)


def test_pose_keys_are_identity_at_rest_and_sign_continuous() -> None:
    rng = np.random.default_rng(3)
    B, F = 5, 40
    M, parents = _random_rig(rng, B)
    rest_local = M.copy()
    rest_local[1:] = np.linalg.solve(M[parents[1:]], M[1:])
    q_rest = Rotation.from_matrix(rest_local[:, :3, :3]).as_quat()
    # the rest pose with alternating quaternion signs (the same rotations)
    q = np.tile(q_rest, (F, 1, 1)) * np.where(np.arange(F) % 2, -1.0, 1.0)[:, None, None]
    wxyz, loc = pose_keys(M, parents, q, np.tile(M[0, :3, 3], (F, 1)), root=0)
    np.testing.assert_allclose(wxyz, np.tile([1.0, 0, 0, 0], (F, B, 1)), atol=1e-12)
    np.testing.assert_allclose(loc, 0.0, atol=1e-12)


def test_the_addon_zip_holds_the_addon_the_manifest_and_quadwalk(tmp_path: FilePath) -> None:
    out = tmp_path / "qb.zip"
    assert main(["blender-addon", "-o", str(out)]) == 0
    with zipfile.ZipFile(out) as z:
        names = set(z.namelist())
        manifest = tomllib.loads(z.read(f"{ADDON_PACKAGE}/blender_manifest.toml").decode())
        init = z.read(f"{ADDON_PACKAGE}/__init__.py").decode()
    assert manifest["id"] == ADDON_PACKAGE and manifest["type"] == "add-on"
    assert manifest["blender_version_min"] == "4.2.0" and "wheels" not in manifest
    assert "bl_info" in init and "def register()" in init
    vendor = f"{ADDON_PACKAGE}/vendor/quadwalk/"
    for module in ("__init__.py", "blender/keys.py", "path/graph.py"):
        assert vendor + module in names
    assert vendor + "examples/fig2.json" in names
    assert not any("__pycache__" in n or "/static/" in n for n in names)


def test_the_addon_zip_lists_bundled_wheels_in_its_manifest(tmp_path: FilePath) -> None:
    wheel = tmp_path / "scipy-1.0-cp311-cp311-manylinux_2_28_x86_64.whl"
    with zipfile.ZipFile(wheel, "w") as z:
        z.writestr("scipy/__init__.py", "")
    out = write_addon(tmp_path / "qb.zip", [wheel])
    with zipfile.ZipFile(out) as z:
        manifest = tomllib.loads(z.read(f"{ADDON_PACKAGE}/blender_manifest.toml").decode())
        assert f"{ADDON_PACKAGE}/wheels/{wheel.name}" in z.namelist()
    assert manifest["wheels"] == [f"./wheels/{wheel.name}"]


def test_the_addon_writer_refuses_a_wrong_suffix_and_writes_nothing(
    tmp_path: FilePath, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "qb.tar"
    assert main(["blender-addon", "-o", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and ".zip" in err
    assert list(tmp_path.iterdir()) == []
    with pytest.raises(InputError, match=r"not a \.whl"):
        write_addon(tmp_path / "qb.zip", [tmp_path / "missing.whl"])
    assert list(tmp_path.iterdir()) == []
