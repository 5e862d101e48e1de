"""The work budget: how many frames, and how much memory, one job may take.

Every walk and every animation file read is sized before its per-frame arrays
exist, and refused with one line (an :class:`BudgetError`) when it would
exceed the budget, instead of ending in a ``MemoryError`` after minutes of
work. The budget is a :class:`Budget`; its defaults come from the
environment, so the command line, the editor and library callers share it:

==========================  ==============  ======================================
variable                    default         meaning
==========================  ==============  ======================================
``QUADWALK_MAX_FRAMES``     ``1e6``         frames of one job (4.6 h at 60 fps)
``QUADWALK_MAX_MEMORY``     ``2G``          estimated peak memory of one job's
                                            arrays (``k``/``M``/``G``/``T`` are
                                            powers of 1000, ``Ki``/``Mi``/``Gi``
                                            of 1024)
==========================  ==============  ======================================

The command line's ``--max-frames`` and ``--max-memory`` override them; in
Python pass ``budget=Budget(max_frames=..., max_memory=...)``.

This module is light to import (no numpy beyond the header reader), so the
command line refuses before it loads the motion code.
"""

from __future__ import annotations

import contextlib
import math
import os
import re
import zipfile
from collections.abc import Mapping
from dataclasses import dataclass, replace
from pathlib import Path as FilePath

from quadwalk.errors import InputError, Name

ENV_FRAMES = "QUADWALK_MAX_FRAMES"
ENV_MEMORY = "QUADWALK_MAX_MEMORY"
DEFAULT_MAX_FRAMES = 1_000_000
DEFAULT_MAX_MEMORY = 2e9  # bytes

#: Peak bytes a walk takes per frame and joint, and per frame besides: an
#: hour of walking (216k frames of 31 joints, 3600 m of grid) peaks 1.42 kB a
#: frame above the interpreter's own memory; rounded up (1.54 kB) to err on
#: the safe side.
BYTES_PER_FRAME_JOINT = 40
BYTES_PER_FRAME = 300
#: Bytes per sample of the timeline's fine grid (every 0.01 m x size of the
#: walk plus margins), measured at 1 fps where the grid dominates (~140 B).
BYTES_PER_GRID_POINT = 160

LIBRARY_HINT = f"pass budget=Budget(max_frames=, max_memory=) or set {ENV_FRAMES}/{ENV_MEMORY}"
CLI_HINT = f"use --max-frames/--max-memory or set {ENV_FRAMES}/{ENV_MEMORY}"

_UNITS = {"": 1.0, "k": 1e3, "m": 1e6, "g": 1e9, "t": 1e12}
_MEMORY = re.compile(r"\s*([0-9.]+(?:e[+-]?[0-9]+)?)\s*([kmgt]?)(i?)b?\s*", re.IGNORECASE)


class BudgetError(InputError):
    """A job larger than the budget; the message names the argument and the limit."""


@dataclass(frozen=True)
class Budget:
    """Limits of one job.

    Parameters
    ----------
    max_frames : float
        Frames of one walk (or of all dogs of one :func:`~quadwalk.animate.walk_many`),
        and of an animation file read.
    max_memory : float
        Bytes of estimated peak memory of the job's arrays.
    hint : str
        How to raise the limits, quoted in refusals.
    """

    max_frames: float = DEFAULT_MAX_FRAMES
    max_memory: float = DEFAULT_MAX_MEMORY
    hint: str = LIBRARY_HINT

    def __post_init__(self) -> None:
        for name in ("max_frames", "max_memory"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int | float) or math.isnan(v) or v <= 0:
                raise InputError(f"budget {name} must be a positive number, got {v!r}")

    @classmethod
    def from_env(
        cls, environ: Mapping[str, str] | None = None, *, hint: str = LIBRARY_HINT
    ) -> Budget:
        """The budget of ``QUADWALK_MAX_FRAMES`` / ``QUADWALK_MAX_MEMORY`` (or the defaults)."""
        env = os.environ if environ is None else environ
        frames = env.get(ENV_FRAMES, "").strip()
        memory = env.get(ENV_MEMORY, "").strip()
        return cls(
            max_frames=parse_frames(frames, ENV_FRAMES) if frames else DEFAULT_MAX_FRAMES,
            max_memory=parse_memory(memory, ENV_MEMORY) if memory else DEFAULT_MAX_MEMORY,
            hint=hint,
        )

    def with_limits(
        self, max_frames: float | None = None, max_memory: float | None = None
    ) -> Budget:
        """This budget with the limits given (``None`` keeps one)."""
        return replace(
            self,
            max_frames=self.max_frames if max_frames is None else max_frames,
            max_memory=self.max_memory if max_memory is None else max_memory,
        )

    def describe(self) -> str:
        """``1e+06 frames / 2 GB``."""
        return f"{self.max_frames:.3g} frames / {format_bytes(self.max_memory)}"

    def check(
        self, what: str | Name, frames: float, memory: float, detail: str = "", *, verb: str = ""
    ) -> None:
        """Raise :class:`BudgetError` if ``frames`` or ``memory`` (bytes) is over budget.

        The message reads ``WHAT: the walk would be F frames (DETAIL, about
        M); the budget is ...``; ``what`` names the argument to blame, ``verb``
        replaces "the walk would be"; a :class:`~quadwalk.errors.Name` is the field at fault.
        """
        if frames <= self.max_frames and memory <= self.max_memory:
            return
        inner = ", ".join(x for x in (detail, f"about {format_bytes(memory)}") if x)
        hint = f" ({self.hint})" if self.hint else ""
        raise BudgetError(
            what, f": {verb or 'the walk would be'} {frames:.2g} frames ({inner}); "
            f"the budget is {self.describe()}{hint}"
        )  # fmt: skip


#: No limits, for internal probes (turning radius, top speed) of known small size.
UNLIMITED = Budget(math.inf, math.inf, "")


def resolve(budget: Budget | None) -> Budget:
    """``budget``, or the environment's when ``None``."""
    return Budget.from_env() if budget is None else budget


def parse_frames(text: str, name: str | Name = "--max-frames") -> float:
    """A frame count such as ``2000000`` or ``2e6``; an InputError names ``name``."""
    try:
        v = float(text)
    except ValueError:
        v = math.nan
    if not (v >= 1 and math.isfinite(v)):
        raise InputError(name, f" must be a number of frames >= 1 like 2e6, got {text!r}")
    return v


def parse_memory(text: str, name: str | Name = "--max-memory") -> float:
    """Bytes from ``2G``, ``500M``, ``1.5GB``, ``4GiB`` or ``2e9``."""
    m = _MEMORY.fullmatch(str(text))
    v = math.nan
    if m:
        unit, binary = m.group(2).lower(), bool(m.group(3))
        if binary and not unit:
            scale = math.nan  # "2i" is no unit
        else:
            scale = 1024.0 ** "_kmgt".index(unit) if binary else _UNITS[unit]
        with contextlib.suppress(ValueError):  # "1.2.3"
            v = float(m.group(1)) * scale
    if not (v > 0 and math.isfinite(v)):
        raise InputError(name, f" must be a size in bytes like 2G or 500M, got {text!r}")
    return v


def format_bytes(n: float) -> str:
    """``3.2 GB``, ``550 TB``: decimal units, 3 significant digits."""
    for unit, scale in (("PB", 1e15), ("TB", 1e12), ("GB", 1e9)):
        if n >= scale:
            return f"{n / scale:.3g} {unit}"
    return f"{n / 1e6:.3g} MB"


def walk_memory(frames: float, joints: int, grid_points: float) -> float:
    """Estimated peak bytes of a walk of ``frames`` frames of ``joints`` joints
    whose timeline grid has ``grid_points`` samples."""
    per_frame = BYTES_PER_FRAME + BYTES_PER_FRAME_JOINT * joints
    return frames * per_frame + grid_points * BYTES_PER_GRID_POINT


def check_npz(file: FilePath, zf: zipfile.ZipFile, budget: Budget | None = None) -> None:
    """Refuse an animation ``.npz`` whose arrays exceed the budget, from their
    headers only (nothing is decompressed but the headers)."""
    import numpy as np

    budget = resolve(budget)
    total = 0.0
    frames = 0
    for info in zf.infolist():
        if not info.filename.endswith(".npy"):
            continue
        try:
            with zf.open(info) as fp:
                version = np.lib.format.read_magic(fp)
                if version == (1, 0):
                    shape, _, dtype = np.lib.format.read_array_header_1_0(fp)
                else:
                    shape, _, dtype = np.lib.format.read_array_header_2_0(fp)
        except (ValueError, OSError, zipfile.BadZipFile, EOFError):
            continue  # load_animation reports unreadable arrays itself
        total += math.prod(shape) * dtype.itemsize
        if info.filename == "time.npy" and shape:
            frames = shape[0]
    budget.check(str(file), frames, total, "its arrays", verb="the file holds")
