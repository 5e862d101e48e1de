"""Install the quadwalk add-on zip in a fresh headless Blender and bake a walk with it.

    python tests/blender_scripts/addon_bake.py ADDON.zip MODE GRAPH.json OUT.npz KIND \
        SPEED GAIT FPS LAPS

MODE is ``extension`` (``extensions.package_install_files`` into the user
repository) or ``legacy`` (``preferences.addon_install`` + ``addon_enable``).
Set ``BLENDER_USER_RESOURCES`` to an empty folder so nothing lands in the
user's own Blender; ``QUADWALK_TEST_HIDE=pygltflib,...`` hides modules from
the add-on, as a Blender without them would. KIND is ``wolf`` (Rigify's wolf meta-rig),
``wolf-three-legs`` (without ``front_thigh.R`` and below) or a .glb file whose
armature Blender's glTF importer brings in (bones re-oriented by the importer,
as a user's would be). The script selects
the armature, fills the panel's settings and runs ``quadwalk.bake_walk``, then
writes (Blender world, Z up, metres):

- ``result`` the operator's result, ``report`` its last message, ``seconds``
  how long it took, ``quadwalk_file`` where the quadwalk it ran came from;
- ``actions`` the Action names, ``curves`` (C,) the F-curve data paths with
  their array index (``path[index]``), ``keys`` (C,) keys per curve;
- ``names`` (B,), ``parents`` (B,) index or -1, ``rest_world`` (B, 4, 4),
  ``tails_rest`` (B, 3);
- ``frames`` (F,) every frame 0..end; ``pose_world`` (F, B, 4, 4) every
  bone's world matrix as Blender evaluates the Action;
- ``contact`` (F, 4) the planner's stance flags (LF, RF, LH, RH) for the same
  request, from the library the add-on bundles; ``feet`` (4,) and ``tops`` (4,)
  the legs' last and first bones as it finds them.
"""

from __future__ import annotations

import importlib
import os
import sys
import time

import bpy
import numpy as np


def _install(zip_path: str, mode: str) -> str:
    if mode == "extension":
        bpy.ops.extensions.package_install_files(
            filepath=zip_path, repo="user_default", enable_on_install=True
        )
        return "bl_ext.user_default.quadwalk_blender"
    bpy.ops.preferences.addon_install(filepath=zip_path, overwrite=True)
    bpy.ops.preferences.addon_enable(module="quadwalk_blender")
    return "quadwalk_blender"


def _armature(kind: str) -> bpy.types.Object:
    if kind.endswith(".glb"):
        bpy.ops.import_scene.gltf(filepath=os.path.abspath(kind))
        obj = next(o for o in bpy.context.scene.objects if o.type == "ARMATURE")
        for o in bpy.context.scene.objects:
            o.select_set(False)
        bpy.context.view_layer.objects.active = obj
        obj.select_set(True)
        return obj
    bpy.ops.preferences.addon_enable(module="rigify")
    mod = importlib.import_module("rigify.metarigs.Animals.wolf")
    arm = bpy.data.armatures.new("wolf")
    obj = bpy.data.objects.new("wolf", arm)
    bpy.context.scene.collection.objects.link(obj)
    bpy.context.view_layer.objects.active = obj
    obj.select_set(True)
    mod.create(obj)
    if kind == "wolf-three-legs":
        eb = obj.data.edit_bones
        leg = [b for b in eb if "front_thigh.R" in [b.name, *(p.name for p in b.parent_recursive)]]
        for b in leg:
            eb.remove(b)
    bpy.ops.object.mode_set(mode="OBJECT")
    return obj


def _curves(obj):
    from bpy_extras import anim_utils

    ad = obj.animation_data
    if ad is None or ad.action is None:
        return []
    bag = anim_utils.action_get_channelbag_for_slot(ad.action, ad.action_slot)
    return list(bag.fcurves) if bag is not None else []


def main(zip_path, mode, graph, out, kind, speed, gait, fps, laps) -> None:
    bpy.ops.wm.read_factory_settings(use_empty=True)
    module = _install(os.path.abspath(zip_path), mode)
    assert module in bpy.context.preferences.addons, f"{module} not enabled"
    obj = _armature(kind)
    # A Blender without one of quadwalk's dependencies (QUADWALK_TEST_HIDE=pygltflib)
    for name in filter(None, os.environ.get("QUADWALK_TEST_HIDE", "").split(",")):
        sys.modules[name] = None
    s = bpy.context.scene.quadwalk
    s.path, s.speed, s.gait, s.fps, s.laps = graph, float(speed), gait, int(fps), float(laps)
    reports = []
    t0 = time.perf_counter()
    try:
        result = bpy.ops.quadwalk.bake_walk()
    except RuntimeError as e:  # an operator that reports ERROR raises in background mode
        result, reports = {"CANCELLED"}, [str(e)]
    seconds = time.perf_counter() - t0
    curves = _curves(obj)
    bones = obj.data.bones
    names = [b.name for b in bones]
    W = np.array(obj.matrix_world)
    rest_world = W @ np.array([np.array(b.matrix_local) for b in bones])
    scene = bpy.context.scene
    frames = np.arange(scene.frame_start, scene.frame_end + 1) if curves else np.zeros(0, int)
    pose_world = np.empty((len(frames), len(bones), 4, 4))
    buf = np.empty(len(bones) * 16, dtype=np.float32)
    for k, f in enumerate(frames):
        scene.frame_set(int(f))
        obj.pose.bones.foreach_get("matrix", buf)
        pose_world[k] = np.array(obj.matrix_world) @ buf.reshape(-1, 4, 4).transpose(0, 2, 1)
    contact = np.zeros((0, 4), bool)
    feet = tops = []
    if curves:
        from quadwalk.blender.keys import bake_armature_keys
        from quadwalk.rig import find_chains, rig_from_rest_matrices

        parents = [b.parent.name if b.parent else None for b in bones]
        local = np.array([np.array(b.matrix_local) for b in bones])
        contact = bake_armature_keys(
            names,
            parents,
            local,
            graph,
            speed=float(speed),
            gait=gait,
            fps=float(fps),
            laps=float(laps),
        ).contact
        index = [-1 if p is None else names.index(p) for p in parents]
        rig = rig_from_rest_matrices(names, index, local, up="z", forward="-y")
        legs = find_chains(rig).legs
        feet = [rig.names[leg.foot] for leg in legs]
        tops = [rig.names[leg.top] for leg in legs]
    np.savez(
        out,
        result=np.array(sorted(result)),
        report=np.array(reports[-1] if reports else ""),
        actions=np.array([a.name for a in bpy.data.actions]),
        curves=np.array([f"{c.data_path}[{c.array_index}]" for c in curves]),
        keys=np.array([len(c.keyframe_points) for c in curves], dtype=int),
        names=np.array(names),
        parents=np.array([names.index(b.parent.name) if b.parent else -1 for b in bones]),
        rest_world=rest_world,
        tails_rest=np.array([W[:3, :3] @ np.array(b.tail_local) + W[:3, 3] for b in bones]),
        frames=frames,
        pose_world=pose_world,
        contact=contact,
        feet=np.array(feet),
        tops=np.array(tops),
        seconds=seconds,
        quadwalk_file=np.array(getattr(sys.modules.get("quadwalk"), "__file__", "") or ""),
    )


if __name__ == "__main__":
    main(*sys.argv[1:10])
