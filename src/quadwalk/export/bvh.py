"""BVH (Biovision hierarchy) export of the skeleton motion.

Axes. With ``up="z"`` (the default) the file uses quadwalk's world frame
unchanged: Z up, the dog walking forward along its local +X, +Y its left,
the ground the X-Y plane. With ``up="y"`` (what most BVH tools expect) every
position, offset and rotation is converted with the proper rotation that
takes quadwalk ``(x, y, z)`` to ``(x, z, -y)``: Y up, forward still +X, the
dog's left −Z.

Units. ``units="m"`` (default) writes metres, ``units="cm"`` centimetres;
angles are always degrees.

HIERARCHY: every joint of the skeleton under its own name, children in
skeleton order, ``OFFSET`` the rest translation from the parent (the root's
is zero: its position is in the channels). Leaf joints end in an ``End
Site``: for the paws a toe 5 cm forward, for the head the snout 20 cm
forward, elsewhere the bone continued by half its length (sizes scaled by
the dog's size).

MOTION: the root has ``Xposition Yposition Zposition Zrotation Xrotation
Yrotation``, every other joint ``Zrotation Xrotation Yrotation``. A joint's
local rotation matrix is ``R = Rz(a) Rx(b) Ry(c)`` for the three values
``a b c`` in channel order (intrinsic Z-X-Y, the usual BVH reading), applied
to column vectors; a joint's world transform is its parent's times
``T(offset) R`` (the root's: ``T(position) R``). Each angle channel is
unwrapped over time, so it never jumps by 360°. ``Frame Time`` is ``1/fps``.
"""

from __future__ import annotations

import os
import warnings
from typing import IO

import numpy as np
from numpy.typing import NDArray
from scipy.spatial.transform import Rotation

from quadwalk.animation import Animation
from quadwalk.errors import InputError
from quadwalk.util import atomic_write

#: Euler order of every joint's rotation channels (intrinsic, as written).
EULER_ORDER = "ZXY"
UNITS = {"m": 1.0, "cm": 100.0}
_UP = {
    "z": np.eye(3),
    "y": np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, -1.0, 0.0]]),
}


def _order(parents: NDArray) -> list[int]:
    """Joints in depth-first order (how BVH lays out channels), children in skeleton order."""
    kids: list[list[int]] = [[] for _ in parents]
    roots = []
    for j, p in enumerate(parents):
        (kids[p] if p >= 0 else roots).append(j)
    out: list[int] = []
    stack = roots[::-1]
    while stack:
        j = stack.pop()
        out.append(j)
        stack.extend(kids[j][::-1])
    return out


def _end_site(anim: Animation, j: int) -> NDArray[np.float64]:
    """End Site offset of leaf joint ``j``, quadwalk frame, metres."""
    sk = anim.skeleton
    name = sk.names[j]
    if name.endswith("_paw"):
        return np.array([0.05, 0.0, 0.0]) * sk.size
    if name == "head":
        return np.array([0.20, 0.0, 0.0]) * sk.size
    return 0.5 * sk.offsets[j]


def bvh_text_hierarchy(anim: Animation, *, units: str = "m", up: str = "z") -> str:
    """The HIERARCHY section; see the module docstring."""
    sk = anim.skeleton
    k, C = UNITS[units], _UP[up]
    kids: list[list[int]] = [[] for _ in sk.names]
    for j, p in enumerate(sk.parents):
        if p >= 0:
            kids[p].append(j)
    lines = ["HIERARCHY"]

    def fmt(v: NDArray) -> str:
        return " ".join(f"{x:.6f}" for x in (C @ v) * k)

    def emit(j: int, depth: int) -> None:
        ind = "\t" * depth
        root = sk.parents[j] < 0
        lines.append(f"{ind}{'ROOT' if root else 'JOINT'} {sk.names[j]}")
        lines.append(f"{ind}{{")
        lines.append(f"{ind}\tOFFSET {fmt(np.zeros(3) if root else sk.offsets[j])}")
        rot = " ".join(f"{a}rotation" for a in EULER_ORDER)
        if root:
            lines.append(f"{ind}\tCHANNELS 6 Xposition Yposition Zposition {rot}")
        else:
            lines.append(f"{ind}\tCHANNELS 3 {rot}")
        for c in kids[j]:
            emit(c, depth + 1)
        if not kids[j]:
            lines.append(f"{ind}\tEnd Site")
            lines.append(f"{ind}\t{{")
            lines.append(f"{ind}\t\tOFFSET {fmt(_end_site(anim, j))}")
            lines.append(f"{ind}\t}}")
        lines.append(f"{ind}}}")

    for j in np.flatnonzero(sk.parents < 0):
        emit(int(j), 0)
    return "\n".join(lines) + "\n"


def bvh_motion(anim: Animation, *, units: str = "m", up: str = "z") -> NDArray[np.float64]:
    """The MOTION values, shape (F, 6 + 3 (J - 1)): root position, then Euler angles in degrees.

    Columns follow the depth-first joint order of the HIERARCHY.
    """
    sk = anim.skeleton
    F, J = anim.n_frames, len(sk)
    k, C = UNITS[units], _UP[up]
    q = anim.joint_rotation.astype(np.float64).reshape(-1, 4)
    R = Rotation.from_quat(q).as_matrix().reshape(F, J, 3, 3)
    R = C @ R @ C.T
    with warnings.catch_warnings():  # gimbal lock: still a valid decomposition
        warnings.simplefilter("ignore", UserWarning)
        eul = Rotation.from_matrix(R.reshape(-1, 3, 3)).as_euler(EULER_ORDER, degrees=True)
    eul = np.unwrap(eul.reshape(F, J, 3), period=360.0, axis=0)
    order = _order(sk.parents)
    cols = [(anim.root_position @ C.T) * k]
    cols += [eul[:, j] for j in order]
    return np.concatenate(cols, axis=1)


def write_bvh(anim: Animation, f: IO[str], *, units: str = "m", up: str = "z") -> None:
    """Write the skeleton motion of ``anim`` as BVH text to the open stream ``f``.

    Parameters as :func:`export_bvh`; nothing is written when they are invalid.
    """
    if units not in UNITS:
        raise InputError(f"units must be one of {', '.join(UNITS)}, got {units!r}", field="units")
    if up not in _UP:
        raise InputError(f"up must be one of {', '.join(_UP)}, got {up!r}", field="up")
    if anim.n_frames < 1:
        raise InputError("the animation has no frames")
    if not (np.isfinite(anim.fps) and anim.fps > 0):
        raise InputError(f"the animation's fps must be positive, got {anim.fps}")
    head = bvh_text_hierarchy(anim, units=units, up=up)
    motion = bvh_motion(anim, units=units, up=up)
    f.write(head)
    f.write(f"MOTION\nFrames: {anim.n_frames}\nFrame Time: {1.0 / anim.fps:.8f}\n")
    np.savetxt(f, motion, fmt="%.6f", delimiter=" ")


def export_bvh(
    anim: Animation, out: str | os.PathLike[str], *, units: str = "m", up: str = "z"
) -> None:
    """Write the skeleton motion of ``anim`` as BVH, atomically.

    Parameters
    ----------
    anim : Animation
    out : path
        The .bvh to write; replaced only once the new file is complete.
    units : {"m", "cm"}
        Length unit of offsets and root positions.
    up : {"z", "y"}
        The file's up axis; see the module docstring.
    """
    with atomic_write(out, "w") as f:  # an invalid argument leaves ``out`` as it was
        write_bvh(anim, f, units=units, up=up)
