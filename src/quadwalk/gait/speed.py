"""Speed along the walk: profiles in arc length or in time, what a dog can accelerate,
and easing off for arcs taken too fast.

A speed profile is given as knots, linear between them, either in arc length
(:class:`~quadwalk.gait.schedule.SpeedProfile`, metres : m/s) or in time
(:class:`TimeProfile`, seconds : m/s). A time profile becomes an arc-length
one by integrating it: ``s(t) = integral V dt``, so ``V(s)`` follows by
interpolation and the walk needs only one kind.

**Acceleration.** A dog cannot speed up or slow down at will: a quadruped's
acceleration is limited by pitching (the fore feet leave the ground when
speeding up, the hind feet when braking) before its muscles run out of power
(Williams, Tan, Usherwood & Wilson, *Pitch then power: limitations to
acceleration in quadrupeds*, Biol. Lett. 5, 2009: greyhounds and ponies stay
below about 0.6 g when starting). :data:`MAX_ACCELERATION` is 0.6 g for both;
by Froude similarity it is the same for dogs of every size. A profile asking
more is refused, naming the knots between which it happens.

**Easing for arcs.** With ``ease=True`` an arc the dog cannot take at the
asked speed is taken at the fastest speed it can (found as the walk's reach
check finds it, on a steady circle of that radius), and the speed comes down
before the arc and back up after it at :data:`EASE_ACCELERATION`:
``V(s) = min(V_asked(s), min_j sqrt(V_j^2 + 2 a d_j(s)))`` with ``d_j(s)`` the
distance from ``s`` to arc ``j``.
"""

from __future__ import annotations

import itertools
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from quadwalk.constants import G
from quadwalk.errors import InputError, Name

#: Largest forward acceleration and braking of a dog, m/s^2 (0.6 g; Williams et al. 2009).
MAX_ACCELERATION = 0.6 * G
#: How hard the dog slows for an arc and speeds up after it when easing, m/s^2.
EASE_ACCELERATION = 0.15 * G


@dataclass(frozen=True)
class TimeProfile:
    """Body speed as a function of time, piecewise linear between knots.

    Parameters
    ----------
    t : tuple of float
        Knot times, seconds, increasing, the first >= 0.
    v : tuple of float
        Speeds at the knots, m/s, > 0. Constant beyond the last knot.
    """

    t: tuple[float, ...]
    v: tuple[float, ...]

    def __post_init__(self) -> None:
        if len(self.t) != len(self.v) or not self.t:
            raise InputError("speed profile in time: needs matching, non-empty t and V knots")
        if any(not np.isfinite(v) or v <= 0 for v in self.v):
            raise InputError(f"speed must be a positive number of m/s, got {list(self.v)}")
        if self.t[0] < 0 or any(b <= a for a, b in zip(self.t, self.t[1:], strict=False)):
            raise InputError("speed profile in time: knot times must be >= 0 and increase")

    def arc_length(self, t: ArrayLike) -> NDArray[np.float64]:
        """Distance covered by time ``t`` (seconds, >= 0), metres; the speed is v[0]
        before the first knot and v[-1] after the last."""
        t = np.asarray(t, dtype=float)
        kt, kv = np.array(self.t), np.array(self.v)
        if kt[0] > 0:
            kt, kv = np.concatenate([[0.0], kt]), np.concatenate([[kv[0]], kv])
        slope = np.append(np.diff(kv) / np.diff(kt), 0.0)  # per interval; 0 after the last
        ks = np.concatenate([[0.0], np.cumsum(0.5 * (kv[1:] + kv[:-1]) * np.diff(kt))])
        i = np.clip(np.searchsorted(kt, t, side="right") - 1, 0, len(kt) - 1)
        dt = t - kt[i]
        # Within an interval the speed is linear in t, so s is quadratic in it.
        return ks[i] + kv[i] * dt + 0.5 * slope[i] * dt * dt

    def knots_in_arc_length(self, samples: int = 64) -> tuple[tuple[float, ...], tuple[float, ...]]:
        """(s, V) knots of the same profile (dense within each interval: V is not linear
        in s there, the error is below 1e-4 of the speed)."""
        kt = np.array(self.t)
        pieces = [np.linspace(a, b, samples) for a, b in itertools.pairwise(kt)]
        t = np.unique(np.concatenate([*pieces, kt]))
        return tuple(self.arc_length(t).tolist()), tuple(np.interp(t, kt, self.v).tolist())


def acceleration_along(V: Callable[[np.ndarray], np.ndarray], s: NDArray) -> NDArray:
    """Body acceleration ``V dV/ds`` (m/s^2) on the samples ``s`` (metres), shape of ``s``."""
    v = np.asarray(V(s), dtype=float)
    return v * np.gradient(v, s)


def check_acceleration(
    knots_s: Sequence[float],
    knots_v: Sequence[float],
    limit: float = MAX_ACCELERATION,
    *,
    where: str | Name = "speed",
) -> None:
    """Refuse a profile whose acceleration between two knots exceeds ``limit`` (m/s^2).

    Between knots (s0, v0) and (s1, v1) the speed is linear in s, so the
    acceleration ``V dV/ds`` is largest at the faster end: ``max(v0, v1) |v1 -
    v0| / (s1 - s0)``.
    """
    s, v = np.asarray(knots_s, float), np.asarray(knots_v, float)
    if len(s) < 2:
        return
    a = np.maximum(v[1:], v[:-1]) * np.abs(np.diff(v)) / np.diff(s)
    k = int(np.argmax(a))
    if a[k] > limit * (1 + 1e-9):
        verb = "speed up" if v[k + 1] > v[k] else "slow down"
        raise InputError(
            where, f": from knot {k + 1} ({s[k]:.3g} m, {v[k]:.3g} m/s) to knot {k + 2} "
            f"({s[k + 1]:.3g} m, {v[k + 1]:.3g} m/s) the dog would {verb} at {a[k]:.3g} m/s²; "
            f"a dog manages at most {limit:.3g} m/s² (0.6 g: quadrupeds pitch over beyond it, "
            "Williams et al. 2009)", field=where if isinstance(where, Name) else "speed",
        )  # fmt: skip


def eased(
    V: Callable[[np.ndarray], np.ndarray],
    arcs: Sequence[tuple[float, float, float]],
    *,
    acceleration: float = EASE_ACCELERATION,
) -> Callable[[np.ndarray], np.ndarray]:
    """``V(s)`` capped on each arc and eased into and out of it.

    Parameters
    ----------
    arcs : sequence of (s0, s1, v_max)
        Arc-length interval of an arc (metres, over every lap) and the fastest
        speed the dog takes it at, m/s.
    acceleration : float
        Braking before and speeding up after an arc, m/s^2.
    """
    if not arcs:
        return V
    A = np.asarray(arcs, dtype=float)

    def capped(s: np.ndarray) -> np.ndarray:
        s = np.asarray(s, dtype=float)
        out = np.asarray(V(s), dtype=float).copy()
        flat = out.reshape(-1)
        sf = s.reshape(-1)
        for s0, s1, vm in A:  # a few dozen arcs at most, each on the whole array
            d = np.maximum(0.0, np.maximum(s0 - sf, sf - s1))
            np.minimum(flat, np.sqrt(vm * vm + 2.0 * acceleration * d), out=flat)
        return out

    return capped


__all__ = [
    "EASE_ACCELERATION",
    "MAX_ACCELERATION",
    "TimeProfile",
    "acceleration_along",
    "check_acceleration",
    "eased",
]
