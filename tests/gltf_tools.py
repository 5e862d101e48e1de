"""Helpers for the export tests: the node tools in tests/js and an independent GLB reader.

The GLB reader decodes the file with pygltflib and numpy only and does its own
forward kinematics with scipy's rotations, so the tests check what the file
says, not what quadwalk holds in memory.
"""

from __future__ import annotations

import json
import shutil
import subprocess
from pathlib import Path as FilePath
from typing import Any

import numpy as np
import pygltflib
from scipy.spatial.transform import Rotation

JS_DIR = FilePath(__file__).resolve().parent / "js"

_DTYPES = {5126: np.float32, 5125: np.uint32, 5123: np.uint16, 5121: np.uint8}
_WIDTH = {"SCALAR": 1, "VEC2": 2, "VEC3": 3, "VEC4": 4, "MAT4": 16}


def ensure_node_modules() -> FilePath:
    """Install tests/js's pinned npm packages (gltf-validator, three) if absent.

    Fails (never skips) with a clear message when node or npm is missing.
    """
    for tool in ("node", "npm"):
        if shutil.which(tool) is None:
            raise RuntimeError(
                f"{tool} is required for the glTF tests (apt-get install nodejs npm)"
            )
    mods = JS_DIR / "node_modules"
    if not (mods / "three").is_dir() or not (mods / "gltf-validator").is_dir():
        subprocess.run(
            ["npm", "ci", "--no-audit", "--no-fund", "--loglevel=error"],
            cwd=JS_DIR,
            check=True,
            timeout=600,
        )
    return mods


def run_node(script: str, *args: str) -> Any:
    """Run ``node tests/js/SCRIPT ARGS...`` and parse its JSON output."""
    r = subprocess.run(
        ["node", str(JS_DIR / script), *args],
        capture_output=True,
        text=True,
        timeout=300,
        check=False,
    )
    assert r.returncode == 0, f"node {script} failed:\n{r.stderr}"
    return json.loads(r.stdout)


class GLB:
    """A .glb file read back: the document and its accessors as numpy arrays."""

    def __init__(self, file: str | FilePath) -> None:
        self.doc = pygltflib.GLTF2().load_binary(str(file))
        self.blob = self.doc.binary_blob()

    def accessor(self, i: int) -> np.ndarray:
        acc = self.doc.accessors[i]
        view = self.doc.bufferViews[acc.bufferView]
        dtype = np.dtype(_DTYPES[acc.componentType])
        w = _WIDTH[acc.type]
        start = (view.byteOffset or 0) + (acc.byteOffset or 0)
        assert view.byteStride in (None, 0, w * dtype.itemsize)
        a = np.frombuffer(self.blob, dtype=dtype, count=acc.count * w, offset=start)
        return a.reshape(acc.count, w) if w > 1 else a

    def node_index(self, name: str) -> int:
        return [n.name for n in self.doc.nodes].index(name)

    def parents(self) -> np.ndarray:
        p = np.full(len(self.doc.nodes), -1)
        for i, n in enumerate(self.doc.nodes):
            for c in n.children or []:
                p[c] = i
        return p

    def animated_world(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """World rotation and position of every node on every sampled frame.

        Returns
        -------
        times : array, shape (F,)
        R : array, shape (F, N, 3, 3)
        P : array, shape (F, N, 3)
            In the file's own (Y-up) frame.
        """
        anim = self.doc.animations[0]
        times = self.accessor(anim.samplers[0].input).astype(float)
        F, N = len(times), len(self.doc.nodes)
        t = np.zeros((F, N, 3))
        q = np.zeros((F, N, 4))
        for i, n in enumerate(self.doc.nodes):
            t[:, i] = n.translation or [0.0, 0.0, 0.0]
            q[:, i] = n.rotation or [0.0, 0.0, 0.0, 1.0]
        for ch in anim.channels:
            s = anim.samplers[ch.sampler]
            assert s.interpolation == "LINEAR"
            np.testing.assert_array_equal(self.accessor(s.input), times)
            out = self.accessor(s.output).astype(float)
            if ch.target.path == "translation":
                t[:, ch.target.node] = out
            elif ch.target.path == "rotation":
                q[:, ch.target.node] = out
            else:
                raise AssertionError(f"unexpected channel {ch.target.path}")
        local = Rotation.from_quat(q.reshape(-1, 4)).as_matrix().reshape(F, N, 3, 3)
        R = np.zeros_like(local)
        P = np.zeros_like(t)
        parents = self.parents()
        done = np.zeros(N, bool)
        order = []
        while not done.all():  # parents before children, whatever the node order
            for i in np.flatnonzero(~done):
                if parents[i] < 0 or done[parents[i]]:
                    order.append(i)
                    done[i] = True
        for i in order:
            p = parents[i]
            if p < 0:
                R[:, i], P[:, i] = local[:, i], t[:, i]
            else:
                R[:, i] = R[:, p] @ local[:, i]
                P[:, i] = P[:, p] + np.einsum("fab,fb->fa", R[:, p], t[:, i])
        return times, R, P


def y_up_to_z_up(v: np.ndarray) -> np.ndarray:
    """glTF (x, y, z) Y-up to quadwalk Z-up: (x, -z, y)."""
    v = np.asarray(v, dtype=float)
    return np.stack([v[..., 0], -v[..., 2], v[..., 1]], axis=-1)
