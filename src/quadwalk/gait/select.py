"""Which gait, where: the gait chosen by speed, and phase-continuous transitions.

A walk's gait is described along the arc-length grid of its timeline by a
:class:`GaitTrack`: at every grid sample the blend weights of the gaits in
use, and the duty factor, per-leg phase offsets and stride length they give.
A single gait is a track with one constant weight.

``auto`` picks the gait from the Froude number ``Fr = V**2 / (g h)`` of the
asked speed (h: the dog's hip height), with hysteresis so that a speed
hovering near a threshold does not flicker:

=============  ==============  ===============
change         up at Fr        back down at Fr
=============  ==============  ===============
walk -> trot   0.40            0.30
trot -> canter 2.0             1.6
canter->gallop 3.0             2.5
=============  ==============  ===============

Alexander & Jayes (J. Zool. 201, 1983) put the walk-trot change of
quadrupeds near Fr 0.3-0.5 and the trot-gallop change near Fr 2-3; Maes et
al. (J. Exp. Biol. 211, 2008) saw dogs canter in a narrow band between trot
and gallop. The walk threshold sits low in its range because this dog's
walk reaches only Fr 0.42 before its legs run out of reach.

A change is spread over :data:`TRANSITION_CYCLES` gait cycles: the weights
follow a smooth step in gait *phase*, so duty factor, phase offsets and
stride length all change continuously and, since an offset moves at most
half a cycle over 1.5 cycles, every leg's own phase ``phi - offset`` keeps
increasing: no foot ever jumps or steps backwards. Each gait's offsets are
first shifted by the constant (the phase origin is arbitrary) that makes
them closest to the previous gait's, so a transition moves the feet as
little as possible.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from quadwalk.constants import G
from quadwalk.errors import InputError, Name
from quadwalk.gait.patterns import AUTO, GAITS, Gait, froude, get_gait, stride_length

#: Gaits ``auto`` chooses from, slowest first.
AUTO_GAITS = ("walk", "trot", "canter", "gallop")
#: (up, down) Froude thresholds between consecutive AUTO_GAITS.
AUTO_THRESHOLDS = ((0.40, 0.30), (2.0, 1.6), (3.0, 2.5))
#: Gait cycles over which a transition is spread.
TRANSITION_CYCLES = 1.5


@dataclass(frozen=True, eq=False)
class GaitTrack:
    """The gait along a timeline's arc-length grid.

    Attributes
    ----------
    gaits : tuple of Gait, length K
        The gaits in use; ``offsets`` of each aligned to the previous one.
    weight : array, shape (G, K)
        Blend weight of each gait at each grid sample, summing to 1.
    duty : array, shape (G,)
        Duty factor.
    offsets : array, shape (G, 4)
        Touch-down phase offsets of LF, RF, LH, RH, cycles (not wrapped).
    inv_stride : array, shape (G,)
        1 / stride length, 1/m: the phase advances by it per metre.
    spine_flex, bob, crouch : array, shape (G,)
        Blended spine pitch amplitude (rad), vertical bob and how much lower
        the trunk runs (size 1, m).
    flight : array, shape (G,)
        How much the trunk flies, 0..1, where no foot is down.
    """

    gaits: tuple[Gait, ...]
    weight: NDArray[np.float64]
    duty: NDArray[np.float64]
    offsets: NDArray[np.float64]
    inv_stride: NDArray[np.float64]
    spine_flex: NDArray[np.float64]
    bob: NDArray[np.float64]
    crouch: NDArray[np.float64]
    flight: NDArray[np.float64]

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(g.name for g in self.gaits)

    def dominant(self) -> NDArray[np.intp]:
        """Index into :attr:`gaits` of the gait with the largest weight, shape (G,)."""
        return np.argmax(self.weight, axis=1)


def hysteresis(x: NDArray[np.float64], up: float, down: float, start: bool) -> NDArray[np.bool_]:
    """A switch along ``x`` (shape (G,)): on where ``x >= up``, off where ``x <= down``,
    and as it last was in between (``start`` before any decision)."""
    on = x >= up
    decided = np.flatnonzero(on | (x <= down))
    said = on[decided]
    # The switch flips only where a decision differs from the one before: a few runs,
    # written by one repeat instead of a forward fill over every sample.
    flips = np.flatnonzero(said[1:] != said[:-1]) + 1
    starts = np.concatenate([[0], decided[:1], decided[flips]])
    state = np.concatenate([[start], said[:1], said[flips]])
    return np.repeat(state, np.diff(np.append(starts, len(x))))


def auto_index(fr: NDArray[np.float64]) -> NDArray[np.intp]:
    """Index into AUTO_GAITS chosen along the Froude numbers ``fr`` (shape (G,))."""
    level = np.zeros(len(fr), dtype=np.intp)
    first = fr[0] if len(fr) else 0.0
    for up, down in AUTO_THRESHOLDS:
        # Before any threshold is crossed, the gait is the one for the first speed
        # (midpoints of the hysteresis bands decide).
        level += hysteresis(fr, up, down, start=bool(first >= 0.5 * (up + down)))
    return level


def _aligned(gaits: list[Gait]) -> list[NDArray[np.float64]]:
    """Each gait's offsets shifted (a constant, and whole cycles per leg) to lie closest
    to the previous gait's, so that a blend between neighbours moves the feet least."""
    out = [np.asarray(gaits[0].phase_offsets, dtype=float)]
    for g in gaits[1:]:
        prev, cur = out[-1], np.asarray(g.phase_offsets, dtype=float)
        shifts = np.linspace(0.0, 1.0, 400, endpoint=False)
        d = cur[None, :] + shifts[:, None] - prev[None, :]
        d -= np.round(d)
        best = shifts[np.argmin(np.sum(d * d, axis=1))]
        diff = cur + best - prev
        out.append(prev + diff - np.round(diff))
    return out


def gait_track(
    gait: str | Gait,
    s: NDArray[np.float64],
    speed: NDArray[np.float64],
    hip_height: float,
) -> GaitTrack:
    """The gait along a grid.

    Parameters
    ----------
    gait : str or Gait
        A gait, its name, or ``"auto"`` (chosen by speed).
    s : array, shape (G,)
        The grid's arc lengths, metres, increasing.
    speed : array, shape (G,)
        Asked speed along the grid, m/s, > 0.
    hip_height : float
        Metres.

    A change is spread in the phase of the unblended gaits (each sample's
    chosen gait's own stride): close enough to the blended phase to set how
    far a transition reaches.
    """
    fr = froude(speed, hip_height)
    if gait == AUTO:
        index = auto_index(fr)
        # The gaits used, in AUTO_GAITS' order, by a count (np.unique would sort the grid).
        used = np.bincount(index, minlength=len(AUTO_GAITS)) > 0
        gaits = [GAITS[AUTO_GAITS[i]] for i in np.flatnonzero(used)]
        index = (np.cumsum(used) - 1)[index]
    else:
        gaits = [get_gait(gait)]
        index = np.zeros(len(speed), dtype=np.intp)
    K = len(gaits)
    if K == 1:
        return _one_gait_track(gaits[0], fr, speed, hip_height)
    inv_k = np.stack([1.0 / stride_length(g, speed, hip_height) for g in gaits], axis=1)
    rows = np.arange(len(speed))
    unblended = inv_k[rows, index]  # 1/m of each sample's own gait
    hint = np.concatenate([[0.0], np.cumsum(0.5 * np.diff(s) * (unblended[1:] + unblended[:-1]))])
    weight = np.zeros((len(speed), K))
    weight[rows, index] = 1.0
    weight = _smooth_in_phase(weight, hint, TRANSITION_CYCLES)
    offs = np.stack(_aligned(gaits))  # (K, 4)
    duty = np.zeros(len(speed))
    bob = np.zeros(len(speed))
    crouch = np.zeros(len(speed))
    flight = np.zeros(len(speed))
    for k, g in enumerate(gaits):
        duty += weight[:, k] * g.duty_at(fr)
        bob += weight[:, k] * g.bob_at(fr)
        crouch += weight[:, k] * g.crouch_at(fr)
        flight += weight[:, k] * g.flight_at(fr)
    return GaitTrack(
        gaits=tuple(gaits),
        weight=weight,
        duty=duty,
        offsets=weight @ offs,
        inv_stride=np.sum(weight * inv_k, axis=1),
        spine_flex=weight @ np.array([g.spine_flex for g in gaits]),
        bob=bob,
        crouch=crouch,
        flight=flight,
    )


def _one_gait_track(
    g: Gait, fr: NDArray[np.float64], speed: NDArray[np.float64], hip_height: float
) -> GaitTrack:
    """The track of a single gait (no blend to compute: most walks)."""
    n = len(speed)
    return GaitTrack(
        gaits=(g,),
        weight=np.ones((n, 1)),
        duty=g.duty_at(fr),
        offsets=np.broadcast_to(np.asarray(g.phase_offsets, dtype=float), (n, 4)),
        inv_stride=1.0 / stride_length(g, speed, hip_height),
        spine_flex=np.full(n, g.spine_flex),
        bob=g.bob_at(fr),
        crouch=g.crouch_at(fr),
        flight=g.flight_at(fr),
    )


def _smooth_in_phase(
    weight: NDArray[np.float64], phase: NDArray[np.float64], cycles: float
) -> NDArray[np.float64]:
    """Weights made smooth steps of width ``cycles`` in phase (a Hann-window average)."""
    lo, hi = float(phase[0]), float(phase[-1])
    n = max(16, int(np.ceil((hi - lo) * 64)) + 1)  # 64 samples a cycle
    u = np.linspace(lo, hi, n)
    width = max(3, round(cycles * 64) | 1)
    kernel = np.hanning(width + 2)[1:-1]
    kernel /= kernel.sum()
    out = np.empty_like(weight)
    half = width // 2
    for k in range(weight.shape[1]):
        on_u = np.interp(u, phase, weight[:, k])
        padded = np.pad(on_u, half, mode="edge")
        smooth = np.convolve(padded, kernel, mode="valid")
        out[:, k] = np.interp(phase, u, smooth)
    return out / out.sum(axis=1, keepdims=True)


def check_gait_range(gait: Gait, speed: NDArray[np.float64], hip_height: float) -> None:
    """An explicit gait asked below its lowest Froude number: InputError naming the range."""
    fr = froude(speed, hip_height)
    if gait.min_froude > 0 and float(np.min(fr)) < gait.min_froude:
        v_min = float(np.sqrt(gait.min_froude * G * hip_height))
        raise InputError(
            f"speed {float(np.min(speed)):.3g} m/s is too slow for a {gait.name} of this dog: "
            f"its {gait.name} starts at {v_min:.2g} m/s (Froude number {gait.min_froude:g}); "
            "use ", Name("gait", "--gait auto"), field="speed",
        )  # fmt: skip


__all__ = [
    "AUTO_GAITS",
    "AUTO_THRESHOLDS",
    "TRANSITION_CYCLES",
    "GaitTrack",
    "auto_index",
    "check_gait_range",
    "gait_track",
    "hysteresis",
]
