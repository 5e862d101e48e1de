"""Build a skinned quadruped test rig in headless Blender and export it as .glb.

Run as a script (never imported by pytest, so Blender's global state stays in
this process)::

    python tests/blender_scripts/build_rig.py KIND OUT.glb OUT.json

KIND is one of

- ``wolf``: Rigify's wolf meta-rig (``rigify.metarigs.Animals.wolf``), Rigify
  names (``thigh.L``, ``front_shin.R``, ``spine.004``, ...), digitigrade legs
  of four segments, hips 0.74 m high;
- ``horse``: Rigify's horse meta-rig renamed to the ``_l``/``_r`` convention
  (``thigh_l``, ``forearm_r``, ``spine_003``), unguligrade legs of five
  segments, hips 1.41 m high;
- ``dachshund``: built bone by bone, ``Left``/``Right`` names in the style of
  motion-capture skeletons (``LeftUpLeg``, ``RightForeArm``, ``Spine2``,
  ``Tail1``), a long body on short legs (hips 0.23 m high, 0.55 m from hip
  to shoulder), four-segment hind legs and three-segment forelegs;
- ``bones``: the dachshund with Blender's default bone names (``Bone``,
  ``Bone.001``, ...), which say nothing: chains from the skeleton's shape;
- ``wolf-three-legs``: the wolf without its right foreleg (``front_thigh.R``
  and every bone below it), for the missing-chain error.

Each rig gets one mesh: a metaball capsule around every body bone (not the
face or the toes' fingers), converted to a mesh and parented to the armature
with Blender's automatic (bone heat) weights, so the file is skinned the way
an artist's would be. The glTF is written by Blender's own exporter (GLB,
skins, no animation) and the JSON next to it records what the tests compare
against: bone names, the armature-space heads and tails (Blender, Z up), the
mesh's rest vertices and face count, and the seconds the build took.
"""

from __future__ import annotations

import importlib
import json
import sys
import time

import bpy
import numpy as np

#: Capsule radius per bone family, as a fraction of the rig's withers height.
RADIUS = {
    "torso": 0.13,
    "neck": 0.075,
    "head": 0.08,
    "leg": 0.04,
    "tail": 0.035,
    "feature": 0.05,
    "snout": 0.075,
}

#: The skin's base colour, linear RGBA.
FUR = (0.45, 0.28, 0.15, 1.0)

_FINGERS = ("palm", "pinky", "ring", "middle", "index", "thumb")
_HEAD = ("face", "skull", "head", "jaw", "ear", "eye", "nose", "mane")


def _typed_root(pb: bpy.types.PoseBone) -> bpy.types.PoseBone | None:
    """The nearest bone at or above pb that carries a Rigify rig type."""
    while pb is not None and not getattr(pb, "rigify_type", ""):
        pb = pb.parent
    return pb


def _family(pb: bpy.types.PoseBone) -> str | None:
    """Which capsule a bone gets (None: none), from its name and its Rigify rig type."""
    low = pb.name.lower()
    above = [p.name for p in pb.parent_recursive]
    if "face" in above and low in ("nose", "jaw", "chin"):
        return "snout"
    if any(f in low for f in _FINGERS) or "face" in above or "mane" in low:
        return None
    if "breast" in low:
        return "feature"
    if any(k in low for k in ("thigh", "shin", "foot", "toe", "arm", "leg", "hoof", "hand")):
        return "leg"
    root = _typed_root(pb)
    kind = root.rigify_type if root is not None else ""
    if low == "head":
        return "head"
    if kind == "spines.basic_tail":
        return "tail"
    if kind == "spines.super_head":
        connected = [c for c in pb.children if c.bone.use_connect]
        return "neck" if connected else "head"
    if "tail" in low:
        return "tail"
    if "neck" in low:
        return "neck"
    if any(h in low for h in _HEAD):
        return "feature"
    return "torso"


def _metarig(kind: str) -> bpy.types.Object:
    bpy.ops.preferences.addon_enable(module="rigify")
    mod = importlib.import_module(f"rigify.metarigs.Animals.{kind}")
    arm = bpy.data.armatures.new(f"{kind}_rig")
    obj = bpy.data.objects.new(f"{kind}_rig", arm)
    bpy.context.scene.collection.objects.link(obj)
    bpy.context.view_layer.objects.active = obj
    obj.select_set(True)
    mod.create(obj)
    bpy.ops.object.mode_set(mode="OBJECT")
    return obj


#: The dachshund, bone by bone: name, parent, head, tail (Blender armature
#: space: Z up, facing -Y, metres; left is +X). Left legs only: mirrored below.
_DACHSHUND = (
    ("Hips", None, (0, 0.28, 0.24), (0, 0.16, 0.25)),
    ("Spine", "Hips", (0, 0.16, 0.25), (0, 0.02, 0.255)),
    ("Spine1", "Spine", (0, 0.02, 0.255), (0, -0.12, 0.26)),
    ("Spine2", "Spine1", (0, -0.12, 0.26), (0, -0.26, 0.27)),
    ("Neck", "Spine2", (0, -0.26, 0.27), (0, -0.33, 0.35)),
    ("Head", "Neck", (0, -0.33, 0.35), (0, -0.50, 0.33)),
    ("Tail", "Hips", (0, 0.30, 0.24), (0, 0.40, 0.27)),
    ("Tail1", "Tail", (0, 0.40, 0.27), (0, 0.50, 0.31)),
    ("Tail2", "Tail1", (0, 0.50, 0.31), (0, 0.58, 0.35)),
    ("LeftUpLeg", "Hips", (0.07, 0.27, 0.23), (0.07, 0.20, 0.14)),
    ("LeftLeg", "LeftUpLeg", (0.07, 0.20, 0.14), (0.07, 0.27, 0.065)),
    ("LeftFoot", "LeftLeg", (0.07, 0.27, 0.065), (0.07, 0.25, 0.015)),
    ("LeftToeBase", "LeftFoot", (0.07, 0.25, 0.015), (0.07, 0.21, 0.0)),
    ("LeftArm", "Spine2", (0.075, -0.27, 0.24), (0.075, -0.22, 0.13)),
    ("LeftForeArm", "LeftArm", (0.075, -0.22, 0.13), (0.07, -0.26, 0.035)),
    ("LeftHand", "LeftForeArm", (0.07, -0.26, 0.035), (0.07, -0.30, 0.0)),
)


def _dachshund() -> bpy.types.Object:
    arm = bpy.data.armatures.new("dachshund")
    obj = bpy.data.objects.new("dachshund", arm)
    bpy.context.scene.collection.objects.link(obj)
    bpy.context.view_layer.objects.active = obj
    obj.select_set(True)
    bpy.ops.object.mode_set(mode="EDIT")
    bones = list(_DACHSHUND)
    for name, parent, head, tail in _DACHSHUND:
        if name.startswith("Left"):
            mirror = "Right" + name.removeprefix("Left")
            up = "Right" + parent.removeprefix("Left") if parent.startswith("Left") else parent
            bones.append((mirror, up, (-head[0], *head[1:]), (-tail[0], *tail[1:])))
    eb = arm.edit_bones
    for name, parent, head, tail in bones:
        b = eb.new(name)
        b.head, b.tail = head, tail
        if parent is not None:
            b.parent = eb[parent]
            b.use_connect = (eb[parent].tail - b.head).length < 1e-6
    bpy.ops.object.mode_set(mode="OBJECT")
    return obj


def _delete_chain(obj: bpy.types.Object, top: str) -> None:
    bpy.ops.object.mode_set(mode="EDIT")
    eb = obj.data.edit_bones
    doomed = [b for b in eb if b.name == top or top in [p.name for p in b.parent_recursive]]
    for b in doomed:
        eb.remove(b)
    bpy.ops.object.mode_set(mode="OBJECT")


def _rename_lr(obj: bpy.types.Object) -> None:
    """Rigify ``thigh.L`` / ``spine.003`` to the ``thigh_l`` / ``spine_003`` convention."""
    for b in obj.data.bones:
        n = b.name.replace(".L", "_l").replace(".R", "_r")
        b.name = n.replace(".", "_")


def _skin(obj: bpy.types.Object, height: float) -> bpy.types.Object:
    mb = bpy.data.metaballs.new("body")
    mb.resolution = 0.02 * height
    mb.render_resolution = mb.resolution
    mb.threshold = 0.6
    ball = bpy.data.objects.new("body", mb)
    bpy.context.scene.collection.objects.link(ball)
    for pb in obj.pose.bones:
        b = pb.bone
        fam = _family(pb)
        if fam is None:
            continue
        head, tail = np.array(b.head_local), np.array(b.tail_local)
        axis = tail - head
        length = float(np.linalg.norm(axis))
        if length < 1e-6:
            continue
        el = mb.elements.new(type="CAPSULE")
        el.co = (head + tail) / 2
        el.radius = RADIUS[fam] * height
        if fam == "feature":
            # ears, jaws, eyes: thin for their length, not a ball per bone
            el.radius = min(el.radius, 0.3 * length)
        el.size_x = length / 2
        # The capsule's long axis is its local x.
        el.rotation = _quat_x_to(axis / length)
    bpy.ops.object.select_all(action="DESELECT")
    bpy.context.view_layer.objects.active = ball
    ball.select_set(True)
    bpy.ops.object.convert(target="MESH")
    mesh = bpy.context.view_layer.objects.active
    mesh.name = "body"
    mesh.data.name = "body"
    mat = bpy.data.materials.new("fur")
    if mat.node_tree is None:  # Blender before 5.0 makes node-less materials
        mat.use_nodes = True
    mat.node_tree.nodes["Principled BSDF"].inputs["Base Color"].default_value = FUR
    mesh.data.materials.append(mat)
    bpy.ops.object.select_all(action="DESELECT")
    mesh.select_set(True)
    obj.select_set(True)
    bpy.context.view_layer.objects.active = obj
    bpy.ops.object.parent_set(type="ARMATURE_AUTO")
    return mesh


def _quat_x_to(d: np.ndarray) -> tuple[float, float, float, float]:
    """Blender (w, x, y, z) quaternion turning +x onto the unit vector d."""
    from mathutils import Vector

    q = Vector((1.0, 0.0, 0.0)).rotation_difference(Vector(d.tolist()))
    return (q.w, q.x, q.y, q.z)


def build(kind: str, out_glb: str, out_json: str) -> None:
    t0 = time.perf_counter()
    bpy.ops.wm.read_factory_settings(use_empty=True)
    if kind in ("dachshund", "bones"):
        obj = _dachshund()
    else:
        obj = _metarig({"wolf": "wolf", "wolf-three-legs": "wolf", "horse": "horse"}[kind])
    if kind == "wolf-three-legs":
        _delete_chain(obj, "front_thigh.R")
    if kind == "horse":
        _rename_lr(obj)
    heads = np.array([b.head_local for b in obj.data.bones])
    tails = np.array([b.tail_local for b in obj.data.bones])
    height = float(np.concatenate([heads, tails])[:, 2].max())
    # the capsules scale with the animal's build: the dachshund is long, not tall
    mesh = _skin(obj, height * (2.2 if kind in ("dachshund", "bones") else 1.0))
    if kind == "bones":
        # (after skinning: Blender renames the vertex groups with the bones) in an order
        # unrelated to the old names, as an artist's extrusions might be
        for i, b in enumerate(sorted(obj.data.bones, key=lambda b: b.head_local[2])):
            b.name = "Bone" if i == 0 else f"Bone.{i:03d}"
    groups = [g.name for g in mesh.vertex_groups]
    verts = np.array([v.co for v in mesh.data.vertices])
    bpy.ops.object.select_all(action="SELECT")
    bpy.ops.export_scene.gltf(
        filepath=out_glb,
        export_format="GLB",
        export_skins=True,
        export_animations=False,
        export_apply=False,
        export_yup=True,
    )
    info = {
        "kind": kind,
        "names": [b.name for b in obj.data.bones],
        "parents": [b.parent.name if b.parent else None for b in obj.data.bones],
        "heads": heads.tolist(),
        "tails": tails.tolist(),
        "height": height,
        "mesh_vertices": verts.tolist(),
        "mesh_faces": len(mesh.data.polygons),
        "mesh_triangles": int(sum(len(p.vertices) - 2 for p in mesh.data.polygons)),
        "vertex_groups": groups,
        "seconds": time.perf_counter() - t0,
    }
    with open(out_json, "w") as f:
        json.dump(info, f)


if __name__ == "__main__":
    build(*sys.argv[1:4])
