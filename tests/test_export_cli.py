"""``quadwalk export ANIM.npz -o OUT.glb|OUT.bvh``: outputs and one-line errors."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path as FilePath

import pytest

from anim_fixtures import synthetic_animation
from quadwalk.animation import save_animation
from quadwalk.cli import main


@pytest.fixture(scope="module")
def npz(tmp_path_factory: pytest.TempPathFactory) -> FilePath:
    f = tmp_path_factory.mktemp("anim") / "walk.npz"
    save_animation(synthetic_animation(40, fps=30.0), f)
    return f


def _one_line_error(capsys: pytest.CaptureFixture[str], code: int) -> str:
    err = capsys.readouterr().err
    assert code == 2
    assert err.startswith("quadwalk: error: ") and err.count("\n") == 1, err
    return err


@pytest.mark.parametrize("name", ["dog.glb", "dog.bvh", "DOG.GLB"])
def test_writes_each_format(
    npz: FilePath, tmp_path: FilePath, name: str, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / name
    assert main(["export", str(npz), "-o", str(out)]) == 0
    head = out.read_bytes()[:9]
    assert head[:4] == b"glTF" if name.lower().endswith(".glb") else head == b"HIERARCHY"
    assert str(out) in capsys.readouterr().out
    assert [p.name for p in tmp_path.iterdir()] == [name]


def test_bvh_units(npz: FilePath, tmp_path: FilePath) -> None:
    m, cm = tmp_path / "m.bvh", tmp_path / "cm.bvh"
    assert main(["export", str(npz), "-o", str(m)]) == 0
    assert main(["export", str(npz), "-o", str(cm), "--units", "cm", "--up", "y"]) == 0
    off_m = m.read_text().split("OFFSET")[2].split()[:3]
    off_cm = cm.read_text().split("OFFSET")[2].split()[:3]
    assert float(off_m[2]) * 100 == pytest.approx(float(off_cm[1]))  # spine_mid height, z -> y


@pytest.mark.parametrize(
    ("out", "why"),
    [
        ("dog.fbx", "unknown output type"),
        ("dog", "unknown output type"),
        ("missing/dog.glb", "does not exist"),
        ("afile/dog.bvh", "does not exist"),
    ],
)
def test_bad_outputs(
    npz: FilePath, tmp_path: FilePath, out: str, why: str, capsys: pytest.CaptureFixture[str]
) -> None:
    (tmp_path / "afile").write_text("x")
    before = sorted(tmp_path.rglob("*"))
    err = _one_line_error(capsys, main(["export", str(npz), "-o", str(tmp_path / out)]))
    assert why in err
    assert sorted(tmp_path.rglob("*")) == before


def test_glb_rejects_bvh_options(
    npz: FilePath, tmp_path: FilePath, capsys: pytest.CaptureFixture[str]
) -> None:
    err = _one_line_error(
        capsys, main(["export", str(npz), "-o", str(tmp_path / "a.glb"), "--units", "cm"])
    )
    assert "metres" in err
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("content", [b"", b"not a zip at all", b"PK\x03\x04garbage"])
@pytest.mark.parametrize("ext", [".glb", ".bvh"])
def test_corrupt_npz_leaves_existing_output_alone(
    tmp_path: FilePath, content: bytes, ext: str, capsys: pytest.CaptureFixture[str]
) -> None:
    bad = tmp_path / "bad.npz"
    bad.write_bytes(content)
    out = tmp_path / f"dog{ext}"
    out.write_bytes(b"previous")
    _one_line_error(capsys, main(["export", str(bad), "-o", str(out)]))
    assert out.read_bytes() == b"previous"
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(["bad.npz", f"dog{ext}"])


def test_missing_npz(tmp_path: FilePath, capsys: pytest.CaptureFixture[str]) -> None:
    err = _one_line_error(
        capsys, main(["export", str(tmp_path / "nope.npz"), "-o", str(tmp_path / "a.glb")])
    )
    assert "no such file" in err
    assert list(tmp_path.iterdir()) == []


def test_console_script_end_to_end(npz: FilePath, tmp_path: FilePath) -> None:
    out = tmp_path / "dog.glb"
    r = subprocess.run(
        [sys.executable, "-m", "quadwalk.cli", "export", str(npz), "-o", str(out)],
        capture_output=True,
        text=True,
        check=False,
    )
    assert r.returncode == 0, r.stderr
    assert out.stat().st_size > 100_000
