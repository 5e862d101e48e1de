"""The editor's rigs: uploaded skinned glTF quadrupeds, kept per server, walked on request.

``POST /api/rig`` takes the bytes of a ``.glb`` (``model/gltf-binary`` or
``application/octet-stream``, at most :data:`~quadwalk.edit.limits.MAX_RIG_BYTES`),
reads it with :mod:`quadwalk.rig` (its skeleton, then its chains) and keeps it
in the server's folder under a fresh id; the last
:data:`~quadwalk.edit.limits.MAX_RIGS` are kept, the oldest is deleted first,
and all of them go with the folder when the server stops. ``POST /api/walk``
with ``"rig": id`` then answers that file back with one clip of the rig
walking the path (:func:`quadwalk.rig.drive` and
:func:`quadwalk.rig.write_gltf_clip`), refused in one line with the rig's own
limits as ``quadwalk walk --rig`` refuses it.

Messages name the rig by the name the page sent (``?name=cat.glb``), never by
its path in the server's folder.
"""

from __future__ import annotations

import re
import secrets
import threading
from collections import OrderedDict
from dataclasses import dataclass
from pathlib import Path as FilePath
from typing import Any

import numpy as np
from starlette.requests import Request

from quadwalk.edit.errors import BodyTooLargeError
from quadwalk.edit.limits import WALK_FPS
from quadwalk.edit.requests import WALK_WORDS, WalkSpec, walk_spec
from quadwalk.errors import InputError

#: glTF's binary container starts with these four bytes.
GLB_MAGIC = b"glTF"
#: The gaits whose fastest speed an upload's answer lists.
LIMIT_GAITS = ("walk", "trot", "pace", "canter", "gallop")


@dataclass(frozen=True)
class StoredRig:
    """One uploaded rig: its file in the server's folder, what quadwalk.rig read of it."""

    id: str
    name: str  # as the page named it, for messages
    file: FilePath
    rig: Any  # quadwalk.rig.Rig
    chains: Any  # quadwalk.rig.Chains
    info: dict[str, Any]  # the upload's answer


def upload_name(value: str | None) -> str:
    """The upload's display name: the last part of ``value``, printable, at most 80
    characters; ``rig.glb`` when none is given."""
    if not value:
        return "rig.glb"
    base = re.split(r"[\\/]", value)[-1]
    base = "".join(c for c in base if c.isprintable())[:80].strip()
    return base or "rig.glb"


async def read_bytes(request: Request, limit: int) -> bytes:
    """The request's body, or BodyTooLargeError past ``limit`` bytes (declared or sent)."""
    declared = request.headers.get("content-length")
    if declared is not None and declared.isdigit() and int(declared) > limit:
        raise BodyTooLargeError(int(declared), limit)
    chunks, total = [], 0
    async for chunk in request.stream():
        total += len(chunk)
        if total > limit:
            raise BodyTooLargeError(None, limit)
        chunks.append(chunk)
    return b"".join(chunks)


def rig_limits(rig: Any, chains: Any) -> dict[str, Any]:
    """The rig's own limits: fastest steady speed per gait (m/s, straight line) and its
    tightest steady turn (metres) walking at half its fastest walk."""
    from quadwalk.rig.limits import max_speed, min_turning_radius

    fastest = {g: round(max_speed(rig, chains, g), 4) for g in LIMIT_GAITS}
    v = 0.5 * fastest["walk"]
    radius = min_turning_radius(rig, chains, "walk", v) if v > 0 else float("inf")
    turn = {"gait": "walk", "speed": round(v, 4), "radius": round(radius, 4)}
    return {"max_speed": fastest, "min_turning_radius": turn if np.isfinite(radius) else None}


class RigStore:
    """The server's uploaded rigs, the last ``keep`` of them, in ``folder``.

    Shared by request threads: one lock guards the table; reading a rig and its
    limits (seconds) happens outside it.
    """

    def __init__(self, folder: FilePath, keep: int) -> None:
        self.folder = folder
        self.keep = keep
        self.rigs: OrderedDict[str, StoredRig] = OrderedDict()
        self.lock = threading.Lock()

    def add(self, data: bytes, name: str) -> StoredRig:
        """Read ``data`` as a rig and keep it; InputError (one line, naming ``name``) if it
        is not a skinned glTF quadruped with four legs."""
        from quadwalk.rig import find_chains, read_rig
        from quadwalk.rig.drive import measure

        if not data:
            raise InputError(
                f"{name}: empty upload: expected the bytes of a .glb file", field="rig"
            )
        if data[:4] != GLB_MAGIC:
            raise InputError(
                f"{name}: not a binary glTF (.glb) file (it does not start with 'glTF')",
                field="rig",
            )
        rig_id = secrets.token_hex(8)
        self.folder.mkdir(parents=True, exist_ok=True)
        file = self.folder / f"{rig_id}.glb"
        file.write_bytes(data)
        try:
            # Messages name the upload as the user knows it, not the server's copy.
            rig = read_rig(file, shown=name)
            chains = find_chains(rig)
            prop = measure(rig, chains).proportions
            named = chains.named(rig)
            info = {
                "rig": rig_id,
                "name": name,
                "bones": len(rig),
                "chains": named,
                "hip_height": round(float(prop.hip_height), 4),
                "root": rig.names[int(np.flatnonzero(rig.parents < 0)[0])],
                # The file's world axes -> quadwalk's (rig.world, no facing turn): the rig
                # walks the path where the path is in its file, and the page draws it there.
                "frame": np.round(rig.world, 12).tolist(),
                "limits": rig_limits(rig, chains),
            }
        except BaseException:
            file.unlink(missing_ok=True)
            raise
        stored = StoredRig(rig_id, name, file, rig, chains, info)
        with self.lock:
            self.rigs[rig_id] = stored
            while len(self.rigs) > self.keep:
                _, old = self.rigs.popitem(last=False)
                old.file.unlink(missing_ok=True)
        return stored

    def get(self, rig_id: Any) -> StoredRig:
        """The rig ``rig_id``; LookupError (404) if it was never uploaded or was evicted."""
        if not isinstance(rig_id, str):
            raise InputError(
                f"'rig' must be the id an upload answered, got {rig_id!r}", field="rig"
            )
        with self.lock:
            stored = self.rigs.get(rig_id)
        if stored is None:
            raise LookupError(
                f"no rig {rig_id!r} on this server (it keeps the last {self.keep} uploads): "
                "upload it again"
            )
        return stored


def rig_walk_spec(req: Any) -> tuple[str, WalkSpec]:
    """A walk request naming a rig: its id and the rest of it validated as a walk.

    A rig walks at its own size: ``size`` other than 1 is refused, as ``--size`` is
    with ``--rig``.
    """
    body = dict(req)
    rig_id = body.pop("rig")
    spec = walk_spec(body)
    if spec.size != 1.0:
        raise InputError(
            "'size' applies to the default dog; a rig walks at its own size", field="size"
        )
    return rig_id, spec


def rig_glb(stored: StoredRig, spec: WalkSpec, folder: FilePath) -> tuple[bytes, dict[str, Any]]:
    """The GLB of ``stored`` walking ``spec`` (the uploaded file plus one clip) and its
    summary for the ``X-Quadwalk-Check`` header (``report`` None: the dog's metrics
    know the dog's joints only)."""
    from quadwalk.rig import drive, write_gltf_clip

    try:
        motion = drive(
            stored.rig, stored.chains, spec.graph, speed=spec.speed, gait=spec.gait,
            fps=WALK_FPS, laps=spec.laps,
        )  # fmt: skip
    except InputError as e:
        raise e.reworded(WALK_WORDS) from None
    out = folder / f"{stored.id}-{secrets.token_hex(4)}.glb"
    try:
        write_gltf_clip(stored.file, motion, out)
        data = out.read_bytes()
    except (OSError, InputError):
        if stored.file.exists():
            raise
        # Evicted by newer uploads while this walk was planned: gone, as an unknown id.
        raise LookupError(f"rig {stored.id!r} ({stored.name}) was replaced by newer uploads: "
                          "upload it again") from None  # fmt: skip
    finally:
        out.unlink(missing_ok=True)
    tl = motion.plan.timeline
    idx = np.asarray(tl.gait_index)
    starts = np.concatenate([[0], np.flatnonzero(idx[1:] != idx[:-1]) + 1])
    time = np.asarray(motion.time)
    info = {
        "frames": len(time),
        "fps": float(WALK_FPS),
        "duration": float(time[-1] - time[0]),
        "length": float(spec.path.total_length),
        "speed": spec.mean_speed,
        "speed_profile": None if isinstance(spec.speed, float) else [list(k) for k in spec.speed],
        "gait": spec.gait,
        "gaits": [[float(time[i]), str(tl.track.names[int(idx[i])])] for i in starts],
        "size": 1.0,
        "laps": spec.laps,
        "report": None,
        "rig": {k: stored.info[k] for k in ("rig", "name", "bones", "root", "hip_height", "frame")},
    }
    return data, info


__all__ = [
    "RigStore",
    "StoredRig",
    "read_bytes",
    "rig_glb",
    "rig_limits",
    "rig_walk_spec",
    "upload_name",
]
