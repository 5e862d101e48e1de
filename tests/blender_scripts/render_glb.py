"""Render a .glb in headless Blender with the Workbench engine, for looking at rigs.

    python tests/blender_scripts/render_glb.py IN.glb OUT.png [FRAME] [WxH] [PATH.npy] [VIEW]

The camera looks at the skinned meshes (evaluated at FRAME, default the clip's
first) from the direction VIEW = ``VX,VY,VZ`` (default front left and above);
the ground is a grey plane; PATH.npy (N, 2) ground points, Blender world
metres, are drawn as a thin red line. OUT.png must be an absolute path.
"""

from __future__ import annotations

import sys

import bpy
import numpy as np
from mathutils import Vector

#: Workbench object colours (linear RGBA).
SKIN = (0.45, 0.28, 0.15, 1.0)
GROUND = (0.55, 0.55, 0.52, 1.0)
PATH = (0.8, 0.1, 0.05, 1.0)


def _path_curve(points: np.ndarray, z: float = 0.004) -> None:
    curve = bpy.data.curves.new("path", "CURVE")
    curve.dimensions = "3D"
    curve.bevel_depth = 0.01
    spline = curve.splines.new("POLY")
    spline.points.add(len(points) - 1)
    co = np.column_stack([points, np.full(len(points), z), np.ones(len(points))])
    spline.points.foreach_set("co", co.ravel())
    ob = bpy.data.objects.new("path", curve)
    ob.color = PATH
    bpy.context.scene.collection.objects.link(ob)


def render(
    src: str, out: str, frame: int | None, size: str, path: str | None, view=(-0.9, -1.1, 0.6)
) -> None:
    bpy.ops.wm.read_factory_settings(use_empty=True)
    bpy.ops.import_scene.gltf(filepath=src)
    scene = bpy.context.scene
    arm = next(o for o in scene.objects if o.type == "ARMATURE")
    shapes = {pb.custom_shape.name for pb in arm.pose.bones if pb.custom_shape is not None}
    meshes = [o for o in scene.objects if o.type == "MESH" and o.name not in shapes]
    if arm.animation_data and arm.animation_data.action:
        start = round(arm.animation_data.action.frame_range[0])
        scene.frame_set(start + (frame or 0))
    dg = bpy.context.evaluated_depsgraph_get()
    pts = []
    for ob in meshes:
        ob.color = SKIN
        ev = ob.evaluated_get(dg)
        me = ev.to_mesh()
        co = np.empty(len(me.vertices) * 3)
        me.vertices.foreach_get("co", co)
        M = np.array(ev.matrix_world)
        pts.append(co.reshape(-1, 3) @ M[:3, :3].T + M[:3, 3])
        ev.to_mesh_clear()
    pts = np.concatenate(pts)
    lo, hi = pts.min(0), pts.max(0)
    centre = (lo + hi) / 2
    extent = float(np.linalg.norm(hi - lo))
    bpy.ops.mesh.primitive_plane_add(size=extent * 8, location=(centre[0], centre[1], 0.0))
    bpy.context.active_object.color = GROUND
    if path:
        _path_curve(np.load(path))
    cam_data = bpy.data.cameras.new("cam")
    cam = bpy.data.objects.new("cam", cam_data)
    scene.collection.objects.link(cam)
    direction = Vector(view).normalized()
    cam.location = Vector(centre.tolist()) + direction * extent * 1.6
    cam.rotation_euler = (-direction).to_track_quat("-Z", "Y").to_euler()
    cam_data.lens = 40
    scene.camera = cam
    scene.render.engine = "BLENDER_WORKBENCH"
    shading = scene.display.shading
    shading.light = "STUDIO"
    shading.color_type = "OBJECT"
    shading.show_shadows = True
    shading.show_cavity = True
    w, h = (int(v) for v in size.split("x"))
    scene.render.resolution_x, scene.render.resolution_y = w, h
    scene.render.resolution_percentage = 100
    scene.render.filepath = out
    scene.render.image_settings.file_format = "PNG"
    bpy.ops.render.render(write_still=True)


if __name__ == "__main__":
    a = sys.argv[1:]
    render(
        a[0],
        a[1],
        int(a[2]) if len(a) > 2 else None,
        a[3] if len(a) > 3 else "960x540",
        a[4] if len(a) > 4 else None,
        tuple(float(v) for v in a[5].split(",")) if len(a) > 5 else (-0.9, -1.1, 0.6),
    )
