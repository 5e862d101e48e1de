"""glTF export: read back independently, Khronos validator, three.js GLTFLoader under node."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path as FilePath

import numpy as np
import pytest

from anim_fixtures import fig2_json, synthetic_animation
from gltf_tools import GLB, ensure_node_modules, run_node, y_up_to_z_up
from quadwalk.animate import walk
from quadwalk.animation import Animation
from quadwalk.errors import InputError
from quadwalk.export.gltf import export_gltf
from quadwalk.export.mesh import dog_mesh, skin_vertices
from quadwalk.path import build_path, parse_path_graph


@pytest.fixture(scope="session")
def node_modules() -> FilePath:
    return ensure_node_modules()


@pytest.fixture(scope="module", params=["synthetic", "walk"])
def anim(request: pytest.FixtureRequest) -> Animation:
    if request.param == "synthetic":
        return synthetic_animation(120, fps=60.0)
    return walk(parse_path_graph(fig2_json()), fps=30.0, laps=0.12)


@pytest.fixture(scope="module")
def glb(anim: Animation, tmp_path_factory: pytest.TempPathFactory) -> FilePath:
    out = tmp_path_factory.mktemp("gltf") / "dog.glb"
    export_gltf(anim, out)
    return out


def test_paws_from_the_files_own_transforms_match_foot_position(
    anim: Animation, glb: FilePath
) -> None:
    """FK of the file's node hierarchy and animation channels puts every paw within 1 mm."""
    f = GLB(glb)
    times, _, P = f.animated_world()
    assert len(times) == anim.n_frames
    np.testing.assert_allclose(times, np.arange(anim.n_frames) / anim.fps, atol=1e-5)
    paws = [f.node_index(f"{leg}_paw") for leg in ("LF", "RF", "LH", "RH")]
    got = y_up_to_z_up(P[:, paws])
    err = np.linalg.norm(got - anim.foot_position, axis=-1)
    assert err.max() < 1e-3, f"worst paw error {err.max() * 1000:.3f} mm"
    # and every joint, not only the paws
    J = len(anim.skeleton)
    names = [n.name for n in f.doc.nodes[:J]]
    assert names == list(anim.skeleton.names)
    err = np.linalg.norm(y_up_to_z_up(P[:, :J]) - anim.joint_position, axis=-1)
    assert err.max() < 1e-3


def test_skin_from_the_file_matches_skin_vertices(anim: Animation, glb: FilePath) -> None:
    """Vertices posed by the file's joints, inverse bind matrices and weights (glTF skinning)."""
    f = GLB(glb)
    _, R, P = f.animated_world()
    skin = f.doc.skins[0]
    J = len(anim.skeleton)
    assert skin.joints == list(range(J))
    ibm = f.accessor(skin.inverseBindMatrices).reshape(J, 4, 4).transpose(0, 2, 1)
    prim = f.doc.meshes[f.doc.nodes[f.node_index("dog")].mesh].primitives[0]
    pos = f.accessor(prim.attributes.POSITION).astype(float)
    jt = f.accessor(prim.attributes.JOINTS_0).astype(int)
    wt = f.accessor(prim.attributes.WEIGHTS_0).astype(float)
    frames = [0, anim.n_frames // 2, anim.n_frames - 1]
    want = skin_vertices(dog_mesh(anim.skeleton), anim, frames)
    for k, fr in enumerate(frames):
        G = np.tile(np.eye(4), (J, 1, 1))
        G[:, :3, :3] = R[fr, :J]
        G[:, :3, 3] = P[fr, :J]
        M = G @ ibm  # joint matrices
        ph = np.c_[pos, np.ones(len(pos))]
        v = np.zeros((len(pos), 3))
        for s in range(4):
            v += wt[:, s, None] * np.einsum("vab,vb->va", M[jt[:, s]], ph)[:, :3]
        err = np.linalg.norm(y_up_to_z_up(v) - want[k], axis=-1)
        assert err.max() < 1e-3


def test_document_structure(anim: Animation, glb: FilePath) -> None:
    f = GLB(glb)
    d = f.doc
    assert d.asset.version == "2.0"
    J = len(anim.skeleton)
    prim = d.meshes[d.nodes[f.node_index("dog")].mesh].primitives[0]
    a = prim.attributes
    for name in ("POSITION", "NORMAL", "COLOR_0", "JOINTS_0", "WEIGHTS_0"):
        assert getattr(a, name) is not None, name
    assert d.accessors[prim.indices].componentType == 5125
    assert d.materials[prim.material].pbrMetallicRoughness.baseColorFactor == [1, 1, 1, 1]
    # rest translations: every non-root joint node carries its skeleton offset
    for j in range(1, J):
        np.testing.assert_allclose(
            y_up_to_z_up(np.array(d.nodes[j].translation)), anim.skeleton.offsets[j], atol=1e-9
        )
    (clip,) = d.animations
    paths = sorted((c.target.node, c.target.path) for c in clip.channels)
    assert paths == sorted([(0, "translation")] + [(j, "rotation") for j in range(J)])


def test_path_line_strip(anim: Animation, glb: FilePath) -> None:
    f = GLB(glb)
    prim = f.doc.meshes[f.doc.nodes[f.node_index("path")].mesh].primitives[0]
    assert prim.mode == 3  # LINE_STRIP
    pts = y_up_to_z_up(f.accessor(prim.attributes.POSITION))
    np.testing.assert_allclose(pts[:, 2], 0.002, atol=1e-6)
    path = build_path(parse_path_graph(anim.path_json))
    s, dist = path.nearest(pts[:, :2])
    assert dist.max() < 1e-4
    assert np.diff(s).max() < 0.03 and len(pts) * 0.02 >= path.total_length


def test_khronos_validator_reports_no_errors(glb: FilePath, node_modules: FilePath) -> None:
    report = run_node("validate.mjs", str(glb))
    issues = report["issues"]
    assert issues["numErrors"] == 0, json.dumps(issues["messages"][:10], indent=1)
    assert issues["numWarnings"] == 0, json.dumps(issues["messages"][:10], indent=1)
    assert report["info"]["hasSkins"] and report["info"]["animationCount"] == 1


def test_three_js_loads_and_plays_it(
    anim: Animation, glb: FilePath, node_modules: FilePath
) -> None:
    J = len(anim.skeleton)
    frames = np.array([0, anim.n_frames // 3, anim.n_frames - 1])
    times = (frames / anim.fps).tolist()
    out = run_node("load_three.mjs", str(glb), json.dumps(times))
    (mesh,) = out["skinnedMeshes"]
    assert mesh["bones"] == J and mesh["boneNames"] == list(anim.skeleton.names)
    assert mesh["triangles"] == dog_mesh(anim.skeleton).n_triangles
    assert {"position", "normal", "color", "skinIndex", "skinWeight"} <= set(mesh["attributes"])
    assert mesh["vertexColors"]
    (clip,) = out["animations"]
    assert clip["tracks"] == J + 1
    assert clip["frames"] == anim.n_frames
    assert clip["duration"] == pytest.approx((anim.n_frames - 1) / anim.fps, abs=1e-4)
    assert out["lines"] and out["lines"][0]["points"] > 100
    # three.js's own playback puts the paws where the animation has them
    for i, leg in enumerate(("LF", "RF", "LH", "RH")):
        got = y_up_to_z_up(np.array(out["paws"][f"{leg}_paw"]))
        np.testing.assert_allclose(got, anim.foot_position[frames, i], atol=1e-3)


def test_export_is_atomic(anim: Animation, tmp_path: FilePath) -> None:
    out = tmp_path / "dog.glb"
    out.write_bytes(b"old")
    with pytest.raises(InputError):
        export_gltf(anim, tmp_path / "missing" / "dog.glb")
    bad = dataclasses.replace(anim, fps=0.0)
    with pytest.raises(InputError):
        export_gltf(bad, out)
    assert out.read_bytes() == b"old"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["dog.glb"]
    export_gltf(anim, out)
    assert out.read_bytes()[:4] == b"glTF"
