"""Blender for the tests: build test rigs, import files and read Blender's own evaluation.

Every Blender job runs in a subprocess (``python tests/blender_scripts/X.py``
with the venv's ``bpy`` module), so Blender's global state and any crash stay
out of pytest; results come back as .json / .npz files. A missing ``bpy`` is
a failure with the install hint, never a skip.

Frames. Blender's world is Z up, metres; a Rigify meta-rig faces −Y. glTF is
Y up: Blender's exporter writes ``(x, y, z)`` as ``(x, z, −y)`` and its importer
undoes it, so a point read from an imported file is in the same Blender world
frame as the rig that was exported. quadwalk's world is Z up too and its glTF
writer uses the same axis change, so a path point ``(x, y)`` of quadwalk lies
at ``(x, y, 0)`` in Blender.
"""

from __future__ import annotations

import hashlib
import json
import os
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path as FilePath
from typing import Any

import numpy as np

ROOT = FilePath(__file__).resolve().parents[1]
SCRIPTS = FilePath(__file__).resolve().parent / "blender_scripts"

#: Rigs tests/blender_scripts/build_rig.py builds (see its docstring).
RIG_KINDS = ("wolf", "horse", "dachshund", "bones", "wolf-three-legs")


def require_bpy() -> None:
    """Fail (never skip) with the install hint when the bpy module is missing."""
    r = subprocess.run(
        [sys.executable, "-c", "import bpy"], capture_output=True, text=True, check=False
    )
    if r.returncode != 0:
        raise RuntimeError(
            "the Blender tests need the bpy module (pip install 'bpy>=4.2' on Python 3.11): "
            + r.stderr.strip().splitlines()[-1]
        )


def run_blender(script: str, *args: str | os.PathLike[str], timeout: float = 300) -> str:
    """Run ``python tests/blender_scripts/SCRIPT ARGS...``; its stdout, or fail with stderr."""
    env = dict(os.environ)
    # The scripts that import quadwalk get this tree's, not an installed one.
    env["PYTHONPATH"] = os.pathsep.join([str(ROOT / "src"), env.get("PYTHONPATH", "")])
    r = subprocess.run(
        [sys.executable, str(SCRIPTS / script), *map(str, args)],
        capture_output=True,
        text=True,
        timeout=timeout,
        check=False,
        env=env,
    )
    if r.returncode != 0:
        tail = "\n".join((r.stdout + r.stderr).strip().splitlines()[-30:])
        raise AssertionError(f"blender script {script} failed ({r.returncode}):\n{tail}")
    return r.stdout


@dataclass(frozen=True)
class BuiltRig:
    """A test rig as built in Blender: the exported .glb and what Blender held.

    ``names`` (B,), ``parents`` (B,) names or None, ``heads``/``tails`` (B, 3)
    armature space = Blender world (the armature object is at the origin),
    metres; ``mesh_vertices`` (V, 3) the skin's rest vertices;
    ``mesh_triangles`` its triangle count; ``seconds`` the build time.
    """

    kind: str
    glb: FilePath
    names: tuple[str, ...]
    parents: tuple[str | None, ...]
    heads: np.ndarray
    tails: np.ndarray
    height: float
    mesh_vertices: np.ndarray
    mesh_triangles: int
    seconds: float

    def tail_of(self, bone: str) -> np.ndarray:
        return self.tails[self.names.index(bone)]


def _script_hash() -> str:
    h = hashlib.sha256()
    h.update((SCRIPTS / "build_rig.py").read_bytes())
    return h.hexdigest()[:12]


def session_rig_dir(tmp_path_factory: Any) -> FilePath:
    """One folder of built rigs per test session, shared by the test modules."""
    return FilePath(tmp_path_factory.getbasetemp()) / "blender-rigs"


def build_rig(kind: str, directory: FilePath) -> BuiltRig:
    """Build test rig ``kind`` into ``directory`` (reused when the builder is unchanged)."""
    directory.mkdir(parents=True, exist_ok=True)
    stem = directory / f"{kind}-{_script_hash()}"
    glb, info = stem.with_suffix(".glb"), stem.with_suffix(".json")
    if not (glb.is_file() and info.is_file()):
        run_blender("build_rig.py", kind, glb, info)
    d = json.loads(info.read_text())
    return BuiltRig(
        kind=kind,
        glb=glb,
        names=tuple(d["names"]),
        parents=tuple(d["parents"]),
        heads=np.array(d["heads"]),
        tails=np.array(d["tails"]),
        height=float(d["height"]),
        mesh_vertices=np.array(d["mesh_vertices"]),
        mesh_triangles=int(d["mesh_triangles"]),
        seconds=float(d["seconds"]),
    )


@dataclass(frozen=True)
class Evaluated:
    """Blender's evaluation of an imported .glb (see evaluate_glb.py for every array)."""

    data: dict[str, np.ndarray]

    def __getitem__(self, key: str) -> np.ndarray:
        return self.data[key]

    @property
    def names(self) -> list[str]:
        return [str(n) for n in self.data["names"]]

    def carried(self, bone: str, rest_point: np.ndarray) -> np.ndarray:
        """Where a point fixed to ``bone`` is at every frame, (F, 3) world metres.

        ``rest_point`` (3,) is the point in the world at rest; it moves with the
        bone's world matrix: ``M(f) · M_rest⁻¹ · p``. This holds whatever axes
        the importer gave the bone, since its rest matrix cancels them.
        """
        sel = [str(s) for s in self.data["selected"]]
        M = self.data["pose_world"][:, sel.index(bone)]
        R = self.data["rest_world"][self.names.index(bone)]
        local = np.linalg.solve(R, np.append(rest_point, 1.0))
        return (M @ local)[:, :3]

    def head(self, bone: str) -> np.ndarray:
        """The world position of ``bone``'s head at every frame, (F, 3)."""
        return self.data["heads"][:, self.names.index(bone)]


def evaluate_glb(
    glb: FilePath,
    out: FilePath,
    fps: float,
    bones: tuple[str, ...] = (),
    mesh_frames: tuple[int, ...] = (),
) -> Evaluated:
    """Import ``glb`` in a fresh Blender, step every frame of its clip, return the arrays."""
    run_blender(
        "evaluate_glb.py",
        glb,
        out,
        repr(float(fps)),
        ",".join(bones),
        ",".join(map(str, mesh_frames)),
    )
    with np.load(out) as z:
        return Evaluated({k: z[k] for k in z.files})


def gltf_to_blender(p: np.ndarray) -> np.ndarray:
    """glTF Y-up points (..., 3) in Blender's Z-up world: (x, y, z) -> (x, −z, y)."""
    p = np.asarray(p, dtype=float)
    return np.stack([p[..., 0], -p[..., 2], p[..., 1]], axis=-1)
