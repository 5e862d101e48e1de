"""Every stride named by its own footfalls: the gait classifier behind ``quadwalk check``.

It reads only the contact array (and time, speed), never the gait the
generator meant, so it checks any file. A stride runs from one touch-down of
the left hind foot to the next. Within it each leg's duty factor is its
stance time over the stride time, and its *limb phase* the time of its
touch-down after the left hind's, over the stride time (Hildebrand's gait
diagrams: J. Morphol. 1968, J. Mammal. 1977). Then:

* **symmetric** gaits have the two feet of each pair half a cycle apart; the
  fore-hind lag ``p`` of LF after LH names them: near 0 a pace, near 1/2 a
  trot, between them a walk (a lateral-sequence walk has ``p`` near 1/4);
* **asymmetric** gaits have the pairs out of that phase: a diagonal pair
  landing nearly together (within :data:`TOGETHER` of a cycle) makes a
  three-beat **canter**; otherwise a **gallop**, *rotary* when the fore feet
  land in the opposite order to the hind feet and *transverse* when in the
  same order;
* a stride whose legs disagree (duty factors spread by more than
  :data:`DUTY_SPREAD`, or a lone stride unlike both neighbours: a gait change
  under way) is a **transition**.

The flight fraction is the share of the stride with no foot down.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

#: Largest deviation from 1/2 of a pair's lag for a symmetric gait, cycles.
SYMMETRY_TOL = 0.12
#: Largest lag of a diagonal pair that lands "together" (a canter), cycles.
TOGETHER = 0.08
#: Largest spread of the legs' duty factors within one stride of a steady gait.
DUTY_SPREAD = 0.12
#: Gait names the classifier gives.
NAMES = ("walk", "trot", "pace", "canter", "gallop", "transverse-gallop", "transition")
_LF, _RF, _LH, _RH = 0, 1, 2, 3


@dataclass(frozen=True, eq=False)
class Strides:
    """The strides of an animation, one row each.

    Attributes
    ----------
    start, end : array of int, shape (N,)
        First and one-past-last frame (consecutive left-hind touch-downs).
    gait : array of str, shape (N,)
        The classified gait (one of :data:`NAMES`).
    duty : array, shape (N, 4)
        Each leg's duty factor (LF, RF, LH, RH).
    limb_phase : array, shape (N, 4)
        Each leg's touch-down after the left hind's, cycles in [0, 1).
    flight : array, shape (N,)
        Fraction of the stride with no foot on the ground.
    frequency : array, shape (N,)
        Strides per second, Hz.
    speed : array, shape (N,)
        Mean body speed over the stride, m/s.
    """

    start: NDArray[np.intp]
    end: NDArray[np.intp]
    gait: NDArray[np.str_]
    duty: NDArray[np.float64]
    limb_phase: NDArray[np.float64]
    flight: NDArray[np.float64]
    frequency: NDArray[np.float64]
    speed: NDArray[np.float64]

    def __len__(self) -> int:
        return len(self.start)

    def frames_of(self, name: str, n_frames: int) -> NDArray[np.bool_]:
        """Frames inside strides classified ``name``, shape (F,)."""
        inside = np.zeros(n_frames + 1, np.int64)
        k = self.gait == name
        np.add.at(inside, self.start[k], 1)
        np.add.at(inside, self.end[k], -1)
        return np.cumsum(inside)[:-1] > 0


def _touchdowns(contact: NDArray[np.bool_], time: NDArray[np.float64]) -> list[NDArray]:
    """Touch-down times per leg (halfway between the frames either side)."""
    out = []
    for leg in range(4):
        x = contact[:, leg].astype(np.int8)
        td = np.flatnonzero(np.diff(x) == 1) + 1
        out.append(0.5 * (time[td] + time[td - 1]))
    return out


def classify(
    duty: NDArray[np.float64], limb_phase: NDArray[np.float64], resolution: ArrayLike = 0.0
) -> NDArray[np.str_]:
    """Gait names of strides from their duty factors (N, 4) and limb phases (N, 4);
    ``resolution`` (cycles, per stride or one for all) widens the tolerances to what the
    frame rate can tell apart."""
    res = np.asarray(resolution, dtype=float)
    sym_tol = np.maximum(SYMMETRY_TOL, res)
    together = np.maximum(TOGETHER, res)

    def lag(a: int, b: int) -> NDArray[np.float64]:
        return (limb_phase[:, b] - limb_phase[:, a]) % 1.0

    hind, fore = lag(_LH, _RH), lag(_LF, _RF)
    p = limb_phase[:, _LF]  # LF after LH
    symmetric = (np.abs(hind - 0.5) < sym_tol) & (np.abs(fore - 0.5) < sym_tol)
    near = lambda x, c: np.abs((x - c + 0.5) % 1.0 - 0.5)  # noqa: E731  (distance on the circle)
    sym = np.where(near(p, 0.5) < 0.125, "trot", np.where(near(p, 0.0) < 0.125, "pace", "walk"))
    diag = np.minimum(near(limb_phase[:, _LH], limb_phase[:, _RF]),
                      near(limb_phase[:, _RH], limb_phase[:, _LF]))  # fmt: skip
    lead_hind = np.sign(0.5 - hind)  # +: LH then RH within the first half cycle
    lead_fore = np.sign(0.5 - fore)
    gallop = np.where(lead_hind == lead_fore, "transverse-gallop", "gallop")
    asym = np.where(diag < together, "canter", gallop)
    out = np.where(symmetric, sym, asym).astype("<U17")
    # A pair neither half a cycle apart nor clearly asymmetric: between gaits.
    unclear = ~symmetric & ((np.abs(hind - 0.5) < 0.3) ^ (np.abs(fore - 0.5) < 0.3))
    return np.where(unclear, "transition", out)


def strides(
    contact: NDArray[np.bool_],
    time: NDArray[np.float64],
    speed: NDArray[np.float64],
    clock: NDArray[np.float64] | None = None,
) -> Strides:
    """Split a walk into strides at left-hind touch-downs and classify each.

    Parameters
    ----------
    contact : array of bool, shape (F, 4)
        LF, RF, LH, RH on the ground.
    time, speed : array, shape (F,)
        Seconds; body speed, m/s.
    clock : array, shape (F,), optional
        What duty factors and limb phases are shares of (default ``time``);
        the gait phase measures them as a plan states them, whatever the
        acceleration within a stride.
    """
    clock = time if clock is None else clock
    x = contact[:, _LH].astype(np.int8)
    td = np.flatnonzero(np.diff(x) == 1) + 1
    if len(td) < 2:
        empty = np.zeros((0, 4))
        return Strides(np.zeros(0, np.intp), np.zeros(0, np.intp), np.zeros(0, "<U17"), empty,
                       empty.copy(), np.zeros(0), np.zeros(0), np.zeros(0))  # fmt: skip
    start, end = td[:-1], td[1:]
    T = 0.5 * (time[end] + time[end - 1]) - 0.5 * (time[start] + time[start - 1])
    c0 = 0.5 * (clock[start] + clock[start - 1])
    C = 0.5 * (clock[end] + clock[end - 1]) - c0
    # Stance per stride and leg in clock units, by cumulative sums (no loop over
    # strides): each frame stands for the clock from halfway to its neighbours.
    dc = np.gradient(clock)
    cs = np.vstack([np.zeros((1, 4)), np.cumsum(contact * dc[:, None], axis=0)])
    duty = (cs[end] - cs[start]) / C[:, None]
    airborne = np.concatenate([[0], np.cumsum(~contact.any(axis=1) * dc)])
    flight = (airborne[end] - airborne[start]) / C
    limb = np.zeros((len(start), 4))
    for leg, tds in enumerate(_touchdowns(contact, clock)):
        if leg == _LH:
            continue
        # The leg's first touch-down at or after the stride's start.
        j = np.searchsorted(tds, c0 - 1e-12)
        ok = j < len(tds)
        limb[:, leg] = np.where(ok, (tds[np.minimum(j, len(tds) - 1)] - c0) / C % 1.0, np.nan)
    cv = np.concatenate([[0.0], np.cumsum(speed)])
    v = (cv[end] - cv[start]) / (end - start)
    # Events are known to a frame: 1.5 frames of the stride is as fine as it can tell.
    gait = classify(duty, np.nan_to_num(limb), 1.5 / (end - start))
    # Legs that disagree on their duty factor, or a lone stride between others: a gait
    # change under way, not a gait.
    gait[np.ptp(duty, axis=1) > DUTY_SPREAD] = "transition"
    if len(gait) >= 3:
        lone = (gait[1:-1] != gait[:-2]) & (gait[1:-1] != gait[2:])
        gait[1:-1][lone] = "transition"
    return Strides(start, end, gait, duty, limb, flight, 1.0 / T, v)


def transitions(st: Strides, s: NDArray[np.float64]) -> list[tuple[float, str, str]]:
    """Where the classified gait changes: (body arc length m, from, to), skipping
    ``transition`` strides in between."""
    out = []
    last = None
    for i, g in enumerate(st.gait):
        if g == "transition":
            continue
        if last is not None and g != last:
            out.append((float(s[st.start[i]]), str(last), str(g)))
        last = g
    return out


__all__ = ["NAMES", "Strides", "classify", "strides", "transitions"]
