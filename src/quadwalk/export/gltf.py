"""Binary glTF 2.0 (.glb): the skinned dog, its skeleton, one animation clip, the path.

Axes and units. glTF is Y-up, metres; quadwalk is Z-up, metres. Every
position, offset and rotation in the file is converted with the proper
rotation ``C`` (−90° about x) that takes a quadwalk vector ``(x, y, z)`` to
the glTF vector ``(x, z, −y)``: up +z becomes +Y, the dog's forward +x stays
+X and its left +y becomes −Z. A quaternion ``(qx, qy, qz, w)`` becomes
``(qx, qz, −qy, w)``. There is no extra root node: the data itself is Y-up, so
an importer that converts Y-up to Z-up (Blender does) gets quadwalk's world
frame back exactly.

Contents:

- nodes ``0..J-1`` are the skeleton's joints, named exactly as in the
  skeleton, parents before children, each with its rest translation (the
  skeleton offset; the root's is its frame-0 world position) and its frame-0
  local rotation, so viewers that do not play animations show the first frame;
- a node ``dog`` (scene root) with the skinned mesh of
  :func:`quadwalk.export.mesh.dog_mesh`: POSITION, NORMAL, COLOR_0 (linear
  RGB), JOINTS_0, WEIGHTS_0, 32-bit indices, one material whose base colour
  is white so the vertex colours show; the skin lists the J joints with their
  inverse bind matrices (the rest pose: translations by minus each joint's
  rest world position);
- one animation ``walk``: LINEAR samplers on the frame times ``k / fps``,
  the root's translation and every joint's rotation;
- a node ``path`` with a LINE_STRIP mesh of the path the dog walked (from
  ``Animation.path_json``, a point every 2 cm), 2 mm above the ground.
"""

from __future__ import annotations

import os

import numpy as np
import pygltflib as g
from numpy.typing import NDArray

from quadwalk.animation import Animation
from quadwalk.errors import InputError
from quadwalk.export.mesh import DogMesh, dog_mesh
from quadwalk.util import atomic_write

#: quadwalk (Z-up) to glTF (Y-up): (x, y, z) -> (x, z, -y).
C = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, -1.0, 0.0]])

#: Height of the path line above the ground, metres.
PATH_HEIGHT = 0.002
#: Spacing of the path line's points, metres.
PATH_STEP = 0.02


def to_gltf_vectors(v: NDArray) -> NDArray[np.float64]:
    """quadwalk vectors (..., 3) to glTF's Y-up frame, same shape."""
    v = np.asarray(v, dtype=float)
    return np.stack([v[..., 0], v[..., 2], -v[..., 1]], axis=-1)


def from_gltf_vectors(v: NDArray) -> NDArray[np.float64]:
    """glTF Y-up vectors (..., 3) back to quadwalk's Z-up frame, same shape."""
    v = np.asarray(v, dtype=float)
    return np.stack([v[..., 0], -v[..., 2], v[..., 1]], axis=-1)


def to_gltf_quaternions(q: NDArray) -> NDArray[np.float64]:
    """quadwalk quaternions (..., 4) xyzw to glTF's frame (conjugated by ``C``)."""
    q = np.asarray(q, dtype=float)
    return np.stack([q[..., 0], q[..., 2], -q[..., 1], q[..., 3]], axis=-1)


def _continuous(q: NDArray) -> NDArray:
    """Flip quaternions (F, ..., 4) in time so neighbours lie in one hemisphere."""
    if len(q) < 2:
        return q
    d = np.einsum("f...i,f...i->f...", q[1:], q[:-1])
    sign = np.concatenate([np.ones((1, *d.shape[1:])), np.cumprod(np.where(d < 0, -1.0, 1.0), 0)])
    return q * sign[..., None]


def _unit32(v: NDArray) -> NDArray[np.float32]:
    """Unit vectors in float32, renormalised after the cast."""
    v = np.asarray(v, dtype=np.float64)
    v = (v / np.linalg.norm(v, axis=-1, keepdims=True)).astype(np.float32)
    return v / np.linalg.norm(v, axis=-1, keepdims=True).astype(np.float32)


_COMPONENT = {
    np.dtype(np.float32): g.FLOAT,
    np.dtype(np.uint32): g.UNSIGNED_INT,
    np.dtype(np.uint16): g.UNSIGNED_SHORT,
}
_TYPE = {1: g.SCALAR, 2: g.VEC2, 3: g.VEC3, 4: g.VEC4, 16: g.MAT4}


class _Blob:
    """The GLB's binary chunk, with one bufferView and accessor per array."""

    def __init__(self, gltf: g.GLTF2) -> None:
        self.gltf = gltf
        self.parts: list[bytes] = []
        self.offset = 0

    def add(
        self, a: NDArray, *, target: int | None = None, minmax: bool = False, scalar: bool = False
    ) -> int:
        a = np.ascontiguousarray(a)
        n = 1 if scalar or a.ndim == 1 else int(np.prod(a.shape[1:]))
        data = a.tobytes()
        pad = (-len(data)) % 4
        self.gltf.bufferViews.append(
            g.BufferView(buffer=0, byteOffset=self.offset, byteLength=len(data), target=target)
        )
        self.parts.append(data + b"\0" * pad)
        self.offset += len(data) + pad
        flat = a.reshape(len(a), n) if a.size else a.reshape(0, n)
        acc = g.Accessor(
            bufferView=len(self.gltf.bufferViews) - 1,
            componentType=_COMPONENT[a.dtype],
            count=len(a) if not scalar else a.size,
            type=_TYPE[n],
        )
        if minmax:
            acc.min = flat.min(axis=0).astype(float).tolist()
            acc.max = flat.max(axis=0).astype(float).tolist()
        self.gltf.accessors.append(acc)
        return len(self.gltf.accessors) - 1

    def finish(self) -> None:
        blob = b"".join(self.parts)
        self.gltf.buffers.append(g.Buffer(byteLength=len(blob)))
        self.gltf.set_binary_blob(blob)


def _path_points(anim: Animation) -> NDArray[np.float64] | None:
    """The walked path as quadwalk points (N, 3) on the ground, or None without one."""
    path = anim.path
    if path is None:
        return None
    L = path.total_length
    n = int(min(max(np.ceil(L / PATH_STEP), 2), 200_000))
    s = np.linspace(0.0, L, n + 1)
    xy = path.evaluate(s).position
    return np.column_stack([xy, np.full(len(xy), PATH_HEIGHT)])


def gltf_document(anim: Animation, mesh: DogMesh | None = None) -> g.GLTF2:
    """The glTF document (with its binary blob) of an animation; see the module docstring."""
    sk = anim.skeleton
    J = len(sk)
    F = anim.n_frames
    if F < 1:
        raise InputError("the animation has no frames")
    if not (np.isfinite(anim.fps) and anim.fps > 0):
        raise InputError(f"the animation's fps must be positive, got {anim.fps}")
    mesh = dog_mesh(sk) if mesh is None else mesh
    gltf = g.GLTF2(asset=g.Asset(version="2.0", generator="quadwalk"))
    blob = _Blob(gltf)

    q = to_gltf_quaternions(anim.joint_rotation)  # (F, J, 4)
    q = _continuous(q / np.linalg.norm(q, axis=-1, keepdims=True))
    q32 = _unit32(q)
    root_t = to_gltf_vectors(anim.root_position).astype(np.float32)
    offsets = to_gltf_vectors(sk.offsets)

    children: list[list[int]] = [[] for _ in range(J)]
    for j, p in enumerate(sk.parents):
        if p >= 0:
            children[p].append(j)
    for j, name in enumerate(sk.names):
        t = root_t[0] if sk.parents[j] < 0 else offsets[j]
        gltf.nodes.append(
            g.Node(
                name=name,
                translation=[float(x) for x in t],
                rotation=[float(x) for x in q32[0, j]],
                children=children[j] or None,
            )
        )
    roots = [j for j in range(J) if sk.parents[j] < 0]

    # The skinned dog.
    gltf.materials.append(
        g.Material(
            name="dog (vertex colours)",
            pbrMetallicRoughness=g.PbrMetallicRoughness(
                baseColorFactor=[1.0, 1.0, 1.0, 1.0], metallicFactor=0.0, roughnessFactor=0.85
            ),
        )
    )
    attrs = g.Attributes(
        POSITION=blob.add(
            to_gltf_vectors(mesh.positions).astype(np.float32), target=g.ARRAY_BUFFER, minmax=True
        ),
        NORMAL=blob.add(_unit32(to_gltf_vectors(mesh.normals)), target=g.ARRAY_BUFFER),
        COLOR_0=blob.add(mesh.colors.astype(np.float32), target=g.ARRAY_BUFFER),
        JOINTS_0=blob.add(mesh.joints.astype(np.uint16), target=g.ARRAY_BUFFER),
        WEIGHTS_0=blob.add(mesh.weights.astype(np.float32), target=g.ARRAY_BUFFER),
    )
    indices = blob.add(
        mesh.indices.astype(np.uint32).reshape(-1), target=g.ELEMENT_ARRAY_BUFFER, minmax=True
    )
    gltf.meshes.append(
        g.Mesh(
            name="dog",
            primitives=[
                g.Primitive(attributes=attrs, indices=indices, material=0, mode=g.TRIANGLES)
            ],
        )
    )
    ibm = np.tile(np.eye(4), (J, 1, 1))
    ibm[:, :3, 3] = -to_gltf_vectors(sk.rest_positions)
    ibm_acc = blob.add(np.transpose(ibm, (0, 2, 1)).reshape(J, 16).astype(np.float32))
    gltf.skins.append(
        g.Skin(name="dog", joints=list(range(J)), inverseBindMatrices=ibm_acc, skeleton=roots[0])
    )
    dog_node = len(gltf.nodes)
    gltf.nodes.append(g.Node(name="dog", mesh=0, skin=0))
    scene_nodes = [*roots, dog_node]

    # The path as a line strip.
    pts = _path_points(anim)
    if pts is not None:
        gltf.materials.append(
            g.Material(
                name="path",
                pbrMetallicRoughness=g.PbrMetallicRoughness(
                    baseColorFactor=[0.55, 0.05, 0.03, 1.0], metallicFactor=0.0, roughnessFactor=1.0
                ),
            )
        )
        pos = blob.add(to_gltf_vectors(pts).astype(np.float32), target=g.ARRAY_BUFFER, minmax=True)
        gltf.meshes.append(
            g.Mesh(
                name="path",
                primitives=[
                    g.Primitive(
                        attributes=g.Attributes(POSITION=pos),
                        material=len(gltf.materials) - 1,
                        mode=g.LINE_STRIP,
                    )
                ],
            )
        )
        scene_nodes.append(len(gltf.nodes))
        gltf.nodes.append(g.Node(name="path", mesh=len(gltf.meshes) - 1))

    # The animation clip: root translation and every joint's rotation.
    times = (np.arange(F) / anim.fps).astype(np.float32)
    t_acc = blob.add(times, minmax=True)
    samplers = [g.AnimationSampler(input=t_acc, output=blob.add(root_t), interpolation="LINEAR")]
    channels = [
        g.AnimationChannel(
            sampler=0, target=g.AnimationChannelTarget(node=roots[0], path="translation")
        )
    ]
    for j in range(J):
        samplers.append(
            g.AnimationSampler(
                input=t_acc,
                output=blob.add(np.ascontiguousarray(q32[:, j])),
                interpolation="LINEAR",
            )
        )
        channels.append(
            g.AnimationChannel(
                sampler=len(samplers) - 1, target=g.AnimationChannelTarget(node=j, path="rotation")
            )
        )
    gltf.animations.append(g.Animation(name="walk", samplers=samplers, channels=channels))

    gltf.scenes.append(
        g.Scene(
            name="quadwalk",
            nodes=scene_nodes,
            extras={
                "generator": "quadwalk",
                "axes": "glTF (x, y, z) = quadwalk (x, z, -y); quadwalk is Z-up, dog faces +x",
                "fps": float(anim.fps),
                "frames": int(F),
            },
        )
    )
    gltf.scene = 0
    blob.finish()
    return gltf


def export_gltf(anim: Animation, out: str | os.PathLike[str], mesh: DogMesh | None = None) -> None:
    """Write ``anim`` as a binary glTF 2.0 file (.glb), atomically.

    Parameters
    ----------
    anim : Animation
    out : path
        The .glb to write; replaced only once the new file is complete.
    mesh : DogMesh, optional
        The skinned mesh; by default :func:`~quadwalk.export.mesh.dog_mesh` of
        the animation's skeleton.
    """
    chunks = gltf_document(anim, mesh).save_to_bytes()
    with atomic_write(out, "wb") as f:
        for c in chunks:
            f.write(c)
