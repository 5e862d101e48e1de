"""When the walk runs its compiled kernels: from a size of walk on, where they pay for numba.

The kernels of :mod:`quadwalk.kernels` save about three microseconds a frame,
but importing numba and readying its first kernel costs a few tenths of a
second in every new process (the kernels themselves come from numba's disk
cache, compiled once). So a walk (or a :func:`~quadwalk.animate.walk_many`
batch) of at least :data:`COMPILE_FROM` frames loads them, and a smaller one
keeps to the numpy code that gives the same numbers: a one-minute walk from
the command line, the editor's walks and the probing bisections do not wait
for numba. Large path queries use the kernels once they are loaded.
"""

from __future__ import annotations

import sys
from types import ModuleType

#: Frames of one walk (all dogs of a batch together) from which the kernels are used.
COMPILE_FROM = 20_000


def kernels(frames: int | None = None) -> ModuleType | None:
    """:mod:`quadwalk.kernels` for a walk of ``frames`` frames (loading it if it is
    worth it), or None: numpy. Without ``frames``: the module if it is loaded."""
    if frames is not None:
        if frames < COMPILE_FROM:
            return None
        import quadwalk.kernels

        return quadwalk.kernels
    return sys.modules.get("quadwalk.kernels")
