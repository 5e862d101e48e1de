"""Skinned quadruped rigs built with pygltflib for the rig tests (no Blender needed).

Each bone's rest frame points its +Y along the bone (as Blender's do), so rest
rotations are far from the identity; every bone carries a box of the mesh,
skinned rigidly to it. The rigs are written in glTF's convention (+Y up), facing
+Z, -Z or +X as asked, under an ``Armature`` node with a translation.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pygltflib as g
from scipy.spatial.transform import Rotation

# (name, parent, head position in quadwalk's frame: x forward, y left, z up), metres.
Bone = tuple[str, str | None, tuple[float, float, float]]


def cat_bones() -> list[Bone]:
    """A cat: hip height 0.24 m, digitigrade three-segment hind legs, ``L_``/``R_`` names."""
    b: list[Bone] = [
        ("pelvis", None, (-0.14, 0.0, 0.25)),
        ("spine1", "pelvis", (-0.06, 0.0, 0.26)),
        ("spine2", "spine1", (0.03, 0.0, 0.265)),
        ("chest", "spine2", (0.12, 0.0, 0.27)),
        ("neck1", "chest", (0.17, 0.0, 0.29)),
        ("neck2", "neck1", (0.21, 0.0, 0.33)),
        ("head", "neck2", (0.24, 0.0, 0.36)),
        ("jaw", "head", (0.27, 0.0, 0.34)),
        ("ear_L", "head", (0.25, 0.03, 0.39)),
        ("tail1", "pelvis", (-0.18, 0.0, 0.26)),
        ("tail2", "tail1", (-0.26, 0.0, 0.28)),
        ("tail3", "tail2", (-0.34, 0.0, 0.32)),
    ]
    for side, y in (("L", 0.045), ("R", -0.045)):
        b += [
            (f"{side}_thigh", "pelvis", (-0.15, y, 0.235)),
            (f"{side}_shin", f"{side}_thigh", (-0.10, y, 0.15)),
            (f"{side}_metatarsus", f"{side}_shin", (-0.19, y, 0.085)),
            (f"{side}_hind_paw", f"{side}_metatarsus", (-0.17, y, 0.008)),
            (f"{side}_scapula", "chest", (0.10, y * 0.8, 0.26)),
            (f"{side}_humerus", f"{side}_scapula", (0.135, y, 0.20)),
            (f"{side}_radius", f"{side}_humerus", (0.085, y, 0.13)),
            (f"{side}_hand", f"{side}_radius", (0.11, y, 0.04)),
            (f"{side}_front_paw", f"{side}_hand", (0.125, y, 0.008)),
        ]
    return b


def horse_bones() -> list[Bone]:
    """A horse-like rig, hip height 1.05 m, unguligrade, bones named ``Bone``, ``Bone.001``..."""
    b: list[Bone] = [
        ("hips", None, (-0.55, 0.0, 1.2)),
        ("back1", "hips", (-0.25, 0.0, 1.18)),
        ("back2", "back1", (0.1, 0.0, 1.18)),
        ("withers", "back2", (0.45, 0.0, 1.25)),
        ("neck1", "withers", (0.6, 0.0, 1.4)),
        ("neck2", "neck1", (0.75, 0.0, 1.6)),
        ("head", "neck2", (0.85, 0.0, 1.75)),
        ("tail1", "hips", (-0.7, 0.0, 1.2)),
        ("tail2", "tail1", (-0.8, 0.0, 1.0)),
    ]
    for side, y in (("l", 0.2), ("r", -0.2)):
        b += [
            (f"hthigh_{side}", "hips", (-0.55, y, 1.05)),
            (f"hshin_{side}", f"hthigh_{side}", (-0.38, y, 0.7)),
            (f"hcannon_{side}", f"hshin_{side}", (-0.6, y, 0.42)),
            (f"hhoof_{side}", f"hcannon_{side}", (-0.58, y, 0.02)),
            (f"fscapula_{side}", "withers", (0.52, y * 0.7, 1.24)),
            (f"fupper_{side}", f"fscapula_{side}", (0.42, y, 0.92)),
            (f"flower_{side}", f"fupper_{side}", (0.34, y, 0.64)),
            (f"fcannon_{side}", f"flower_{side}", (0.4, y, 0.38)),
            (f"fhoof_{side}", f"fcannon_{side}", (0.42, y, 0.02)),
        ]
    # Names that say nothing: the shape has to tell the chains.
    order = {n: f"Bone.{i:03d}" if i else "Bone" for i, (n, _, _) in enumerate(b)}
    return [(order[n], None if p is None else order[p], h) for n, p, h in b]


def bear_bones() -> list[Bone]:
    """A plantigrade bear-like rig (flat soles, hip height 0.58 m) with motion-capture style
    ``Left``/``Right`` names (``LeftUpLeg``, ``RightForeArm``, ``LeftToeBase``)."""
    b: list[Bone] = [
        ("Hips", None, (-0.35, 0.0, 0.62)),
        ("Spine", "Hips", (-0.1, 0.0, 0.66)),
        ("Spine2", "Spine", (0.25, 0.0, 0.68)),
        ("Neck", "Spine2", (0.4, 0.0, 0.72)),
        ("Head", "Neck", (0.55, 0.0, 0.75)),
        ("Tail", "Hips", (-0.45, 0.0, 0.6)),
    ]
    for side, y in (("Left", 0.13), ("Right", -0.13)):
        b += [
            (f"{side}UpLeg", "Hips", (-0.35, y, 0.58)),
            (f"{side}Leg", f"{side}UpLeg", (-0.3, y, 0.3)),
            (f"{side}Foot", f"{side}Leg", (-0.38, y, 0.08)),
            (f"{side}ToeBase", f"{side}Foot", (-0.22, y, 0.01)),
            (f"{side}Arm", "Spine2", (0.3, y, 0.6)),
            (f"{side}ForeArm", f"{side}Arm", (0.26, y, 0.33)),
            (f"{side}Hand", f"{side}ForeArm", (0.3, y, 0.06)),
            (f"{side}HandEnd", f"{side}Hand", (0.42, y, 0.01)),
        ]
    return b


def _to_gltf(facing: str) -> np.ndarray:
    """Rotation taking quadwalk's frame (x forward, y left, z up) to glTF's (Y up)."""
    fwd = {"+z": (0, 0, 1), "-z": (0, 0, -1), "+x": (1, 0, 0)}[facing]
    up = np.array([0.0, 1.0, 0.0])
    f = np.array(fwd, float)
    left = np.cross(up, f)
    return np.stack([f, left, up], axis=1)  # columns: images of x, y, z


def _aim(d: np.ndarray) -> np.ndarray:
    """A rotation whose +Y is along ``d`` (Blender's bone convention)."""
    y = d / np.linalg.norm(d)
    a = np.array([1.0, 0.0, 0.0]) if abs(y[0]) < 0.9 else np.array([0.0, 0.0, 1.0])
    x = np.cross(y, a)
    x /= np.linalg.norm(x)
    z = np.cross(x, y)
    return np.stack([x, y, z], axis=1)


def build_rig(file: Path, bones: list[Bone], facing: str = "+z") -> Path:
    """Write a skinned .glb of ``bones``; returns ``file``."""
    C = _to_gltf(facing)
    names = [n for n, _, _ in bones]
    idx = {n: i for i, n in enumerate(names)}
    parent = [-1 if p is None else idx[p] for _, p, _ in bones]
    head = np.array([C @ np.array(h) for _, _, h in bones])
    kids: list[list[int]] = [[] for _ in bones]
    for i, p in enumerate(parent):
        if p >= 0:
            kids[p].append(i)
    R = []
    for i in range(len(bones)):
        d = head[kids[i]].mean(axis=0) - head[i] if kids[i] else np.zeros(3)
        if np.linalg.norm(d) < 1e-6 and parent[i] >= 0:
            d = head[i] - head[parent[i]]
        if np.linalg.norm(d) < 1e-6:
            d = np.array([0.0, 1.0, 0.0])
        R.append(_aim(d))
    R = np.array(R)
    arm_t = np.array([0.3, 0.0, -0.2])  # the Armature node's offset (root space != world)
    W = np.tile(np.eye(4), (len(bones), 1, 1))
    W[:, :3, :3] = R
    W[:, :3, 3] = head + arm_t
    doc = g.GLTF2(asset=g.Asset(version="2.0", generator="quadwalk rig_fixtures"))
    nodes = []
    for i, (n, _, _) in enumerate(bones):
        Wp = np.eye(4) if parent[i] < 0 else W[parent[i]]
        if parent[i] < 0:
            Wp = np.eye(4)
            Wp[:3, 3] = arm_t
        L = np.linalg.inv(Wp) @ W[i]
        q = Rotation.from_matrix(L[:3, :3]).as_quat()
        nodes.append(
            g.Node(
                name=n,
                translation=[float(v) for v in L[:3, 3]],
                rotation=[float(v) for v in q],
                children=kids[i] or None,
            )
        )
    roots = [i for i, p in enumerate(parent) if p < 0]
    B = len(bones)
    nodes.append(g.Node(name="Armature", translation=arm_t.tolist(), children=roots))
    nodes.append(g.Node(name="Body", mesh=0, skin=0))
    # One box per bone, skinned rigidly to it.
    pts, jnt, tri = [], [], []
    for i in range(B):
        a = head[i] + arm_t
        span = np.linalg.norm(head[kids[i]].mean(axis=0) - head[i]) if kids[i] else 0.0
        end = a + R[i][:, 1] * max(0.02, 0.8 * float(span))
        r = 0.012
        for u, v, w in np.ndindex(2, 2, 2):
            p = a + (end - a) * u + np.array([v - 0.5, w - 0.5, (u + v) % 2 - 0.5]) * 2 * r
            pts.append(p)
            jnt.append(i)
        base = 8 * i
        cube = [
            0,
            1,
            3,
            0,
            3,
            2,
            4,
            6,
            7,
            4,
            7,
            5,
            0,
            4,
            5,
            0,
            5,
            1,
            2,
            3,
            7,
            2,
            7,
            6,
            0,
            2,
            6,
            0,
            6,
            4,
            1,
            5,
            7,
            1,
            7,
            3,
        ]
        tri += [base + c for c in cube]
    P = np.array(pts, np.float32)
    J = np.zeros((len(pts), 4), np.uint16)
    J[:, 0] = jnt
    Wt = np.zeros((len(pts), 4), np.float32)
    Wt[:, 0] = 1.0
    tris = np.array(tri, np.uint32)
    IBM = np.linalg.inv(W).transpose(0, 2, 1).astype(np.float32)  # column-major
    blobs = [P.tobytes(), J.tobytes(), Wt.tobytes(), tris.tobytes(), IBM.tobytes()]
    off = 0
    views = []
    data = b""
    for bl in blobs:
        views.append(g.BufferView(buffer=0, byteOffset=off, byteLength=len(bl)))
        data += bl
        off += len(bl)
    views[3].target = g.ELEMENT_ARRAY_BUFFER
    for v in views[:3]:
        v.target = g.ARRAY_BUFFER
    doc.bufferViews = views
    doc.buffers = [g.Buffer(byteLength=len(data))]
    doc.accessors = [
        g.Accessor(bufferView=0, componentType=g.FLOAT, count=len(P), type=g.VEC3,
                   min=P.min(0).tolist(), max=P.max(0).tolist()),
        g.Accessor(bufferView=1, componentType=g.UNSIGNED_SHORT, count=len(P), type=g.VEC4),
        g.Accessor(bufferView=2, componentType=g.FLOAT, count=len(P), type=g.VEC4),
        g.Accessor(bufferView=3, componentType=g.UNSIGNED_INT, count=len(tris), type=g.SCALAR),
        g.Accessor(bufferView=4, componentType=g.FLOAT, count=B, type=g.MAT4),
    ]  # fmt: skip
    doc.meshes = [
        g.Mesh(
            name="body",
            primitives=[
                g.Primitive(
                    attributes=g.Attributes(POSITION=0, JOINTS_0=1, WEIGHTS_0=2),
                    indices=3,
                    material=0,
                )
            ],
        )
    ]
    doc.materials = [g.Material(name="fur", pbrMetallicRoughness=g.PbrMetallicRoughness(
        baseColorFactor=[0.8, 0.6, 0.4, 1.0]))]  # fmt: skip
    doc.skins = [
        g.Skin(name="rig", joints=list(range(B)), inverseBindMatrices=4, skeleton=roots[0])
    ]
    doc.nodes = nodes
    doc.scenes = [g.Scene(nodes=[B, B + 1])]
    doc.scene = 0
    doc.set_binary_blob(data)
    doc.save_binary(str(file))
    return file


def rigify_metarig(name: str) -> list[Bone]:
    """Bones of one of Rigify's meta-rigs (``"Animals/wolf"``, ``"Animals/horse"``,
    ``"Basic/basic_quadruped"``...) read from its script in the bpy wheel."""
    import importlib.util
    import re

    spec = importlib.util.find_spec("bpy")
    assert spec is not None and spec.origin, "bpy (the Blender wheel) is required"
    root = Path(spec.origin).parent
    (script,) = root.glob(f"*/scripts/addons_core/rigify/metarigs/{name}.py")
    src = script.read_text()
    rows = []
    pat = r"edit_bones\.new\('([^']+)'\)(.*?)(?=edit_bones\.new|\Z)"
    for m in re.finditer(pat, src, re.S):
        head = re.search(r"bone\.head = ([^\n]+)", m.group(2))
        par = re.search(r"bone\.parent = arm\.edit_bones\[bones\['([^']+)'\]\]", m.group(2))
        assert head is not None
        x, y, z = (float(v) for v in head.group(1).split(","))
        rows.append((m.group(1), par.group(1) if par else None, (-y, x, z)))
    parent = {n: p for n, p, _ in rows}

    def depth(n: str) -> int:
        p = parent[n]
        return 0 if p is None else depth(p) + 1

    rows.sort(key=lambda r: depth(r[0]))
    return rows
