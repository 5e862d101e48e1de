"""Export stage: the dog's mesh and skin weights, and the file formats glTF and BVH.

It owns the procedural dog mesh built around the skeleton's rest pose
(:func:`dog_mesh`), its linear blend skinning (:func:`skin_vertices`, also how
the renderer poses the dog), the binary glTF 2.0 writer (:func:`export_gltf`:
skinned mesh, skeleton, one animation clip and the path as a line) and the BVH
writer (:func:`export_bvh`). It reads an :class:`~quadwalk.animation.Animation`
and nothing upstream of it (the path is re-read from ``Animation.path_json``).
"""

from quadwalk.export.bvh import export_bvh
from quadwalk.export.gltf import export_gltf
from quadwalk.export.mesh import DogMesh, dog_mesh, skin_normals, skin_vertices

__all__ = ["DogMesh", "dog_mesh", "export_bvh", "export_gltf", "skin_normals", "skin_vertices"]
