"""The Blender add-on: a "quadwalk" sidebar panel that bakes a walk onto an armature.

This file becomes ``quadwalk_blender/__init__.py`` in the zip that
``quadwalk blender-addon`` writes (:mod:`quadwalk.blender`); it imports
``bpy`` and runs only inside Blender 4.2 or later. With an armature active,
the panel (3D view > sidebar (N) > quadwalk) takes a path graph file, speed
(m/s), gait, frame rate and laps; "Bake walk" reads the armature's bones
(names, parents, ``bone.matrix_local``), finds the spine, head, tail and four
legs, plans the walk for the rig's own proportions with :func:`quadwalk.rig.drive`
and writes one Action: ``rotation_quaternion`` of every posed bone relative to
its rest pose and ``location`` of the root, one F-curve per channel with all
keys set at once. Errors (a leg it cannot find, a path too tight for the
speed) are reported in Blender's status bar and change nothing.
"""

from __future__ import annotations

import os
import sys

import bpy
import numpy as np
from bpy.props import EnumProperty, FloatProperty, IntProperty, PointerProperty, StringProperty

bl_info = {
    "name": "quadwalk",
    "author": "quadwalk",
    "version": (0, 1, 0),
    "blender": (4, 2, 0),
    "location": "3D View > Sidebar > quadwalk",
    "description": "Walk a rigged quadruped along a path graph of circles and tangents",
    "category": "Animation",
}

_VENDOR = os.path.join(os.path.dirname(os.path.abspath(__file__)), "vendor")

#: Gaits offered in the panel (quadwalk's names; "auto" picks by speed).
_GAITS = ("auto", "walk", "trot", "pace", "canter", "gallop", "transverse-gallop")


def _library():
    """quadwalk's rig API and the Blender keying helpers, from the bundled copy.

    Raises RuntimeError naming the missing module when Blender's Python lacks
    one of quadwalk's dependencies.
    """
    if os.path.isdir(_VENDOR) and _VENDOR not in sys.path:
        sys.path.insert(0, _VENDOR)
    try:
        import scipy  # noqa: F401

        import quadwalk.rig  # noqa: F401 (pygltflib and scipy: fail here, with the hint)
        from quadwalk.blender import keys
    except ImportError as e:
        raise RuntimeError(
            f"quadwalk needs the Python module {e.name!r} in Blender's Python: build the add-on "
            "with its wheels (quadwalk blender-addon --wheel ...), or run Blender's Python "
            f"with -m pip install {e.name}"
        ) from None
    return keys


class QuadwalkSettings(bpy.types.PropertyGroup):
    """The panel's inputs, stored on the scene."""

    path: StringProperty(
        name="Path graph",
        description="quadwalk path graph JSON (circles and tangents)",
        subtype="FILE_PATH",
        default="",
    )
    speed: FloatProperty(
        name="Speed", description="body speed, m/s", default=1.0, min=0.05, max=20.0
    )
    gait: EnumProperty(
        name="Gait",
        items=[(g, g, f"gait: {g}") for g in _GAITS],
        default="walk",
    )
    fps: IntProperty(name="Frame rate", description="frames per second", default=30, min=1)
    laps: FloatProperty(name="Laps", description="laps of a closed graph", default=1.0, min=0.05)
    forward: EnumProperty(
        name="Faces",
        description="the way the rig faces at rest, in armature space",
        items=[
            ("-y", "-Y", "Blender's front view (Rigify meta-rigs)"),
            ("y", "+Y", ""),
            ("x", "+X", ""),
            ("-x", "-X", ""),
            ("auto", "Auto", "tell from the legs: fore legs ahead of hind legs"),
        ],
        default="-y",
    )
    action_name: StringProperty(name="Action", default="quadwalk")


class QUADWALK_OT_bake(bpy.types.Operator):  # noqa: N801 (Blender's naming rule)
    """Bake a quadwalk walk along the path graph onto the active armature"""

    bl_idname = "quadwalk.bake_walk"
    bl_label = "Bake walk"
    bl_options = {"REGISTER", "UNDO"}  # noqa: RUF012 (read by Blender)

    @classmethod
    def poll(cls, context):
        ob = context.active_object
        return ob is not None and ob.type == "ARMATURE"

    def execute(self, context):
        s = context.scene.quadwalk
        ob = context.active_object
        try:
            keys = _library()
            baked = keys.bake_armature_keys(
                names=[b.name for b in ob.data.bones],
                parents=[b.parent.name if b.parent else None for b in ob.data.bones],
                matrix_local=np.array([np.array(b.matrix_local) for b in ob.data.bones]),
                path_graph=bpy.path.abspath(s.path),
                speed=s.speed,
                gait=s.gait,
                fps=float(s.fps),
                laps=s.laps,
                forward=None if s.forward == "auto" else s.forward,
                source=ob.name,
            )
        except Exception as e:  # the library's one-line input errors, missing modules
            self.report({"ERROR"}, str(e))
            return {"CANCELLED"}
        action = write_action(ob, baked, s.action_name, context.scene)
        context.scene.render.fps = s.fps
        context.scene.render.fps_base = 1.0
        context.scene.frame_start = 0
        context.scene.frame_end = baked.frames - 1
        self.report({"INFO"}, f"baked {baked.frames} frames into Action {action.name!r}")
        return {"FINISHED"}


def _curve_maker(action, ob):
    """``new(data_path, index, group)`` making F-curves of ``action`` for ``ob``: in a
    slot's channel bag on Blender 4.4+ (layered actions), on the action before."""
    if hasattr(action, "slots") and hasattr(action, "layers"):
        slot = action.slots.new(id_type="OBJECT", name=ob.name)
        ob.animation_data.action_slot = slot
        strip = action.layers.new("quadwalk").strips.new(type="KEYFRAME")
        curves = strip.channelbag(slot, ensure=True).fcurves
        return lambda path, index, group: curves.new(path, index=index, group_name=group)
    return lambda path, index, group: action.fcurves.new(path, index=index, action_group=group)


def write_action(ob, baked, name: str, scene):
    """A new Action on ``ob`` with one F-curve per baked channel, keys set in bulk.

    ``baked`` is a :class:`quadwalk.blender.keys.ArmatureKeys`; every curve
    gets LINEAR keys at frames 0..F-1 (the motion is sampled at the frame
    rate, so nothing is left to interpolate).
    """
    ob.animation_data_create()
    action = bpy.data.actions.new(name)
    ob.animation_data.action = action
    new_curve = _curve_maker(action, ob)
    linear = bpy.types.Keyframe.bl_rna.properties["interpolation"].enum_items["LINEAR"].value
    frames = np.arange(baked.frames, dtype=np.float64)
    for bone, path, index, values in baked.channels():
        fc = new_curve(f'pose.bones["{bone}"].{path}', index, bone)
        fc.keyframe_points.add(baked.frames)
        co = np.empty((baked.frames, 2), dtype=np.float32)
        co[:, 0] = frames
        co[:, 1] = values
        fc.keyframe_points.foreach_set("co", co.ravel())
        fc.keyframe_points.foreach_set("interpolation", np.full(baked.frames, linear, np.int32))
        fc.update()
    for pb in ob.pose.bones:
        pb.rotation_mode = "QUATERNION"
    scene.frame_set(scene.frame_current)
    return action


class QUADWALK_PT_panel(bpy.types.Panel):  # noqa: N801 (Blender's naming rule)
    bl_label = "quadwalk"
    bl_idname = "QUADWALK_PT_panel"
    bl_space_type = "VIEW_3D"
    bl_region_type = "UI"
    bl_category = "quadwalk"

    def draw(self, context):
        s = context.scene.quadwalk
        col = self.layout.column()
        col.prop(s, "path")
        col.prop(s, "speed")
        col.prop(s, "gait")
        col.prop(s, "fps")
        col.prop(s, "laps")
        col.prop(s, "forward")
        col.prop(s, "action_name")
        ob = context.active_object
        if ob is None or ob.type != "ARMATURE":
            col.label(text="Select an armature", icon="INFO")
        col.operator(QUADWALK_OT_bake.bl_idname, icon="ANIM")


_CLASSES = (QuadwalkSettings, QUADWALK_OT_bake, QUADWALK_PT_panel)


def register():
    for c in _CLASSES:
        bpy.utils.register_class(c)
    bpy.types.Scene.quadwalk = PointerProperty(type=QuadwalkSettings)


def unregister():
    del bpy.types.Scene.quadwalk
    for c in reversed(_CLASSES):
        bpy.utils.unregister_class(c)
