"""A walk's arguments, checked and sized before any motion is made.

:func:`walk_spec` validates what :func:`quadwalk.animate.walk` is asked —
gait, frame rate, laps, dog size, speed, standing start — against their
ranges and the dog's top speed, and estimates the walk's frames and peak
memory against a :class:`~quadwalk.budget.Budget`. It works from a few
thousand samples of the speed profile, so it answers in milliseconds whatever
it is asked; and it imports none of the motion code, so the command line
calls it before loading that. :func:`quadwalk.animate.plan_walk` builds the
walk from the :class:`WalkSpec` it returns.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from quadwalk.body.skeleton import HIP_HEIGHT, dog_skeleton
from quadwalk.budget import Budget, resolve, walk_memory
from quadwalk.errors import InputError, Name
from quadwalk.gait.patterns import AUTO, GAITS, Gait, get_gait, stride_length
from quadwalk.gait.schedule import SpeedProfile, speed_profile
from quadwalk.gait.select import AUTO_GAITS, check_gait_range
from quadwalk.gait.speed import MAX_ACCELERATION, acceleration_along, check_acceleration
from quadwalk.path.segments import Path

# Standing start and stop (open paths): the body speeds up and slows down at
# this rate, from and to a slow stepping pace at which the legs settle.
ACCELERATION = 1.0  # m/s^2
STANDING_SPEED = 0.1  # m/s at size 1 (x sqrt(size))
GRID_STEP = 0.01  # metres between timeline grid samples, size 1 (x size)

#: Frames per second a walk may be sampled at.
FPS_RANGE = (1.0, 1000.0)
#: Dog sizes (1 = Labrador, withers 0.57 m): a toy dog to a dog of 11 m.
SIZE_RANGE = (0.05, 20.0)
#: Fastest straight-line speed of each gait at size 1, m/s, as
#: :func:`quadwalk.animate.max_speed` finds it; speeds scale with sqrt(size)
#: (Froude similarity). A test keeps the table and the bisection in step (a
#: gait missing here is only refused by the posed walk's reach check).
FASTEST = {
    "walk": 1.24,
    "trot": 3.00,
    "pace": 2.07,
    "canter": 4.13,
    "gallop": 4.21,
    "transverse-gallop": 4.21,
}
#: Speeds beyond this many times the fastest are refused here, from the
#: table; nearer the limit the legs' reach on the posed walk decides (a brief
#: burst over the limit may still be walkable).
TOO_FAST = 1.5
_PROBE = 257  # samples of V(s) for the stride length (as many as ever: the pad depends on it)
_DURATION_PROBE = 4097  # samples of 1/V for the duration estimate


class ReachError(InputError):
    """A foot target the leg cannot reach, or a speed far beyond the gait; the
    message names cause and limit. (Also ``quadwalk.animate.ReachError``.)"""


@dataclass(frozen=True, eq=False)
class WalkSpec:
    """One walk's checked arguments, derived quantities and estimated size."""

    gait: Gait | str  # a Gait, or "auto" (chosen along the walk by speed)
    fps: float  # frames per second
    laps: float
    size: float
    distance: float  # metres the body covers
    speed: Callable[[np.ndarray], np.ndarray]  # V(sigma) the body follows, m/s
    asked: Callable[[np.ndarray], np.ndarray]  # the profile asked for, before any ramp
    probe: NDArray[np.float64]  # asked V at _PROBE points over [0, distance], m/s
    start_stop: bool
    lead: float  # virtual metres of standing before and after the path
    pad: float  # metres of timeline grid beyond both ends
    hip_height: float  # metres
    grid_step: float  # metres
    frames: int  # estimated frame count
    grid_points: int
    memory: float  # estimated peak bytes
    budget: Budget
    blame: Name  # the argument a refusal names, e.g. "--laps 1e+09" (key "laps")
    detail: str  # duration, distance and frame rate, for a refusal


def positive(name: str | Name, value: Any) -> float:
    """A finite number > 0, or an InputError naming the parameter."""
    ok = isinstance(value, int | float | np.integer | np.floating) and not isinstance(value, bool)
    if not ok or not np.isfinite(value) or value <= 0:
        raise InputError(name, f" must be a positive number, got {value!r}")
    return float(value)


def start_stop_speed(
    V: Callable[[np.ndarray], np.ndarray], distance: float, v0: float
) -> Callable[[np.ndarray], np.ndarray]:
    """``V(s)`` capped by a constant-acceleration ramp from and to ``v0``."""

    def ramped(sigma: np.ndarray) -> np.ndarray:
        s = np.clip(sigma, 0.0, distance)
        a2 = 2.0 * ACCELERATION
        up = np.sqrt(v0**2 + a2 * s)
        down = np.sqrt(v0**2 + a2 * (distance - s))
        return np.minimum(np.asarray(V(s), dtype=float), np.minimum(up, down))

    return ramped


def fastest(gait: Gait | str, size: float) -> float | None:
    """The gait's fastest straight-line speed for a dog of ``size``, m/s (None: unknown gait);
    ``auto``'s is its fastest gait's."""
    v = FASTEST.get(AUTO_GAITS[-1] if gait == AUTO else gait_name(gait))
    return None if v is None else v * float(np.sqrt(size))


def gait_name(gait: Gait | str) -> str:
    return gait if isinstance(gait, str) else gait.name


def longest_stride(gait: Gait | str, speed: Any, hip_height: float) -> NDArray[np.float64]:
    """Stride length at ``speed`` (m/s); for ``auto`` the longest of the gaits it may use."""
    if gait == AUTO:
        return np.max([stride_length(GAITS[n], speed, hip_height) for n in AUTO_GAITS], axis=0)
    return stride_length(gait, speed, hip_height)  # type: ignore[arg-type]


def _in_range(name: Name, value: float, lo: float, hi: float, what: str) -> None:
    if not lo <= value <= hi:
        raise InputError(name, f" must be {lo:g}..{hi:g} {what}, got {value:g}")


def walk_spec(
    path: Path,
    *,
    speed: Any = 1.0,
    gait: str | Gait = "walk",
    fps: float = 60.0,
    laps: float = 1.0,
    size: float = 1.0,
    start_stop: bool | None = None,
    budget: Budget | None = None,
    names: Mapping[str, str] | None = None,
    refuse_too_fast: bool = True,
) -> WalkSpec:
    """Check a walk's arguments and size it against ``budget``.

    Parameters
    ----------
    path : Path
    speed, gait, fps, laps, size, start_stop
        As for :func:`quadwalk.animate.walk`.
    budget : Budget or None
        Default :meth:`Budget.from_env`.
    names : mapping
        How messages call the arguments (``{"fps": "--fps", "path": "f.json"}``
        on the command line); default their Python names and "the path".
    refuse_too_fast : bool
        Refuse speeds over :data:`TOO_FAST` x the gait's fastest (internal
        probes of the limits turn it off).

    Raises
    ------
    InputError
        A bad or out-of-range argument, a speed far beyond the gait;
        :class:`~quadwalk.budget.BudgetError` when the walk is over budget.
    """
    label = {k: k for k in ("speed", "gait", "fps", "laps", "size")} | {"path": "the path"}
    label |= dict(names or {})
    name = {k: Name(k, text) for k, text in label.items()}  # the fields, as messages word them
    g: Gait | str = AUTO if gait == AUTO else get_gait(gait)
    fps = positive(name["fps"], fps)
    _in_range(name["fps"], fps, *FPS_RANGE, "frames per second")
    laps = positive(name["laps"], laps)
    size = positive(name["size"], size)
    _in_range(name["size"], size, *SIZE_RANGE, "(1 = Labrador)")
    budget = resolve(budget)
    if not path.closed and laps != 1:
        raise InputError("laps apply to closed path graphs only", field="laps")
    distance = path.total_length * (laps if path.closed else 1.0)
    if distance <= 0:
        raise InputError("the path has zero length")
    if not np.isfinite(distance):
        raise InputError(name["laps"], f" {laps:g}: the walk would be {distance:g} m long")
    V = speed_profile(speed)
    hip_h = HIP_HEIGHT * size
    probe = np.asarray(V(np.linspace(0.0, distance, _PROBE)), dtype=float)
    if not np.all(np.isfinite(probe)) or np.any(probe <= 0):
        raise InputError(
            "speed must be a positive, finite number of m/s everywhere on the path", field="speed"
        )
    if isinstance(g, Gait):
        check_gait_range(g, probe, hip_h)
    if start_stop is None:
        start_stop = not path.closed
    if start_stop and path.closed:
        raise InputError(
            "a standing start and stop applies to open path graphs only", field="start_stop"
        )
    body = V
    lead = 0.0
    if start_stop:
        # Froude similarity: speeds scale with sqrt(size), accelerations not.
        v0 = STANDING_SPEED * np.sqrt(size)
        body = start_stop_speed(V, distance, v0)
        # One gait cycle at the slowest speed: every leg finishes (or starts)
        # its step while the body stands.
        lead = float(stride_length(GAITS["walk"] if g == AUTO else g, v0, hip_h))
    if refuse_too_fast:
        _refuse_too_fast(path, g, size, distance, body)
    _check_acceleration(V, distance, name["speed"])
    lam_max = float(longest_stride(g, probe.max(), hip_h))
    pad = 2.0 * lam_max + 1.5 * size
    grid_step = GRID_STEP * size

    first, last = -lead, distance + lead
    duration = walk_duration(body, first, last)
    frames_f = duration * fps + 1.0
    grid_f = (last - first + 2 * pad) / grid_step + 1.0
    joints = len(dog_skeleton(1.0))
    memory = walk_memory(frames_f, joints, grid_f)
    blame = _blame(path, g, speed, fps, laps, size, distance, duration, lam_max, label)
    detail = f"{duration:.3g} s of walking over {distance:.3g} m at {fps:g} fps"
    budget.check(blame, frames_f, memory, detail)
    return WalkSpec(
        gait=g,
        fps=fps,
        laps=laps,
        size=size,
        distance=distance,
        speed=body,
        asked=V,
        probe=probe,
        start_stop=start_stop,
        lead=lead,
        pad=pad,
        hip_height=hip_h,
        grid_step=grid_step,
        frames=int(frames_f),
        grid_points=int(grid_f),
        memory=memory,
        budget=budget,
        blame=blame,
        detail=detail,
    )


def _check_acceleration(V: Callable[[np.ndarray], np.ndarray], distance: float, name: Name) -> None:
    """A profile asking more acceleration than a dog has is refused, naming its knots
    (or, for a function, where)."""
    if isinstance(V, SpeedProfile):
        if len(V.s) > 1:
            check_acceleration(V.s, V.v, where=name)
        return
    s = np.linspace(0.0, distance, _DURATION_PROBE)
    a = np.abs(acceleration_along(V, s))
    k = int(np.argmax(a))
    if a[k] > MAX_ACCELERATION * 1.001:
        raise InputError(
            name, f": at {s[k]:.3g} m the dog would change speed at {a[k]:.3g} m/s²; a dog "
            f"manages at most {MAX_ACCELERATION:.3g} m/s² (0.6 g, Williams et al. 2009)"
        )  # fmt: skip


def walk_duration(V: Callable[[np.ndarray], np.ndarray], first: float, last: float) -> float:
    """Seconds to walk from arc length ``first`` to ``last`` (metres) at ``V(s)``:
    ``integral ds / V`` by the midpoint rule (1/V is bounded, so the estimate is
    close whatever the profile)."""
    edges = np.linspace(first, last, _DURATION_PROBE)
    mid = 0.5 * (edges[1:] + edges[:-1])
    v_mid = np.asarray(V(np.clip(mid, first, last)), dtype=float)
    if v_mid.shape != mid.shape or not np.all(np.isfinite(v_mid)) or np.any(v_mid <= 0):
        raise InputError(
            "speed must be a positive, finite number of m/s everywhere on the path", field="speed"
        )
    return float(np.sum(np.diff(edges) / v_mid))


def check_frames(spec: WalkSpec, frames: int) -> None:
    """The exact frame count, once the timeline has it, against the budget
    (the estimate may fall a frame or so short of it)."""
    joints = len(dog_skeleton(1.0))
    memory = walk_memory(frames, joints, spec.grid_points)
    spec.budget.check(spec.blame, frames, memory, spec.detail)


def _refuse_too_fast(
    path: Path,
    g: Gait | str,
    size: float,
    distance: float,
    V: Callable[[np.ndarray], np.ndarray],
) -> None:
    """Refuse a speed far beyond the gait's fastest, naming where it is asked for."""
    top = fastest(g, size)
    if top is None:
        return
    s = np.linspace(0.0, distance, _DURATION_PROBE)
    v = np.asarray(V(s), dtype=float)
    if v.max() <= TOO_FAST * top:
        return
    # Name where the dog is fastest; of several such places, a line if any
    # (a steady stretch, as the reach check on the posed walk would name).
    fast = np.flatnonzero(v >= v.max() * (1 - 1e-9))
    pts = path.evaluate(s[fast], extend=True)
    k = int(np.argmax(pts.curvature == 0))
    seg = int(pts.segment[k])
    v = v[fast]
    name = AUTO_GAITS[-1] if g == AUTO else gait_name(g)
    raise ReachError(
        f"speed {v[k]:.3g} m/s on {path.labels[seg]} is too fast for a {name} of this dog "
        f"(size {size:g}): its fastest {name} is {top:.2g} m/s",
        field="speed",
        objects=path.refs(seg),
    )


def _blame(
    path: Path,
    g: Gait | str,
    speed: Any,
    fps: float,
    laps: float,
    size: float,
    distance: float,
    duration: float,
    lam_max: float,
    label: Mapping[str, str],
) -> Name:
    """The argument that makes a walk too big: the one furthest from an ordinary walk
    (one lap of a 100 m path at 1 m/s and 60 fps, a dog of size 1), with its value."""
    mean_v = distance / duration
    ordinary_lam = float(longest_stride(g, 1.0, HIP_HEIGHT * size))
    constant = isinstance(speed, int | float | np.integer | np.floating)
    speed_text = f"{speed:g}" if constant else f"(mean {mean_v:.3g} m/s)"
    factors = {
        "laps": (laps if path.closed else 0.0, f"{label['laps']} {laps:g}"),
        "fps": (fps / 60.0, f"{label['fps']} {fps:g}"),
        "speed": (
            max(1.0 / mean_v, lam_max / ordinary_lam),
            f"{label['speed']} {speed_text}",
        ),
        "path": (path.total_length / 100.0, f"{label['path']} ({path.total_length:.3g} m long)"),
        "size": (1.0 / size, f"{label['size']} {size:g}"),
    }
    key = max(factors, key=lambda k: factors[k][0])
    return Name(key, factors[key][1])
