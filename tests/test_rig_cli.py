"""``quadwalk walk FILE --rig RIG.glb``: outputs valid for the Khronos validator and three.js,
.npz and .bvh of the rig's bones, refusals in one line with nothing written."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from gltf_tools import ensure_node_modules, run_node
from quadwalk.animation import load_animation
from quadwalk.cli import main
from quadwalk.rig import drive, find_chains, read_rig
from rig_fixtures import build_rig, cat_bones
from test_rig import FIG2, file_fk


def run(capsys: pytest.CaptureFixture[str], *argv: object) -> tuple[int, str, str]:
    code = main([str(a) for a in argv])
    out = capsys.readouterr()
    return code, out.out, out.err


@pytest.fixture(scope="module")
def cat(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return build_rig(tmp_path_factory.mktemp("cli") / "cat.glb", cat_bones())


@pytest.fixture(scope="module")
def walked(cat: Path) -> Path:
    out = cat.with_name("cat_walk.glb")
    assert main(["walk", str(FIG2), "--rig", str(cat), "-o", str(out), "--speed", "0.45",
                 "--gait", "walk", "--fps", "20"]) == 0  # fmt: skip
    return out


def test_glb_valid_and_three_js_plays_it(walked: Path, cat: Path) -> None:
    ensure_node_modules()
    report = run_node("validate.mjs", str(walked))
    issues = report["issues"]
    assert issues["numErrors"] == 0, json.dumps(issues["messages"][:10], indent=1)
    assert issues["numWarnings"] == 0, json.dumps(issues["messages"][:10], indent=1)
    assert report["info"]["animationCount"] == 1
    rig = read_rig(cat)
    chains = find_chains(rig)
    motion = drive(rig, chains, __import__("quadwalk").load_path_graph(FIG2), speed=0.45,
                   gait="walk", fps=20)  # fmt: skip
    frames = [0, 40, 400, len(motion.time) - 1]
    out = run_node("load_three.mjs", str(walked), json.dumps([motion.time[f] for f in frames]))
    (mesh,) = out["skinnedMeshes"]
    assert sorted(mesh["boneNames"]) == sorted(rig.names)
    (clip,) = out["animations"]
    assert clip["name"] == "quadwalk"
    assert abs(clip["duration"] - motion.time[-1]) < 1e-4
    for k, leg in enumerate(chains.legs):
        got = np.array(out["paws"][rig.names[leg.foot]])
        want = motion.foot_target[frames, k]
        assert np.abs(got - want).max() < 1e-4, leg.name


def test_npz_and_bvh_of_the_rigs_bones(
    capsys: pytest.CaptureFixture[str], cat: Path, tmp_path: Path
) -> None:
    npz, bvh = tmp_path / "cat.npz", tmp_path / "cat.bvh"
    for out in (npz, bvh):
        code, text, err = run(capsys, "walk", FIG2, "--rig", cat, "-o", out, "--speed", "0.45",
                              "--gait", "walk", "--fps", "10")  # fmt: skip
        assert code == 0, err
        assert f"wrote {out}" in text
    # The dog-only tools refuse a rig's .npz in one line (no traceback).
    for argv in (("check", npz), ("export", npz, "-o", tmp_path / "dog.glb")):
        code, _, err = run(capsys, *argv)
        assert code == 2 and "this is not quadwalk's dog skeleton" in err, argv
        assert len(err.strip().splitlines()) == 1
    anim = load_animation(npz)
    rig = read_rig(cat)
    chains = find_chains(rig)
    assert anim.skeleton.names == rig.names
    feet = [leg.foot for leg in chains.legs]
    # The Animation's own forward kinematics puts the rig's feet on their targets.
    assert np.abs(anim.joint_position[:, feet] - anim.foot_position).max() < 1e-5
    text = bvh.read_text()
    assert "ROOT pelvis" in text and "JOINT L_hind_paw" in text
    assert f"Frames: {anim.n_frames}" in text
    # An independent BVH reader puts the rig's feet where the plan put them.
    import bvhio

    root = bvhio.readAsHierarchy(str(bvh))
    joints = {j.Name: j for j, _, _ in root.layout()}
    for f in (0, anim.n_frames // 3, anim.n_frames - 1):
        root.loadPose(f, recursive=True)
        for k, leg in enumerate(chains.legs):
            got = np.array(joints[rig.names[leg.foot]].PositionWorld)
            assert np.abs(got - anim.foot_position[f, k]).max() < 1e-3


def test_missing_leg_refused_in_one_line(
    capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    hind = ("L_thigh", "L_shin", "L_metatarsus", "L_hind_paw")
    src = build_rig(tmp_path / "three.glb", [b for b in cat_bones() if b[0] not in hind])
    out = tmp_path / "out.glb"
    code, _, err = run(capsys, "walk", FIG2, "--rig", src, "-o", out)
    assert code == 2
    line = err.strip()
    assert "\n" not in line
    assert f"{src}: cannot find the left hind leg (LH); bones seen: pelvis, spine1," in line
    assert not out.exists() and list(tmp_path.iterdir()) == [src]


def test_too_fast_refused_with_the_rigs_limit(
    capsys: pytest.CaptureFixture[str], cat: Path, tmp_path: Path
) -> None:
    out = tmp_path / "fast.glb"
    code, _, err = run(
        capsys, "walk", FIG2, "--rig", cat, "-o", out, "--speed", "1.6", "--gait", "walk"
    )
    assert code == 2
    assert "is too fast for a walk of" in err and "its fastest walk is 1." in err
    assert len(err.strip().splitlines()) == 1
    assert not out.exists()


def test_rig_map_by_hand(capsys: pytest.CaptureFixture[str], cat: Path, tmp_path: Path) -> None:
    m = tmp_path / "map.json"
    m.write_text(json.dumps({"neck": ["neck1", "neck2"], "tail": []}))
    out = tmp_path / "mapped.glb"
    args = ("--rig", cat, "--rig-map", m, "-o", out, "--speed", "0.4", "--gait", "walk")
    code, _, err = run(capsys, "walk", FIG2, *args, "--fps", "10")
    assert code == 0, err
    names, P = file_fk(out)
    # No tail in the map: the tail rides the pelvis rigidly, its shape never changes.
    t1, t3 = names.index("tail1"), names.index("tail3")
    d = np.linalg.norm(P[:, t3] - P[:, t1], axis=1)
    assert np.ptp(d) < 1e-6
    # The facing axis by hand: the cat faces +Z in its file, as found; -Z turns it round,
    # and its fore legs would be behind its hind legs.
    m.write_text(json.dumps({"forward": "-z"}))
    code, _, err = run(capsys, "walk", FIG2, "--rig", cat, "--rig-map", m, "-o", tmp_path / "b.glb")
    assert code == 2 and "the fore legs are not ahead of the hind legs" in err
    m.write_text(json.dumps({"LF": ["L_scapula", "nope"]}))
    code, _, err = run(capsys, "walk", FIG2, "--rig", cat, "--rig-map", m, "-o", tmp_path / "x.glb")
    assert code == 2 and f"{m}: LF: no bone 'nope' in {cat}" in err
    code, _, err = run(capsys, "walk", FIG2, "--rig-map", m, "-o", tmp_path / "x.npz")
    assert code == 2 and "--rig-map needs --rig" in err


def test_gltf_rig_written_back_as_gltf(
    capsys: pytest.CaptureFixture[str], cat: Path, tmp_path: Path
) -> None:
    import pygltflib

    doc = pygltflib.GLTF2().load(str(cat))
    doc.convert_buffers(pygltflib.BufferFormat.BINFILE)  # buffers as a separate .bin
    src = tmp_path / "cat.gltf"
    doc.save_json(str(src))
    out = tmp_path / "cat_walk.gltf"
    code, _, err = run(capsys, "walk", FIG2, "--rig", src, "-o", out, "--speed", "0.45",
                       "--gait", "walk", "--fps", "10")  # fmt: skip
    assert code == 0, err
    a, b = json.loads(src.read_text()), json.loads(out.read_text())
    for key in set(a) | set(b):
        if key in ("animations", "accessors", "bufferViews", "buffers"):
            continue
        assert a.get(key) == b.get(key), key
    for key in ("accessors", "bufferViews", "buffers"):
        assert b[key][: len(a[key])] == a[key], key  # the .bin and its views untouched
    doc = pygltflib.GLTF2().load(str(out))
    assert len(doc.animations) == 1
    elsewhere = tmp_path / "sub"
    elsewhere.mkdir()
    code, _, err = run(capsys, "walk", FIG2, "--rig", src, "-o", elsewhere / "x.gltf")
    assert code == 2 and "write it beside" in err and not (elsewhere / "x.gltf").exists()


def test_ease_arcs_slows_the_rig_for_its_tight_arcs(
    capsys: pytest.CaptureFixture[str], cat: Path, tmp_path: Path
) -> None:
    out = tmp_path / "eased.glb"
    args = ("walk", FIG2, "--rig", cat, "-o", out, "--speed", "2.2", "--gait", "trot")
    code, _, err = run(capsys, *args, "--fps", "20")
    assert code == 2 and "minimum turning radius" in err and not out.exists()
    code, _, err = run(capsys, *args, "--fps", "20", "--ease-arcs")
    assert code == 0, err
    rig = read_rig(cat)
    chains = find_chains(rig)
    graph = __import__("quadwalk").load_path_graph(FIG2)
    motion = drive(rig, chains, graph, speed=2.2, gait="trot", fps=20, ease_arcs=True)
    speed = motion.plan.timeline.speed
    tight = np.abs(motion.plan.curvature) > 0.9  # the radius-1 m arcs
    assert speed[tight].max() < 0.8 * 2.2 and speed.max() > 0.99 * 2.2
    names, P = file_fk(out)
    feet = [names.index(rig.names[leg.foot]) for leg in chains.legs]
    assert np.abs(P[:, feet] - motion.foot_target).max() < 1e-3
