"""Your own quadruped: read a skinned glTF rig, find its chains, drive it, write it back.

The API (issue 11)::

    from quadwalk.rig import read_rig, find_chains, drive, write_gltf_clip
    rig = read_rig("dog.glb")               # Rig: bones in quadwalk's frame (z up, +x forward)
    chains = find_chains(rig)               # spine, neck, tail, legs LF RF LH RH
    motion = drive(rig, chains, quadwalk.load_path_graph("examples/fig2.json"),
                   speed=1.0, gait="walk", fps=60)
    write_gltf_clip("dog.glb", motion, "dog_walk.glb")   # the file back + one clip

* :class:`Rig`, :func:`rig_from_rest_matrices` (Blender: ``bone.matrix_local``,
  ``up="z"``, ``forward="-y"`` for Rigify) — :mod:`quadwalk.rig.skeleton`;
* :func:`read_rig`, :func:`write_gltf_clip` — :mod:`quadwalk.rig.gltf`;
* :func:`find_chains`, :class:`Chains`, :class:`Leg`, :func:`load_rig_map`
  — :mod:`quadwalk.rig.chains`;
* :func:`drive`, :class:`RigMotion`, :func:`measure`, :func:`world_transforms`
  — :mod:`quadwalk.rig.drive`;
* :func:`motion_to_animation` (for .npz / .bvh), :func:`blender_pose`
  (pose-bone quaternions for the add-on) — :mod:`quadwalk.rig.convert`;
* ``max_speed``, ``min_turning_radius`` (the rig's own limits) —
  :mod:`quadwalk.rig.limits`; ``quadwalk walk --rig`` — :mod:`quadwalk.rig.cli`.

Names as in the interface of issue 11; additions: ``drive`` also takes
``start_stop``, ``budget`` and ``names`` (as :func:`quadwalk.animate.walk`), and
a path graph file name; ``find_chains`` takes ``where`` (how messages name
the map); the Blender helper is ``blender_pose`` (returns ``(w, x, y, z)``
pose-bone rotations relative to rest, and the root's location).

Conventions: ``RigMotion.local_rotation`` (F, B, 4) is (x, y, z, w) in each
bone's parent frame, the file's own convention (so it is also what glTF's
node rotation takes); ``root_translation`` (F, 3) is the root bone's
translation in its parent (root) space; ``foot_target`` (F, 4, 3) is in the
file's world frame. The path lies in the file's world where it was designed,
whichever way the rig faces at rest: a path point (x, y) is at glTF
(x, ·, −y) and at a Blender armature's (x, y) (``Rig.world``, ``Rig.placed``).
A foot's contact point is the head of its leg's last bone (``Leg.foot``).
"""

from quadwalk.rig.chains import Chains, Leg, find_chains, load_rig_map
from quadwalk.rig.convert import blender_pose, motion_to_animation
from quadwalk.rig.drive import RigMotion, drive, measure, world_transforms
from quadwalk.rig.gltf import read_rig, write_gltf_clip
from quadwalk.rig.skeleton import Rig, rig_from_rest_matrices

__all__ = [
    "Chains",
    "Leg",
    "Rig",
    "RigMotion",
    "blender_pose",
    "drive",
    "find_chains",
    "load_rig_map",
    "measure",
    "motion_to_animation",
    "read_rig",
    "rig_from_rest_matrices",
    "world_transforms",
    "write_gltf_clip",
]
