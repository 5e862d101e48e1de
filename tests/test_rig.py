"""Driving users' rigs (issue 11): chains by name and by shape, planted feet in the written
file, the body on the path, the file otherwise untouched, the one-line refusals."""

from __future__ import annotations

import json
import struct
from pathlib import Path

import numpy as np
import pygltflib
import pytest
from scipy.spatial import cKDTree
from scipy.spatial.transform import Rotation

import quadwalk
from gltf_tools import GLB, y_up_to_z_up
from quadwalk.errors import InputError
from quadwalk.export.gltf import C as QUADWALK_TO_GLTF
from quadwalk.export.gltf import export_gltf
from quadwalk.path import build_path
from quadwalk.rig import (
    blender_pose,
    drive,
    find_chains,
    read_rig,
    rig_from_rest_matrices,
    world_transforms,
    write_gltf_clip,
)
from quadwalk.rig.chains import split_name
from quadwalk.rig.skeleton import frame_rotation
from quadwalk.walkspec import ReachError
from rig_fixtures import bear_bones, build_rig, cat_bones, horse_bones, rigify_metarig

ROOT = Path(__file__).resolve().parents[1]
FIG2 = ROOT / "examples" / "fig2.json"
SPEED = {"cat": 0.7, "horse": 0.8}


@pytest.fixture(scope="module")
def rigs(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    d = tmp_path_factory.mktemp("rigs")
    return {
        "cat": build_rig(d / "cat.glb", cat_bones(), "+z"),
        "horse": build_rig(d / "horse.glb", horse_bones(), "-z"),
    }


@pytest.fixture(scope="module")
def driven(rigs: dict[str, Path], tmp_path_factory: pytest.TempPathFactory) -> dict:
    out = {}
    graph = quadwalk.load_path_graph(FIG2)
    d = tmp_path_factory.mktemp("out")
    for name, src in rigs.items():
        rig = read_rig(src)
        chains = find_chains(rig)
        motion = drive(rig, chains, graph, speed=SPEED[name], gait="walk", fps=30)
        dst = d / f"{name}_walk.glb"
        write_gltf_clip(src, motion, dst)
        out[name] = (src, dst, rig, chains, motion)
    return out


def _glb_json(file: Path) -> tuple[dict, bytes]:
    data = file.read_bytes()
    n = struct.unpack_from("<I", data, 12)[0]
    doc = json.loads(data[20 : 20 + n])
    off = 20 + n
    m = struct.unpack_from("<I", data, off)[0]
    return doc, data[off + 8 : off + 8 + m]


def _accessor(doc: dict, blob: bytes, i: int) -> np.ndarray:
    a = doc["accessors"][i]
    v = doc["bufferViews"][a["bufferView"]]
    width = {"SCALAR": 1, "VEC3": 3, "VEC4": 4}[a["type"]]
    start = v.get("byteOffset", 0) + a.get("byteOffset", 0)
    arr = np.frombuffer(blob, np.float32, a["count"] * width, start)
    return arr.reshape(a["count"], width) if width > 1 else arr


def file_fk(file: Path, clip: str = "quadwalk") -> tuple[list[str], np.ndarray]:
    """Node names and world positions (F, N, 3) of every node at every key of ``clip``,
    from the file alone (glTF frame)."""
    doc, blob = _glb_json(file)
    nodes = doc["nodes"]
    anim = next(a for a in doc["animations"] if a["name"] == clip)
    time = _accessor(doc, blob, anim["samplers"][0]["input"])
    F, N = len(time), len(nodes)
    T = np.array([n.get("translation", [0, 0, 0]) for n in nodes], float)[None].repeat(F, 0)
    Q = np.array([n.get("rotation", [0, 0, 0, 1]) for n in nodes], float)[None].repeat(F, 0)
    for ch in anim["channels"]:
        out = _accessor(doc, blob, anim["samplers"][ch["sampler"]]["output"])
        (T if ch["target"]["path"] == "translation" else Q)[:, ch["target"]["node"]] = out
    parent = {c: i for i, n in enumerate(nodes) for c in n.get("children", [])}
    R = Rotation.from_quat(Q.reshape(-1, 4)).as_matrix().reshape(F, N, 3, 3)
    WR = np.zeros((F, N, 3, 3))
    WP = np.zeros((F, N, 3))
    done: set[int] = set()

    def visit(i: int) -> None:
        if i in done:
            return
        p = parent.get(i)
        if p is None:
            WR[:, i], WP[:, i] = R[:, i], T[:, i]
        else:
            visit(p)
            WR[:, i] = WR[:, p] @ R[:, i]
            WP[:, i] = WP[:, p] + np.einsum("fij,fj->fi", WR[:, p], T[:, i])
        done.add(i)

    for i in range(N):
        visit(i)
    return [n.get("name", "") for n in nodes], WP


def stance_slide(pos: np.ndarray, contact: np.ndarray) -> float:
    """Largest distance of a stance foot from where its stance began, metres."""
    worst = 0.0
    for leg in range(contact.shape[1]):
        c = contact[:, leg]
        start = None
        for f in range(len(c)):
            if c[f] and start is None:
                start = f
            elif not c[f]:
                start = None
            if start is not None:
                worst = max(worst, float(np.linalg.norm(pos[f, leg] - pos[start, leg])))
    return worst


def test_names_split_in_every_convention() -> None:
    assert split_name("thigh.L") == ("L", "thigh")
    assert split_name("DEF-thigh.L.001") == ("L", "thigh")
    assert split_name("front_foot.R") == ("R", "front_foot")
    assert split_name("L_front_paw") == ("L", "front_paw")
    assert split_name("upperarm_r") == ("R", "upperarm")
    assert split_name("mixamorig:LeftUpLeg") == ("L", "upleg")
    assert split_name("spine.003") == (None, "spine")


def test_chains_by_name_and_by_shape(driven: dict) -> None:
    _, _, rig, chains, _ = driven["cat"]
    named = chains.named(rig)
    assert named["LH"] == ["L_thigh", "L_shin", "L_metatarsus", "L_hind_paw"]
    assert named["RF"][0] == "R_scapula" and named["RF"][-1] == "R_front_paw"
    assert named["spine"] == ["pelvis", "spine1", "spine2", "chest"]
    assert named["neck"] == ["neck1", "neck2", "head"]
    assert named["tail"] == ["tail1", "tail2", "tail3"]
    # The horse's bones are called Bone, Bone.001, ...: its legs come from its shape,
    # left and right from the side of the spine once it faces +x (it faced -Z in the file).
    _, _, rig, chains, _ = driven["horse"]
    pos = rig.rest_positions
    mid = pos[[leg.foot for leg in chains.legs]].mean(axis=0)
    for leg in chains.legs:
        foot = pos[leg.foot] - mid
        assert foot[2] < 0.05
        assert (foot[1] > 0) == (leg.name[0] == "L"), leg
        assert (foot[0] > 0) == (leg.name[1] == "F"), leg
    assert len(chains.legs[0].bones) == 5 and len(chains.legs[2].bones) == 4
    assert len(chains.neck) == 3 and len(chains.tail) == 2


@pytest.mark.parametrize("name", ["cat", "horse"])
def test_stance_feet_planted_in_the_written_file(driven: dict, name: str) -> None:
    _src, dst, rig, chains, motion = driven[name]
    names, P = file_fk(dst)
    feet = [names.index(rig.names[leg.foot]) for leg in chains.legs]
    slide = stance_slide(P[:, feet], motion.contact)
    assert slide <= 1e-3, f"{name}: stance foot slides {slide * 1000:.2f} mm"
    # The file's feet are where the plan put them (file frame), not merely still.
    err = np.abs(P[:, feet] - motion.foot_target).max()
    assert err < 1e-3
    assert motion.contact.mean() > 0.6  # a walk: feet down most of the time


@pytest.mark.parametrize("name", ["cat", "horse"])
def test_body_follows_the_path(driven: dict, name: str) -> None:
    _src, dst, rig, chains, motion = driven[name]
    names, P = file_fk(dst)
    spine = [names.index(rig.names[b]) for b in chains.spine]
    # The file's own world as quadwalk's axes, glTF (x, y, z) -> (x, -z, y): the path must
    # be there as designed, not turned by the way the rig faced at rest.
    q = y_up_to_z_up(P[:, spine])
    # The body leans (eq. 5) about the ground line under it: follow each spine bone
    # down its leaned up axis, Rz(heading) Rx(lean) e_z, to the ground.
    h, lean = motion.plan.heading, motion.plan.lean
    up = np.stack([np.sin(h) * np.sin(lean), -np.cos(h) * np.sin(lean), np.cos(lean)], -1)
    ground = q[..., :2] - (q[..., 2] / up[:, None, 2])[..., None] * up[:, None, :2]
    path = motion.plan.path
    pts = path.evaluate(np.arange(0.0, path.total_length, 0.005)).position
    off, _ = cKDTree(pts).query(ground.reshape(-1, 2))
    assert off.max() < 0.05, f"{name}: spine {off.max():.3f} m off the path"
    centre = ground.mean(axis=1)
    # And it goes round: the body covers the whole figure.
    assert np.ptp(centre[:, 0]) > 5.0


@pytest.fixture(scope="module")
def dog_glb(tmp_path_factory: pytest.TempPathFactory) -> GLB:
    """The default dog round Fig. 2 as its .glb (export.gltf), read back with pygltflib."""
    out = tmp_path_factory.mktemp("dog") / "dog.glb"
    export_gltf(quadwalk.walk(quadwalk.load_path_graph(FIG2), speed=0.7, gait="walk", fps=30), out)
    return GLB(out)


@pytest.mark.parametrize("name", ["cat", "horse"])
def test_the_rig_walks_the_path_where_the_default_dogs_glb_puts_it(
    driven: dict, dog_glb: GLB, name: str
) -> None:
    """The cat faces +Z in its file and the horse -Z: both walk Fig. 2 at the path's own
    (x, y), glTF (x, ., -y), where the dog's .glb draws it, and set off along its heading."""
    _src, dst, rig, chains, motion = driven[name]
    np.testing.assert_allclose(rig.world, QUADWALK_TO_GLTF.T, atol=1e-12)
    path = build_path(quadwalk.load_path_graph(FIG2))
    # The dog's .glb: its path line, glTF -> quadwalk, lies on the graph's own points.
    line = dog_glb.doc.meshes[dog_glb.doc.nodes[dog_glb.node_index("path")].mesh]
    line_pts = y_up_to_z_up(dog_glb.accessor(line.primitives[0].attributes.POSITION))
    assert path.nearest(line_pts[:, :2])[1].max() < 1e-4
    # The rig's .glb by FK of the file alone: spine, root and leg tops, glTF -> quadwalk.
    f = GLB(dst)
    _, _, P = f.animated_world()
    nodes = [n.name for n in f.doc.nodes]
    root = nodes.index(rig.names[int(np.flatnonzero(rig.parents < 0)[0])])
    spine = y_up_to_z_up(P[:, [nodes.index(rig.names[b]) for b in chains.spine]])
    tops = y_up_to_z_up(P[:, [nodes.index(rig.names[leg.top]) for leg in chains.legs]])
    # Down the leaned up axis (eq. 5) to the ground, as in test_body_follows_the_path.
    h, lean = motion.plan.heading, motion.plan.lean
    up = np.stack([np.sin(h) * np.sin(lean), -np.cos(h) * np.sin(lean), np.cos(lean)], -1)
    ground = spine[..., :2] - (spine[..., 2] / up[:, None, 2])[..., None] * up[:, None, :2]
    ground = ground.reshape(-1, 2)
    s_near, dist = path.nearest(ground)  # the graph's own points, the same coordinates
    assert dist.max() < 0.05, f"{name}: the spine is {dist.max():.3f} m off the path"
    np.testing.assert_allclose(path.evaluate(s_near).position, ground, atol=0.05)
    dist, _ = cKDTree(line_pts[:, :2]).query(ground)
    assert dist.max() < 0.05, f"{name}: the body is {dist.max():.3f} m off the dog's path line"
    assert np.ptp(ground[:, 0]) > 5.0 and np.ptp(ground[:, 1]) > 2.0  # all round the figure
    s = motion.plan.timeline.s
    root_xy = y_up_to_z_up(P[:, root])[:, :2]
    assert path.nearest(root_xy)[1].max() < 0.15  # the root rides the path too (ahead of hips)
    # At the first frame it faces along the path's start heading (hips to shoulders).
    fwd = tops[0, :2, :2].mean(axis=0) - tops[0, 2:, :2].mean(axis=0)
    h0 = float(path.evaluate(np.array([s[0]])).heading[0])
    off = np.degrees(np.angle(np.exp(1j * (np.arctan2(fwd[1], fwd[0]) - h0))))
    assert abs(off) < 5.0, f"{name} sets off {off:.1f} degrees off the path's heading"


def test_file_untouched_but_for_one_clip(driven: dict) -> None:
    src, dst, *_ = driven["cat"]
    a, blob_a = _glb_json(src)
    b, blob_b = _glb_json(dst)
    for key in set(a) | set(b):
        if key in ("animations", "accessors", "bufferViews", "buffers"):
            continue
        assert a.get(key) == b.get(key), key
    assert b["accessors"][: len(a["accessors"])] == a["accessors"]
    assert b["bufferViews"][: len(a["bufferViews"])] == a["bufferViews"]
    for v in a["bufferViews"]:
        s, n = v.get("byteOffset", 0), v["byteLength"]
        assert blob_a[s : s + n] == blob_b[s : s + n]
    assert [x["name"] for x in b["animations"]] == ["quadwalk"]
    # pygltflib reads it back.
    doc = pygltflib.GLTF2().load(str(dst))
    assert len(doc.animations) == 1 and doc.skins[0].joints == a["skins"][0]["joints"]


def test_missing_leg_is_one_line(tmp_path: Path) -> None:
    hind = ("L_thigh", "L_shin", "L_metatarsus", "L_hind_paw")
    bones = [b for b in cat_bones() if b[0] not in hind]
    src = build_rig(tmp_path / "three_legs.glb", bones)
    with pytest.raises(InputError) as e:
        find_chains(read_rig(src))
    msg = str(e.value)
    assert "\n" not in msg
    assert "cannot find the left hind leg (LH); bones seen: pelvis, spine1" in msg


def test_rig_map_overrides(driven: dict) -> None:
    _, _, rig, chains, _ = driven["cat"]
    m = {"neck": ["neck1", "neck2"], "tail": ["tail1"]}
    got = find_chains(rig, m)
    assert got.named(rig)["neck"] == ["neck1", "neck2"]
    assert got.named(rig)["tail"] == ["tail1"]
    assert got.legs == chains.legs
    with pytest.raises(InputError, match="no bone 'nope'"):
        find_chains(rig, {"LF": ["nope"]})


def test_too_fast_refused_with_the_rigs_limit(driven: dict) -> None:
    _, _, rig, chains, _ = driven["cat"]
    graph = quadwalk.load_path_graph(FIG2)
    with pytest.raises(ReachError, match=r"its fastest walk is 1\.\d+ m/s") as e:
        drive(rig, chains, graph, speed=1.6, gait="walk", fps=30)
    assert "\n" not in str(e.value)


RIGIFY = {
    # meta-rig: (speed m/s, fore leg, hind leg, spine, neck, tail[0])
    "Basic/basic_quadruped": (
        1.0,
        ["shoulder.L", "front_thigh.L", "front_shin.L", "front_foot.L", "front_toe.L"],
        ["thigh.L", "shin.L", "foot.L", "toe.L"],
        ["spine.005", "spine.006", "spine.007", "spine.008"],
        ["spine.009", "spine.010", "spine.011"],
        "spine.003",
    ),
    "Animals/wolf": (
        1.0,
        ["shoulder.L", "front_thigh.L", "front_shin.L", "front_foot.L", "front_toe.L"],
        ["thigh.L", "shin.L", "foot.L", "toe.L"],
        ["spine.005", "spine.006", "spine.007", "spine.008"],
        ["spine.009", "spine.010", "spine.011", "face"],
        "spine.003",
    ),
    "Animals/horse": (
        1.2,
        ["shoulder.L", "upper_arm.L", "forearm.L", "forefoot.L", "f_toe.L", "f_hoof.L"],
        ["thigh.L", "lower_leg.L", "hind_foot.L", "r_toe.L", "r_hoof.L"],
        ["spine.002", "spine.003", "spine.004", "spine.005"],
        ["spine.006", "neck.001", "neck.002", "neck.003", "neck.004", "head"],
        "tail.001",
    ),
    "Animals/cat": (
        0.5,
        ["shoulder.L", "upper_arm.L", "forearm.L", "hand.L", "f_toe.L"],
        ["thigh.L", "shin.L", "foot.L", "r_toe.L"],
        ["spine", "spine.001", "spine.002", "spine.003"],
        ["spine.004", "spine.005", "spine.006", "face"],
        "tail.001",
    ),
}


@pytest.mark.parametrize("metarig", list(RIGIFY))
def test_rigify_metarigs(tmp_path: Path, metarig: str) -> None:
    """Rigify's own quadruped meta-rigs (bone names and rest heads from the scripts in
    the bpy wheel; palms, fingers and face bones included) map by name and walk."""
    speed, fore, hind, spine, neck, tail = RIGIFY[metarig]
    src = build_rig(tmp_path / "rigify.glb", rigify_metarig(metarig), "+z")
    rig = read_rig(src)
    chains = find_chains(rig)
    named = chains.named(rig)
    assert named["LF"] == fore and named["RF"] == [n[:-1] + "R" for n in fore]
    assert named["LH"] == hind and named["RH"] == [n[:-1] + "R" for n in hind]
    assert named["spine"] == spine and named["neck"] == neck and named["tail"][0] == tail
    motion = drive(rig, chains, quadwalk.load_path_graph(FIG2), speed=speed, gait="walk", fps=20)
    dst = tmp_path / "rigify_walk.glb"
    write_gltf_clip(src, motion, dst)
    names, P = file_fk(dst)
    feet = [names.index(rig.names[leg.foot]) for leg in chains.legs]
    assert stance_slide(P[:, feet], motion.contact) <= 1e-3
    # The whole foot stands: every bone below it (toes, the wolf's digits) too.
    for k, leg in enumerate(chains.legs):
        below = [b for b in range(len(rig)) if leg.foot in rig.ancestors(b)]
        for b in below:
            slide = stance_slide(P[:, [names.index(rig.names[b])]], motion.contact[:, [k]])
            assert slide <= 1e-3, rig.names[b]


def test_blender_rest_matrices_and_pose(driven: dict) -> None:
    """What the add-on does: a rig from armature-space rest matrices (Z up, facing -Y),
    pose bones keyed relative to rest; Blender's pose-bone FK puts the feet on target."""
    _, _, rig, _, _ = driven["cat"]
    Rb = frame_rotation("z", "-y")  # Blender armature -> quadwalk
    A = np.eye(4)
    A[:3, :3] = Rb.T
    M = A @ rig.rest_world  # bone.matrix_local of every bone
    for forward in ("-y", None):
        brig = rig_from_rest_matrices(rig.names, rig.parents, M, up="z", forward=forward)
        assert np.abs(brig.rest_positions - rig.rest_positions).max() < 1e-9
    chains = find_chains(brig)
    motion = drive(brig, chains, quadwalk.load_path_graph(FIG2), speed=0.45, gait="walk",
                   fps=15)  # fmt: skip
    quat, loc = blender_pose(motion)
    assert quat.shape == (len(motion.time), len(brig), 4) and loc.shape == (len(motion.time), 3)
    # Blender's pose FK: pose(b) = pose(parent) @ rest(parent)^-1 @ rest(b) @ T(loc) R(quat).
    basis = np.tile(np.eye(4), (*quat.shape[:2], 1, 1))
    basis[..., :3, :3] = Rotation.from_quat(quat[..., [1, 2, 3, 0]].reshape(-1, 4)).as_matrix(
    ).reshape(*quat.shape[:2], 3, 3)  # fmt: skip
    root = int(np.flatnonzero(brig.parents < 0)[0])
    basis[:, root, :3, 3] = loc
    pose = np.empty_like(basis)
    for b, p in enumerate(brig.parents):
        rel = M[b] if p < 0 else np.linalg.inv(M[p]) @ M[b]
        pose[:, b] = (rel if p < 0 else pose[:, p] @ rel) @ basis[:, b]
    # The armature's space is quadwalk's world (Z up): the feet land where the path
    # puts them, not turned by the rig's -Y facing.
    feet = pose[:, [leg.foot for leg in chains.legs]][..., :3, 3]
    assert np.abs(feet - motion.foot_world).max() < 1e-6
    np.testing.assert_allclose(brig.placed[:3, :3], np.eye(3), atol=1e-12)


def test_lean_leading_head_and_joint_limits_on_a_circle(driven: dict) -> None:
    """On a steady left circle: every spine bone rolls by eq. 5, the head turns ahead of
    the chest and the chest ahead of the pelvis, and every leg folds within its limits."""
    from quadwalk.rig.drive import FOLD_MIN
    from quadwalk.rig.limits import circle_path

    _, _, rig, chains, _ = driven["cat"]
    R, V = 2.0, 0.6
    motion = drive(rig, chains, circle_path(R), speed=V, gait="walk", fps=30, laps=2)
    W = world_transforms(rig, motion.local_rotation, motion.root_translation)
    R0 = rig.rest_world[:, :3, :3]
    turn = W[..., :3, :3] @ np.swapaxes(R0, -1, -2)[None]  # each bone's world turn since rest
    ypr = Rotation.from_matrix(turn.reshape(-1, 3, 3)).as_euler("ZYX").reshape(*turn.shape[:2], 3)
    late = slice(len(motion.time) // 2, None)  # the second lap: steady
    lean = np.arctan(V**2 / (R * 9.81))  # eq. 5, g as quadwalk.constants.G
    for b in chains.spine:
        np.testing.assert_allclose(ypr[late, b, 2], lean, atol=2e-3)
    yaw = np.unwrap(ypr[:, :, 0], axis=0)
    pelvis, chest, head = chains.spine[0], chains.spine[-1], chains.neck[-1]
    assert np.all(yaw[late, chest] - yaw[late, pelvis] > 0.05)
    assert np.all(yaw[late, head] - yaw[late, chest] > 0.02)
    for i, m in enumerate(motion.geometry.legs):
        assert FOLD_MIN <= motion.fold[:, i].min() and motion.fold[:, i].max() <= m.fold_max


def test_budget_counts_the_rigs_bones(driven: dict) -> None:
    """A long walk of a many-boned rig is refused by the memory budget before posing."""
    from quadwalk.budget import Budget, BudgetError

    _, _, rig, chains, _ = driven["cat"]
    graph = quadwalk.load_path_graph(FIG2)
    small = Budget(1e7, 2e8, "")  # 200 MB
    drive(rig, chains, graph, speed=0.45, gait="walk", fps=30, budget=small)
    with pytest.raises(BudgetError, match="the budget is"):
        drive(rig, chains, graph, speed=0.45, gait="walk", fps=30, laps=8, budget=small)


def test_gait_changes_keep_feet_planted(driven: dict) -> None:
    """Speeding up along a line, gait auto: walk, trot and canter (Froude-scaled by the cat's
    hip height), stance feet still exactly still through every change."""
    from quadwalk.rig.limits import line_path

    _, _, rig, chains, _ = driven["cat"]
    motion = drive(rig, chains, line_path(30.0), speed=[(0, 0.5), (8, 1.5), (20, 2.4)], fps=60)
    assert motion.plan.timeline.track.names == ("walk", "trot", "canter")
    W = world_transforms(rig, motion.local_rotation, motion.root_translation)
    feet = W[:, [leg.foot for leg in chains.legs]][..., :3, 3]
    assert stance_slide(feet, motion.contact) < 1e-6
    assert np.abs(feet - motion.foot_world).max() < 1e-6


def test_plantigrade_soles_stay_flat(tmp_path: Path) -> None:
    """A bear's flat sole (ankle to ball) is part of its rigid foot: in stance the ankle
    and the ball both stand still, so the heel never swings into the ground."""
    src = build_rig(tmp_path / "bear.glb", bear_bones(), "+x")
    rig = read_rig(src)
    chains = find_chains(rig)
    assert chains.named(rig)["LH"] == ["LeftUpLeg", "LeftLeg", "LeftFoot", "LeftToeBase"]
    assert chains.named(rig)["RF"] == ["RightArm", "RightForeArm", "RightHand", "RightHandEnd"]
    motion = drive(rig, chains, quadwalk.load_path_graph(FIG2), speed=0.6, gait="walk", fps=30)
    dst = tmp_path / "bear_walk.glb"
    write_gltf_clip(src, motion, dst)
    names, P = file_fk(dst)
    ankles = [names.index(rig.names[leg.bones[-2]]) for leg in chains.legs]
    feet = [names.index(rig.names[leg.foot]) for leg in chains.legs]
    assert stance_slide(P[:, feet], motion.contact) <= 1e-3
    assert stance_slide(P[:, ankles], motion.contact) <= 1e-3
    height = y_up_to_z_up(P[:, ankles])[..., 2]
    assert height.min() > 0.03  # the ankles (rest height 0.06-0.08 m) stay above the ground
