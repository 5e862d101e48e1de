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

Faster gaits (Hildebrand, *Analysis of asymmetrical gaits*, J. Mammal. 58,
1977; Maes et al. 2008; Biancardi & Minetti, J. Exp. Biol. 215, 2012):

* canter: three-beat, trailing hind (RH), then the diagonal pair (LH, RF)
  nearly together, then the leading fore (LF); one flight after the lead;
* gallop: the dog's rotary gallop, hind pair then fore pair in a rotary
  order (LH, RH, RF, LF), two flights per stride (extended after the hinds
  push off, gathered after the fores); ``transverse-gallop`` takes the fore
  pair in the same order as the hinds (LH, RH, LF, RF);
* the trot becomes a *flying trot* (duty factor below 0.5, a flight between
  diagonal pairs) at the top of its range.

Duty factors fall with speed (Maes et al. 2008: 0.5 -> 0.35 in the trot, about
0.4 -> 0.2 in the gallop): :meth:`Gait.duty_at` interpolates each gait's
duty factor over its Froude range. Stride frequency rises with speed in the
trot and nearly levels off in the gallop (Heglund & Taylor, J. Exp. Biol.
138, 1988): the gallop's stride exponent 0.45 gives ``f ~ V ** 0.1``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from quadwalk.constants import G
from quadwalk.errors import InputError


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
    #: Duty factor at ``duty_froude[1]`` and above (``None``: constant ``duty_factor``).
    duty_fast: float | None = None
    #: Froude numbers between which the duty factor falls from ``duty_factor`` to ``duty_fast``.
    duty_froude: tuple[float, float] = (0.0, 1.0)
    #: Lowest Froude number of the gait (a gallop needs speed for its flights).
    min_froude: float = 0.0
    #: Spine pitch amplitude (flexion and extension with the stride), radians.
    spine_flex: float = 0.0
    #: Amplitude of the trunk's vertical bob, size 1, metres (gaits without flight).
    bob: float = 0.0
    #: How much lower the trunk runs at the top of the duty range, size 1, metres (a
    #: galloping dog runs low: its legs reach further forward and back).
    crouch: float = 0.0

    def __post_init__(self) -> None:
        if not 0.0 < self.duty_factor < 1.0:
            raise InputError(
                f"gait {self.name}: duty factor must be in (0, 1), got {self.duty_factor}",
                field="gait",
            )
        if len(self.phase_offsets) != 4:
            raise InputError(
                f"gait {self.name}: needs 4 phase offsets (LF, RF, LH, RH)", field="gait"
            )
        if self.duty_fast is not None and not 0.0 < self.duty_fast < 1.0:
            raise InputError(
                f"gait {self.name}: duty_fast must be in (0, 1), got {self.duty_fast}", field="gait"
            )

    def _fast_weight(self, froude: ArrayLike) -> NDArray[np.float64]:
        Fr = np.asarray(froude, dtype=float)
        if self.duty_fast is None:
            return np.zeros(Fr.shape)
        lo, hi = self.duty_froude
        return np.clip((Fr - lo) / (hi - lo), 0.0, 1.0)

    def duty_at(self, froude: ArrayLike) -> NDArray[np.float64]:
        """Duty factor at Froude number ``froude``, shape of ``froude``."""
        w = self._fast_weight(froude)
        fast = self.duty_factor if self.duty_fast is None else self.duty_fast
        return self.duty_factor + w * (fast - self.duty_factor)

    def crouch_at(self, froude: ArrayLike) -> NDArray[np.float64]:
        """How much lower the trunk runs at ``froude``, size 1, metres: half of
        :attr:`crouch` at the slow end of the duty range, all of it at the fast end."""
        return self.crouch * (0.5 + 0.5 * self._fast_weight(froude))

    def flight_at(self, froude: ArrayLike) -> NDArray[np.float64]:
        """How much the trunk flies (0..1) where the feet leave the ground at ``froude``:
        fully in gaits without a bob (canter, gallop), in the others as their bob gives
        way (the flying trot). A slow gait whose feet happen to part is not flying."""
        if self.bob == 0.0:
            return np.ones(np.shape(froude))
        return self._fast_weight(froude)

    def bob_at(self, froude: ArrayLike) -> NDArray[np.float64]:
        """Bob amplitude at ``froude``, size 1, metres: it gives way to ballistic flight as
        the duty factor falls (the flying trot)."""
        return self.bob * (1.0 - self._fast_weight(froude))


WALK = Gait("walk", 0.70, (0.25, 0.75, 0.0, 0.5), bob=0.008)
TROT = Gait(
    "trot", 0.45, (0.0, 0.5, 0.5, 0.0), stride_coefficient=1.9,
    duty_fast=0.36, duty_froude=(1.2, 2.2), bob=0.014,
)  # fmt: skip
PACE = Gait("pace", 0.50, (0.0, 0.5, 0.0, 0.5), bob=0.012)
CANTER = Gait(
    "canter", 0.40, (0.55, 0.30, 0.25, 0.0), stride_coefficient=1.9, stride_exponent=0.4,
    duty_fast=0.30, duty_froude=(1.5, 3.5), min_froude=1.0, spine_flex=0.08, crouch=0.05,
)  # fmt: skip
GALLOP = Gait(
    "gallop", 0.32, (0.55, 0.45, 0.0, 0.10), stride_coefficient=1.9, stride_exponent=0.45,
    duty_fast=0.16, duty_froude=(2.5, 10.0), min_froude=1.5, spine_flex=0.16, crouch=0.10,
)  # fmt: skip
TRANSVERSE_GALLOP = Gait(
    "transverse-gallop", 0.32, (0.45, 0.55, 0.0, 0.10), stride_coefficient=1.9,
    stride_exponent=0.45, duty_fast=0.16, duty_froude=(2.5, 10.0), min_froude=1.5,
    spine_flex=0.16, crouch=0.10,
)  # fmt: skip
GAITS = {g.name: g for g in (WALK, TROT, PACE, CANTER, GALLOP, TRANSVERSE_GALLOP)}
#: The gait chosen by speed: ``auto`` (see :mod:`quadwalk.gait.select`).
AUTO = "auto"


def get_gait(name: str | Gait) -> Gait:
    """A gait by name (walk, trot, pace, canter, gallop, transverse-gallop), or the gait."""
    if isinstance(name, Gait):
        return name
    try:
        return GAITS[name]
    except KeyError:
        raise InputError(
            f"unknown gait {name!r} (known: {', '.join(GAITS)})", field="gait"
        ) from None


def froude(speed: ArrayLike, hip_height: float) -> NDArray[np.float64]:
    """Froude number ``V**2 / (g h)`` of ``speed`` (m/s) for hip height ``h`` (m)."""
    V = np.asarray(speed, dtype=float)
    return V * V / (G * hip_height)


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
