"""The Animation: everything downstream (metrics, export, render, editor) reads this.

An :class:`Animation` holds F frames of one dog. World frame: x-y ground
plane, z up, metres, seconds, radians. Quaternions are (x, y, z, w).

Saved as ``.npz`` (:func:`save_animation` / :func:`load_animation`) with
these arrays:

==================  ==============  =========================================
name                shape, dtype    meaning
==================  ==============  =========================================
``time``            (F,) f8         seconds from the start
``fps``             () f8           frames per second
``s``               (F,) f8         arc length of the body centre, metres
                                    (grows over laps of a closed path)
``curvature``       (F,) f8         path curvature at ``s``, 1/m, + left
``lean``            (F,) f8         torso roll, radians, + toward the left
                                    (the inside of a left turn)
``speed``           (F,) f8         body speed, m/s
``phase``           (F,) f8         gait cycles completed (stride phase)
``segment``         (F,) i4         index into ``segment_labels``
``segment_labels``  (M,) str        path segment labels, ``A1``, ``L2``, ...
``label``           (F,) str        segment label per frame
``joint_names``     (J,) str        see :mod:`quadwalk.body.skeleton`
``joint_parents``   (J,) i4         parent index, -1 for the root
``joint_offsets``   (J, 3) f8       rest translation in the parent frame, m
``root_position``   (F, 3) f8       world position of the root joint, m
``joint_rotation``  (F, J, 4) f4    local rotation of every joint (xyzw);
                                    entry 0 is the root's world rotation
``joint_position``  (F, J, 3) f8    world joint positions, m (forward
                                    kinematics of the above)
``foot_names``      (4,) str        LF, RF, LH, RH
``foot_position``   (F, 4, 3) f8    world paw positions, m
``contact``         (F, 4) bool     foot on the ground
``duty_factor``     () f8           the gait's duty factor (``auto``: of the
                                    first frame; see ``frame_duty``)
``phase_offsets``   (4,) f8         the gait's per-leg phase offsets, cycles
``gait``            () str          gait asked for: a gait name or ``auto``
``gait_names``      (K,) str        the gaits the walk uses
``gait_index``      (F,) i1         per frame, index into ``gait_names`` of
                                    the gait (the dominant one in a change)
``frame_duty``      (F,) f8         per frame, the duty factor planned
``frame_offsets``   (F, 4) f8       per frame, the phase offsets planned
                                    (continuous through gait changes)
``size``            () f8           dog size (1 = Labrador)
``path_json``       () str          the path graph the dog walked (JSON)
==================  ==============  =========================================

Local rotations are stored as float32 (they are most of the memory); world
positions are computed from them in float64. The walked path is
:attr:`Animation.path` (and its graph :attr:`Animation.path_graph`), built
from ``path_json`` once: every reader downstream uses that one.
"""

from __future__ import annotations

import json
import zipfile
from collections.abc import Iterator
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path as FilePath
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from quadwalk.body.skeleton import LEGS, Skeleton
from quadwalk.body.transforms import matrices_from_quaternions
from quadwalk.budget import Budget, check_npz
from quadwalk.errors import InputError
from quadwalk.util import atomic_write

if TYPE_CHECKING:
    from quadwalk.path import Path, PathGraph

FK_CHUNK = 8192  # frames of forward kinematics at a time: bounds its float64 temporaries


@dataclass(frozen=True, eq=False)
class Animation:
    """F frames of one dog walking a path. See the module docstring for fields."""

    skeleton: Skeleton
    fps: float
    time: NDArray[np.float64]
    s: NDArray[np.float64]
    curvature: NDArray[np.float64]
    lean: NDArray[np.float64]
    speed: NDArray[np.float64]
    phase: NDArray[np.float64]
    segment: NDArray[np.int32]
    segment_labels: tuple[str, ...]
    root_position: NDArray[np.float64]
    joint_rotation: NDArray[np.float32]
    foot_position: NDArray[np.float64]
    contact: NDArray[np.bool_]
    duty_factor: float
    phase_offsets: NDArray[np.float64]
    gait: str
    path_json: str = ""
    meta: dict[str, Any] = field(default_factory=dict)
    gait_names: tuple[str, ...] = ()
    gait_index: NDArray[np.int8] | None = None
    frame_duty: NDArray[np.float64] | None = None
    frame_offsets: NDArray[np.float64] | None = None

    def __post_init__(self) -> None:
        # A file of one gait (or written before gait changes existed): one row per frame.
        F = len(self.time)
        if not self.gait_names:
            object.__setattr__(self, "gait_names", (self.gait,))
        if self.gait_index is None:
            object.__setattr__(self, "gait_index", np.zeros(F, np.int8))
        if self.frame_duty is None:
            object.__setattr__(self, "frame_duty", np.full(F, float(self.duty_factor)))
        if self.frame_offsets is None:
            offs = np.broadcast_to(np.asarray(self.phase_offsets, float), (F, 4)).copy()
            object.__setattr__(self, "frame_offsets", offs)

    @property
    def frame_gait(self) -> NDArray[np.str_]:
        """Gait name per frame, shape (F,)."""
        return np.asarray(self.gait_names)[self.gait_index]

    @property
    def n_frames(self) -> int:
        return len(self.time)

    @property
    def label(self) -> NDArray[np.str_]:
        """Segment label per frame, shape (F,)."""
        return np.asarray(self.segment_labels)[self.segment]

    @cached_property
    def path_graph(self) -> PathGraph | None:
        """The path graph the dog walked, read from ``path_json``; None without one.

        A ``path_json`` that is not a valid graph is an InputError.
        """
        if not self.path_json.strip():
            return None
        from quadwalk.path import parse_path_graph

        return parse_path_graph(self.path_json)

    @cached_property
    def path(self) -> Path | None:
        """The walked path (:attr:`path_graph` built once); None without one."""
        if self.path_graph is None:
            return None
        from quadwalk.path import build_path

        return build_path(self.path_graph)

    @cached_property
    def world_matrices(self) -> NDArray[np.float64]:
        """World rotation of every joint, shape (F, J, 3, 3)."""
        W = np.empty((self.n_frames, len(self.skeleton), 3, 3))
        for a in range(0, self.n_frames, FK_CHUNK):
            W[a : a + FK_CHUNK] = self._world_chunk(slice(a, a + FK_CHUNK))
        return W

    @cached_property
    def joint_position(self) -> NDArray[np.float64]:
        """World joint positions, shape (F, J, 3), metres (forward kinematics)."""
        P = np.empty((self.n_frames, len(self.skeleton), 3))
        for a, chunk in self.joint_position_chunks():
            P[a : a + len(chunk)] = chunk
        return P

    def joint_position_chunks(
        self, chunk: int | None = None
    ) -> Iterator[tuple[int, NDArray[np.float64]]]:
        """:attr:`joint_position` as ``(first frame, block)`` pairs of up to
        ``chunk`` frames, without keeping the whole array or the world matrices
        (unless they are already cached)."""
        n = chunk or FK_CHUNK
        if "joint_position" in self.__dict__:
            for a in range(0, self.n_frames, n):
                yield a, self.joint_position[a : a + n]
            return
        cached = "world_matrices" in self.__dict__
        for a in range(0, self.n_frames, n):
            b = slice(a, a + n)
            W = self.world_matrices[b] if cached else self._world_chunk(b)
            yield a, self._positions_chunk(W, b)

    def _world_chunk(self, frames: slice) -> NDArray[np.float64]:
        # The same per-frame arithmetic as on the whole array, so the numbers do
        # not depend on the chunk size; only the float64 temporaries shrink.
        local = matrices_from_quaternions(self.joint_rotation[frames].astype(np.float64))
        W = np.empty_like(local)
        for j, p in enumerate(self.skeleton.parents):
            W[:, j] = local[:, j] if p < 0 else W[:, p] @ local[:, j]
        return W

    def _positions_chunk(self, W: NDArray[np.float64], frames: slice) -> NDArray[np.float64]:
        off = self.skeleton.offsets
        P = np.empty((*W.shape[:2], 3))
        for j, p in enumerate(self.skeleton.parents):
            P[:, j] = self.root_position[frames] if p < 0 else P[:, p] + W[:, p] @ off[j]
        return P

    def paw_position(self) -> NDArray[np.float64]:
        """World paw joint positions from forward kinematics, shape (F, 4, 3)."""
        return self.joint_position[:, self.skeleton.paw_indices]


def animation_arrays(anim: Animation, *, joint_position: bool = True) -> dict[str, np.ndarray]:
    """The documented ``.npz`` arrays of an animation (``joint_position=False``:
    all but that one, which is the largest and computed)."""
    sk = anim.skeleton
    out = {
        "time": anim.time,
        "fps": np.float64(anim.fps),
        "s": anim.s,
        "curvature": anim.curvature,
        "lean": anim.lean,
        "speed": anim.speed,
        "phase": anim.phase,
        "segment": anim.segment.astype(np.int32),
        "segment_labels": np.asarray(anim.segment_labels),
        "label": anim.label,
        "joint_names": np.asarray(sk.names),
        "joint_parents": sk.parents.astype(np.int32),
        "joint_offsets": sk.offsets,
        "root_position": anim.root_position,
        "joint_rotation": np.asarray(anim.joint_rotation, dtype=np.float32),
        "foot_names": np.asarray(LEGS),
        "foot_position": anim.foot_position,
        "contact": anim.contact,
        "duty_factor": np.float64(anim.duty_factor),
        "phase_offsets": anim.phase_offsets,
        "gait": np.asarray(anim.gait),
        "gait_names": np.asarray(anim.gait_names),
        "gait_index": np.asarray(anim.gait_index, dtype=np.int8),
        "frame_duty": np.asarray(anim.frame_duty, dtype=np.float64),
        "frame_offsets": np.asarray(anim.frame_offsets, dtype=np.float64),
        "size": np.float64(sk.size),
        "path_json": np.asarray(anim.path_json),
        "meta_json": np.asarray(json.dumps(anim.meta)),
    }
    if joint_position:
        # In the documented order, after root_position and joint_rotation.
        items = list(out.items())
        k = [n for n, _ in items].index("joint_rotation") + 1
        out = dict([*items[:k], ("joint_position", anim.joint_position), *items[k:]])
    return out


def save_animation(
    anim: Animation,
    file: str | FilePath,
    *,
    date_time: tuple[int, int, int, int, int, int] | None = None,
) -> None:
    """Write the animation as a compressed ``.npz``, atomically.

    The file is what ``np.savez_compressed(file, **animation_arrays(anim))``
    writes, but ``joint_position`` is computed and compressed a block of
    frames at a time (unless already cached), so saving a long walk does not
    hold it, or the world matrices behind it, in memory at once.

    ``date_time`` (year, month, day, hour, minute, second) stamps every zip
    entry instead of the current time, so the same animation gives the same
    bytes (the batch data sets use it).
    """
    arrays = animation_arrays(anim, joint_position=False)
    with (
        atomic_write(file, "wb") as f,
        zipfile.ZipFile(f, mode="w", compression=zipfile.ZIP_DEFLATED, allowZip64=True) as zf,
    ):
        for name, value in arrays.items():
            with zf.open(_entry(f"{name}.npy", date_time), "w", force_zip64=True) as fp:
                np.lib.format.write_array(fp, np.asanyarray(value), allow_pickle=False)
            if name == "joint_rotation":  # the documented order of the arrays
                _write_joint_position(zf, anim, date_time)


def _entry(name: str, date_time: tuple[int, ...] | None) -> str | zipfile.ZipInfo:
    if date_time is None:
        return name
    info = zipfile.ZipInfo(name, date_time=date_time)
    info.compress_type = zipfile.ZIP_DEFLATED
    return info


def _write_joint_position(
    zf: zipfile.ZipFile, anim: Animation, date_time: tuple[int, ...] | None = None
) -> None:
    header = {
        "descr": np.lib.format.dtype_to_descr(np.dtype(np.float64)),
        "fortran_order": False,
        "shape": (anim.n_frames, len(anim.skeleton), 3),
    }
    with zf.open(_entry("joint_position.npy", date_time), "w", force_zip64=True) as fp:
        np.lib.format.write_array_header_1_0(fp, header)
        for _, block in anim.joint_position_chunks():
            fp.write(memoryview(np.ascontiguousarray(block, dtype=np.float64)).cast("B"))


_REQUIRED = (
    "time",
    "fps",
    "s",
    "curvature",
    "lean",
    "speed",
    "phase",
    "segment",
    "segment_labels",
    "joint_names",
    "joint_parents",
    "joint_offsets",
    "root_position",
    "joint_rotation",
    "foot_position",
    "contact",
    "duty_factor",
    "phase_offsets",
    "gait",
    "size",
)


def load_animation(file: str | FilePath, *, budget: Budget | None = None) -> Animation:
    """Read an animation ``.npz``; a missing, corrupt or incomplete file is an InputError.

    A file whose arrays exceed ``budget`` (default ``Budget.from_env()``, see
    :mod:`quadwalk.budget`) is refused from their headers, before any is read.
    """
    file = FilePath(file)
    try:
        with np.load(file, allow_pickle=False) as z:
            missing = [k for k in _REQUIRED if k not in z.files]
            if missing:
                raise InputError(f"{file}: not a quadwalk animation (no array {missing[0]!r})")
            check_npz(file, z.zip, budget)
            d = {k: z[k] for k in z.files}
    except FileNotFoundError:
        raise InputError(f"{file}: no such file") from None
    except InputError:
        raise
    except (OSError, ValueError, zipfile.BadZipFile, EOFError) as e:
        raise InputError(f"{file}: not a readable .npz file ({e})") from None
    F = d["time"].shape[0]
    J = d["joint_names"].shape[0]
    if d["joint_rotation"].shape != (F, J, 4) or d["foot_position"].shape != (F, 4, 3):
        raise InputError(f"{file}: inconsistent array shapes (joint_rotation, foot_position)")
    for name, shape in (("gait_index", (F,)), ("frame_duty", (F,)), ("frame_offsets", (F, 4))):
        if name in d and d[name].shape != shape:
            raise InputError(f"{file}: {name} has shape {d[name].shape}, expected {shape}")
    if "gait_index" in d and F and not 0 <= int(d["gait_index"].max()) < len(d["gait_names"]):
        raise InputError(f"{file}: gait_index points past gait_names")
    sk = Skeleton(
        names=tuple(str(n) for n in d["joint_names"]),
        parents=d["joint_parents"].astype(np.intp),
        offsets=d["joint_offsets"].astype(np.float64),
        size=float(d["size"]),
    )
    meta = json.loads(str(d["meta_json"])) if "meta_json" in d else {}
    return Animation(
        skeleton=sk,
        fps=float(d["fps"]),
        time=d["time"],
        s=d["s"],
        curvature=d["curvature"],
        lean=d["lean"],
        speed=d["speed"],
        phase=d["phase"],
        segment=d["segment"].astype(np.int32),
        segment_labels=tuple(str(x) for x in d["segment_labels"]),
        root_position=d["root_position"],
        joint_rotation=d["joint_rotation"].astype(np.float32),
        foot_position=d["foot_position"],
        contact=d["contact"].astype(bool),
        duty_factor=float(d["duty_factor"]),
        phase_offsets=d["phase_offsets"],
        gait=str(d["gait"]),
        path_json=str(d["path_json"]) if "path_json" in d else "",
        meta=meta,
        gait_names=tuple(str(x) for x in d["gait_names"]) if "gait_names" in d else (),
        gait_index=d["gait_index"].astype(np.int8) if "gait_index" in d else None,
        frame_duty=d.get("frame_duty"),
        frame_offsets=d.get("frame_offsets"),
    )
