"""Gait patterns: duty factor, per-leg phase offsets, stride length vs speed.

Legs are ordered LF, RF, LH, RH. A leg's phase is ``phi - offset``: it touches
down when that is a whole number and lifts off a fraction ``duty_factor`` of a
cycle later.

Defaults from dog biomechanics:

* walk: lateral-sequence (LH, LF, RH, RF a quarter cycle apart), duty factor
  0.70 — dogs walk with duty factors of about 0.6–0.75 (Hildebrand, *Symmetrical
  gaits of dogs in relation to body build*, J. Morphol. 1968; Maes et al., J.
  Exp. Biol. 211, 2008), statically stable for duty factor >= 0.75 and with at
  least two feet down throughout for any duty factor >= 0.5;
* trot: diagonal pairs in phase, duty factor 0.45 (0.4–0.5 in trotting dogs);
* pace: lateral pairs in phase, duty factor 0.50.

The trot uses a stride coefficient of 1.9 instead of 2.3: trotting dogs step
at 2-2.5 Hz at 2 m/s, and with the longer strides of the general fit this
dog's fore legs could not trot faster than about 1.8 m/s.

Stride length follows Alexander & Jayes' dynamic similarity hypothesis
(J. Zool. 201, 135–152, 1983): relative stride length
``lambda / h = 2.3 * Fr ** 0.3`` with Froude number ``Fr = V**2 / (g h)`` and
``h`` the hip height; stride frequency ``f = V / lambda`` therefore rises with
speed (as ``V ** 0.4``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from quadwalk.errors import InputError

G = 9.81  #: gravitational acceleration, m/s^2


@dataclass(frozen=True)
class Gait:
    """A symmetric gait.

    Parameters
    ----------
    name : str
    duty_factor : float
        Fraction of a cycle each foot is on the ground, in (0, 1).
    phase_offsets : tuple of float, length 4
        Touch-down phase of LF, RF, LH, RH, cycles in [0, 1).
    stride_coefficient, stride_exponent : float
        ``lambda / h = coefficient * Fr ** exponent`` (Alexander & Jayes 1983).
    """

    name: str
    duty_factor: float
    phase_offsets: tuple[float, float, float, float]
    stride_coefficient: float = 2.3
    stride_exponent: float = 0.3

    def __post_init__(self) -> None:
        if not 0.0 < self.duty_factor < 1.0:
            raise InputError(
                f"gait {self.name}: duty factor must be in (0, 1), got {self.duty_factor}"
            )
        if len(self.phase_offsets) != 4:
            raise InputError(f"gait {self.name}: needs 4 phase offsets (LF, RF, LH, RH)")


WALK = Gait("walk", 0.70, (0.25, 0.75, 0.0, 0.5))
TROT = Gait("trot", 0.45, (0.0, 0.5, 0.5, 0.0), stride_coefficient=1.9)
PACE = Gait("pace", 0.50, (0.0, 0.5, 0.0, 0.5))
GAITS = {g.name: g for g in (WALK, TROT, PACE)}


def get_gait(name: str | Gait) -> Gait:
    """A gait by name (walk, trot, pace), or the gait itself."""
    if isinstance(name, Gait):
        return name
    try:
        return GAITS[name]
    except KeyError:
        raise InputError(f"unknown gait {name!r} (known: {', '.join(GAITS)})") from None


def stride_length(gait: Gait, speed: ArrayLike, hip_height: float) -> NDArray[np.float64]:
    """Stride length (distance per gait cycle), metres.

    Parameters
    ----------
    speed : array, shape (...)
        m/s, > 0.
    hip_height : float
        Metres.

    Returns
    -------
    lam : array, shape (...)
    """
    V = np.asarray(speed, dtype=float)
    Fr = V * V / (G * hip_height)
    return gait.stride_coefficient * hip_height * Fr**gait.stride_exponent
