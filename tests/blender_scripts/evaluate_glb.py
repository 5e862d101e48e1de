"""Import a .glb in headless Blender and write Blender's own evaluation of it to .npz.

    python tests/blender_scripts/evaluate_glb.py IN.glb OUT.npz FPS [BONE,BONE,...] [MESHFRAMES]

The scene's frame rate is set to FPS before the import, so the importer puts
the clip's key at time t on frame ``start + t * FPS``. With no animation in
the file only the rest pose is read. Written arrays (world frame = Blender's,
Z up, metres):

- ``names`` (B,) bone names, ``parents`` (B,) parent index or -1, as imported;
- ``rest_world`` (B, 4, 4): each bone's rest matrix in the world
  (armature object world matrix times ``bone.matrix_local``);
- ``actions`` (A,) names of the imported actions, ``frame_start`` the first frame;
- ``frames`` (F,) the frames stepped (every frame of the clip), ``time`` (F,) s;
- ``heads`` (F, B, 3): every bone's head in the world at every frame;
- ``pose_world`` (F, S, 4, 4): the world matrices of the S bones named on the
  command line (``selected`` (S,) their names), for carrying rest points;
- ``mesh_rest`` (V, 3): the undeformed vertices of every mesh in the world
  (not the importer's bone-display shape),
  concatenated, ``mesh_faces`` (P,) polygon count per mesh, ``mesh_names``;
- ``mesh_frames`` (K,), ``mesh_posed`` (K, V, 3): the evaluated (skinned)
  vertices at the frames listed in MESHFRAMES (comma separated clip frame
  offsets from the start; empty for none).
"""

from __future__ import annotations

import sys

import bpy
import numpy as np


def _matrices(pose_bones, n: int) -> np.ndarray:
    buf = np.empty(n * 16, dtype=np.float32)
    pose_bones.foreach_get("matrix", buf)
    # foreach_get flattens Blender's column-major storage: transpose back
    return buf.reshape(n, 4, 4).transpose(0, 2, 1).astype(np.float64)


def _mesh_points(obj, depsgraph=None) -> np.ndarray:
    src = obj.evaluated_get(depsgraph) if depsgraph is not None else obj
    me = src.to_mesh() if depsgraph is not None else obj.data
    co = np.empty(len(me.vertices) * 3)
    me.vertices.foreach_get("co", co)
    M = np.array(src.matrix_world)
    if depsgraph is not None:
        src.to_mesh_clear()
    return co.reshape(-1, 3) @ M[:3, :3].T + M[:3, 3]


def evaluate(src: str, out: str, fps: float, selected: list[str], mesh_frames: list[int]) -> None:
    bpy.ops.wm.read_factory_settings(use_empty=True)
    scene = bpy.context.scene
    scene.render.fps = round(fps)
    scene.render.fps_base = round(fps) / fps
    bpy.ops.import_scene.gltf(filepath=src)
    arms = [o for o in scene.objects if o.type == "ARMATURE"]
    if len(arms) != 1:
        raise SystemExit(f"{src}: expected one armature, found {len(arms)}")
    arm = arms[0]
    # the importer adds a mesh for drawing bones (a custom shape): not the file's
    shapes = {pb.custom_shape.name for pb in arm.pose.bones if pb.custom_shape is not None}
    meshes = sorted(
        (o for o in scene.objects if o.type == "MESH" and o.name not in shapes),
        key=lambda o: o.name,
    )
    bones = arm.data.bones
    names = [b.name for b in bones]
    index = {n: i for i, n in enumerate(names)}
    missing = [n for n in selected if n not in index]
    if missing:
        raise SystemExit(f"{src}: no bones {missing}")
    parents = [index[b.parent.name] if b.parent else -1 for b in bones]
    W0 = np.array(arm.matrix_world)
    local = np.array([np.array(b.matrix_local) for b in bones])
    rest_world = W0 @ local
    mesh_rest = np.concatenate([_mesh_points(m) for m in meshes]) if meshes else np.zeros((0, 3))
    actions = [a.name for a in bpy.data.actions]
    ad = arm.animation_data
    if ad is not None and ad.action is not None:
        start, end = (round(f) for f in ad.action.frame_range)
    else:
        start = end = scene.frame_current
    frames = np.arange(start, end + 1)
    sel = [index[n] for n in selected]
    heads = np.empty((len(frames), len(bones), 3))
    pose_world = np.empty((len(frames), len(sel), 4, 4))
    posed = []
    depsgraph = bpy.context.evaluated_depsgraph_get()
    for k, f in enumerate(frames):
        scene.frame_set(int(f))
        W = np.array(arm.matrix_world)
        M = W @ _matrices(arm.pose.bones, len(bones))
        heads[k] = M[:, :3, 3]
        pose_world[k] = M[sel]
        if int(f - start) in mesh_frames:
            posed.append(np.concatenate([_mesh_points(m, depsgraph) for m in meshes]))
    np.savez(
        out,
        names=np.array(names),
        parents=np.array(parents),
        rest_world=rest_world,
        actions=np.array(actions),
        frame_start=start,
        frames=frames,
        time=(frames - start) / fps,
        heads=heads,
        selected=np.array(selected),
        pose_world=pose_world,
        mesh_rest=mesh_rest,
        mesh_faces=np.array([len(m.data.polygons) for m in meshes]),
        mesh_names=np.array([m.name for m in meshes]),
        mesh_frames=np.array([f for f in mesh_frames if start + f <= end], dtype=int),
        mesh_posed=np.array(posed) if posed else np.zeros((0, len(mesh_rest), 3)),
    )


if __name__ == "__main__":
    a = sys.argv[1:]
    sel = [s for s in (a[3].split(",") if len(a) > 3 else []) if s]
    mf = [int(s) for s in (a[4].split(",") if len(a) > 4 else []) if s]
    evaluate(a[0], a[1], float(a[2]), sel, mf)
