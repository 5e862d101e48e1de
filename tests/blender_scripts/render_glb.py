"""Render a .glb in headless Blender with the Workbench engine, for looking at rigs.

    python tests/blender_scripts/render_glb.py IN.glb OUT.png [FRAME] [WIDTHxHEIGHT]

The camera looks at the skinned meshes' bounding box (evaluated at FRAME, default
the scene's start) from the front left and above; the ground is a grey plane.
"""

from __future__ import annotations

import math
import sys

import bpy
import numpy as np
from mathutils import Vector


def render(src: str, out: str, frame: int | None = None, size: str = "960x540") -> None:
    bpy.ops.wm.read_factory_settings(use_empty=True)
    bpy.ops.import_scene.gltf(filepath=src)
    scene = bpy.context.scene
    if frame is not None:
        scene.frame_set(frame)
    dg = bpy.context.evaluated_depsgraph_get()
    pts = []
    for ob in scene.objects:
        if ob.type == "MESH":
            ev = ob.evaluated_get(dg)
            me = ev.to_mesh()
            co = np.empty(len(me.vertices) * 3)
            me.vertices.foreach_get("co", co)
            M = np.array(ev.matrix_world)
            co = co.reshape(-1, 3) @ M[:3, :3].T + M[:3, 3]
            pts.append(co)
            ev.to_mesh_clear()
    pts = np.concatenate(pts)
    lo, hi = pts.min(0), pts.max(0)
    centre = (lo + hi) / 2
    extent = float(np.linalg.norm(hi - lo))
    bpy.ops.mesh.primitive_plane_add(size=extent * 6, location=(centre[0], centre[1], 0.0))
    cam_data = bpy.data.cameras.new("cam")
    cam = bpy.data.objects.new("cam", cam_data)
    scene.collection.objects.link(cam)
    direction = Vector((-0.9, -1.1, 0.55)).normalized()
    cam.location = Vector(centre.tolist()) + direction * extent * 1.5
    cam.rotation_euler = (-direction).to_track_quat("-Z", "Y").to_euler()
    cam_data.lens = 40
    scene.camera = cam
    scene.render.engine = "BLENDER_WORKBENCH"
    scene.display.shading.light = "STUDIO"
    scene.display.shading.color_type = "MATERIAL"
    scene.display.shading.show_shadows = True
    scene.display.shading.show_cavity = True
    w, h = (int(v) for v in size.split("x"))
    scene.render.resolution_x, scene.render.resolution_y = w, h
    scene.render.resolution_percentage = 100
    scene.render.filepath = out
    scene.render.image_settings.file_format = "PNG"
    bpy.ops.render.render(write_still=True)
    _ = math


if __name__ == "__main__":
    a = sys.argv[1:]
    render(a[0], a[1], int(a[2]) if len(a) > 2 else None, a[3] if len(a) > 3 else "960x540")
