"""The add-on zip (``quadwalk blender-addon``), without Blender.

Blender itself installs and runs it in tests/test_blender_addon.py.
"""

from __future__ import annotations

import tomllib
import zipfile
from pathlib import Path as FilePath

import pytest

from quadwalk.blender import ADDON_PACKAGE, write_addon
from quadwalk.cli import main
from quadwalk.errors import InputError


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
    for module in ("__init__.py", "rig/__init__.py", "blender/keys.py", "path/graph.py"):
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
