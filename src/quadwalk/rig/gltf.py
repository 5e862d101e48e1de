"""Skinned glTF 2.0 rigs: reading the skeleton, and writing the file back with one new clip.

Reading (:func:`read_rig`) takes the skin with the most joints; its joints
are the rig's bones, their node TRS the rest pose, the node names the bone
names. glTF is +Y up; the facing direction is found from the legs (fore legs
ahead of hind legs, :func:`quadwalk.rig.chains.facing`), so a rig exported
facing +Z (the glTF convention), -Z or +X all work.

Writing (:func:`write_gltf_clip`) edits the JSON as plain data: it appends
one animation, one accessor per channel, one buffer view and the clip's
bytes at the end of the binary chunk (or, for a .gltf, one new buffer with
a data URI). Everything else — meshes, materials, skins, nodes, names,
extensions, every existing byte of the buffers — stays as it was.
"""

from __future__ import annotations

import base64
import json
import os
import struct
from pathlib import Path as FilePath
from typing import TYPE_CHECKING, Any

import numpy as np
import pygltflib
from numpy.typing import NDArray

from quadwalk.errors import InputError
from quadwalk.rig.skeleton import Rig, axis_vector, compose, decompose, frame_rotation
from quadwalk.util import atomic_path

if TYPE_CHECKING:
    from quadwalk.rig.drive import RigMotion

_GLB_MAGIC = 0x46546C67
_JSON_CHUNK = 0x4E4F534A
_BIN_CHUNK = 0x004E4942


def _node_matrix(node: pygltflib.Node) -> NDArray[np.float64]:
    if node.matrix is not None:
        return np.asarray(node.matrix, dtype=float).reshape(4, 4).T  # column-major
    t = np.asarray(node.translation if node.translation is not None else [0, 0, 0], float)
    q = np.asarray(node.rotation if node.rotation is not None else [0, 0, 0, 1], float)
    s = np.asarray(node.scale if node.scale is not None else [1, 1, 1], float)
    return compose(t, q, s)


def read_rig(
    path: str | os.PathLike[str], *, forward: str | None = None, shown: str | None = None
) -> Rig:
    """The skeleton of a skinned .glb/.gltf file.

    Parameters
    ----------
    path : path of a .glb or .gltf file
    forward : str or None
        The rig's facing axis in the file (``"z"``, ``"-z"``, ``"x"``, ...);
        default found from its legs.
    shown : str or None
        How messages (and ``Rig.source``) call the file; default its path.

    Raises
    ------
    InputError
        Unreadable file, no skin, a joint hierarchy broken by non-joint nodes.
    """
    name = shown or os.fspath(path)
    try:
        doc = pygltflib.GLTF2().load(os.fspath(path))
    except FileNotFoundError:
        raise InputError(f"{name}: no such file") from None
    except Exception as e:  # pygltflib raises bare exceptions on bad files
        raise InputError(f"{name}: not a readable glTF file ({type(e).__name__}: {e})") from None
    if doc is None or not doc.skins:
        raise InputError(f"{name}: the file has no skin (a rigged, skinned mesh is needed)")
    skin = max(doc.skins, key=lambda sk: len(sk.joints or []))
    joints = list(skin.joints or [])
    parent_node = {c: i for i, n in enumerate(doc.nodes) for c in (n.children or [])}
    jset = set(joints)
    jparent = {}
    for j in joints:
        p = parent_node.get(j)
        jparent[j] = p if p in jset else None
    roots = [j for j in joints if jparent[j] is None]
    root_spaces = {parent_node.get(j) for j in roots}
    if len(root_spaces) > 1:
        raise InputError(f"{name}: the skin's root joints have different parent nodes")
    # The root space: the world transform of the root joints' common parent node.
    P = np.eye(4)
    p = root_spaces.pop()
    while p is not None:
        P = _node_matrix(doc.nodes[p]) @ P
        p = parent_node.get(p)
    depth = {}
    for j in joints:
        d, k = 0, j
        while jparent[k] is not None:
            k = jparent[k]
            d += 1
        depth[j] = d
    order = sorted(joints, key=lambda j: depth[j])
    idx = {j: i for i, j in enumerate(order)}
    names = []
    for j in order:
        n = doc.nodes[j].name
        names.append(n if n else f"node{j}")
    parents = np.array([-1 if jparent[j] is None else idx[jparent[j]] for j in order], np.intp)
    local = np.stack([_node_matrix(doc.nodes[j]) for j in order])
    t, q, s = decompose(local)
    base = np.eye(4)
    base[:3, :3] = frame_rotation("y", "z")
    base = base @ P
    # The walk is written in glTF's world as quadwalk (x, y, z) = glTF (x, -z, y), the
    # Y-up -> Z-up of quadwalk.export.gltf: Blender's importer then shows the path where
    # it was designed, whatever way the rig faces at rest.
    world = frame_rotation("y", "x")
    frame = frame_rotation("y", "z")
    rig = Rig(tuple(names), parents, t, q, s, base, tuple(order), name, frame, world)
    from quadwalk.rig.chains import facing

    if forward is None:
        yaw = facing(rig)
    else:
        # ``forward`` is a glTF world axis; seen after the Y-up -> Z-up turn:
        f = frame_rotation("y", "z") @ axis_vector(forward, "forward")
        yaw = float(np.arctan2(f[1], f[0]))
    c, s_ = np.cos(-yaw), np.sin(-yaw)
    return rig.turned(np.array([[c, -s_, 0.0], [s_, c, 0.0], [0.0, 0.0, 1.0]]))


def _read_container(src: str) -> tuple[dict[str, Any], bytes | None]:
    """The JSON of a .glb/.gltf and the GLB binary chunk (None for .gltf)."""
    try:
        data = FilePath(src).read_bytes()
    except OSError as e:
        raise InputError(f"{src}: cannot read: {e.strerror}") from None
    if data[:4] == struct.pack("<I", _GLB_MAGIC):
        _, _, length = struct.unpack_from("<III", data, 0)
        off = 12
        doc, blob = None, None
        while off < min(length, len(data)):
            clen, ctype = struct.unpack_from("<II", data, off)
            chunk = data[off + 8 : off + 8 + clen]
            if ctype == _JSON_CHUNK:
                doc = json.loads(chunk.decode("utf-8"))
            elif ctype == _BIN_CHUNK and blob is None:
                blob = bytes(chunk)
            off += 8 + clen
        if doc is None:
            raise InputError(f"{src}: GLB without a JSON chunk")
        return doc, blob if blob is not None else b""
    try:
        return json.loads(data.decode("utf-8")), None
    except (UnicodeDecodeError, json.JSONDecodeError) as e:
        raise InputError(f"{src}: not a glTF file: {e}") from None


def _pad(b: bytes, fill: bytes = b"\0") -> bytes:
    return b + fill * (-len(b) % 4)


def clip_channels(rig: Rig, motion: RigMotion) -> list[int]:
    """Bones whose rotation the clip animates: those that leave their rest rotation."""
    q = motion.local_rotation
    rest = rig.rest_rotation[None]
    dot = np.abs(np.einsum("fbi,fbi->fb", q, np.broadcast_to(rest, q.shape)))
    moved = np.flatnonzero(np.any(dot < 1.0 - 1e-12, axis=0))
    return [int(b) for b in moved]


def write_gltf_clip(
    src_path: str | os.PathLike[str],
    motion: RigMotion,
    out_path: str | os.PathLike[str],
    name: str = "quadwalk",
) -> None:
    """Write ``src_path`` back to ``out_path`` with one new animation ``name``.

    The clip has LINEAR samplers on ``motion.time``: the rotation of every
    bone the motion turns and the translation of the root bones, in the
    file's own node frames. Atomic: a failure leaves no partial file.
    """
    src, out = os.fspath(src_path), os.fspath(out_path)
    rig = motion.rig
    if not rig.nodes or min(rig.nodes) < 0:
        raise InputError(f"{src}: the motion's rig was not read from a glTF file")
    doc, blob = _read_container(src)
    glb_out = out.lower().endswith(".glb")
    if blob is None and glb_out:
        raise InputError(f"{out}: a .gltf rig is written back as .gltf (got a .glb output name)")
    if blob is not None and not glb_out:
        raise InputError(f"{out}: a .glb rig is written back as .glb")
    external = [
        b["uri"] for b in doc.get("buffers", []) if not b.get("uri", "data:").startswith("data:")
    ]
    if (
        blob is None
        and external
        and FilePath(out).resolve().parent != FilePath(src).resolve().parent
    ):
        raise InputError(
            f"{out}: write it beside {src}: its buffers are separate files ({', '.join(external)})"
        )
    nodes = doc.get("nodes", [])
    if len(nodes) <= max(rig.nodes) or any(
        nodes[n].get("name", f"node{n}") != rig.names[i] for i, n in enumerate(rig.nodes)
    ):
        raise InputError(f"{src}: the file's nodes are not the rig the motion was made for")

    bones = clip_channels(rig, motion)
    roots = [int(b) for b in np.flatnonzero(rig.parents < 0)]
    time = np.asarray(motion.time, np.float32)
    arrays: list[tuple[NDArray[np.float32], str]] = [(time, "SCALAR")]
    channels = []
    q = motion.local_rotation
    for b in bones:
        qb = q[:, b].astype(np.float64)
        # Neighbouring keys on the same hemisphere: LINEAR slerp takes the short way.
        sign = np.sign(np.einsum("fi,fi->f", qb[1:], qb[:-1]))
        sign[sign == 0] = 1.0
        qb[1:] *= np.cumprod(sign)[:, None]
        qb /= np.linalg.norm(qb, axis=1, keepdims=True)
        arrays.append((qb.astype(np.float32), "VEC4"))
        channels.append((rig.nodes[b], "rotation"))
    arrays.append((np.asarray(motion.root_translation, np.float32), "VEC3"))
    channels.append((rig.nodes[roots[0]], "translation"))

    payload = b"".join(a.tobytes() for a, _ in arrays)
    doc.setdefault("buffers", [])
    doc.setdefault("bufferViews", [])
    doc.setdefault("accessors", [])
    doc.setdefault("animations", [])
    if blob is not None:
        if not doc["buffers"]:
            doc["buffers"].append({"byteLength": 0})
        buf = 0
        start = len(_pad(blob))
        blob = _pad(blob) + payload
        doc["buffers"][0]["byteLength"] = len(blob)
    else:
        buf = len(doc["buffers"])
        start = 0
        uri = "data:application/octet-stream;base64," + base64.b64encode(payload).decode()
        doc["buffers"].append({"byteLength": len(payload), "uri": uri})
    view = len(doc["bufferViews"])
    doc["bufferViews"].append({"buffer": buf, "byteOffset": start, "byteLength": len(payload)})
    first = len(doc["accessors"])
    off = 0
    for a, kind in arrays:
        acc: dict[str, Any] = {
            "bufferView": view,
            "byteOffset": off,
            "componentType": 5126,
            "count": int(a.shape[0]),
            "type": kind,
        }
        if kind == "SCALAR":
            acc["min"] = [float(a.min())]
            acc["max"] = [float(a.max())]
        doc["accessors"].append(acc)
        off += a.nbytes
    samplers = [
        {"input": first, "output": first + 1 + k, "interpolation": "LINEAR"}
        for k in range(len(channels))
    ]
    chans = [
        {"sampler": k, "target": {"node": node, "path": path}}
        for k, (node, path) in enumerate(channels)
    ]
    doc["animations"].append({"name": name, "samplers": samplers, "channels": chans})

    text = json.dumps(doc, separators=(",", ":")).encode("utf-8")
    with atomic_path(out) as tmp:
        if blob is None:
            tmp.write_bytes(text)
        else:
            jchunk = _pad(text, b" ")
            body = struct.pack("<II", len(jchunk), _JSON_CHUNK) + jchunk
            body += struct.pack("<II", len(blob), _BIN_CHUNK) + blob
            head = struct.pack("<III", _GLB_MAGIC, 2, 12 + len(body))
            tmp.write_bytes(head + body)
