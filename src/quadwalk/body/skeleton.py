"""The dog's skeleton: joint names, hierarchy and rest pose, scaled by ``size``.

Frames: the dog faces +x, +y is its left, +z is up; metres. In the rest (bind)
pose every joint's local rotation is the identity: the axial skeleton runs
along x, the legs hang straight down (-z). A joint is named after the bone
that starts at it, so ``LF_radius`` sits at the left fore elbow and
``LF_paw`` at the left fore foot's ground contact point.

Proportions are those of a Labrador retriever (withers about 0.57 m): limb
segment lengths humerus 0.15, radius/ulna 0.18, metacarpus 0.07 m; femur
0.16, tibia 0.18, metatarsus 0.11 m, the values this project's issue #3 takes
from published limb measurements of medium retriever-type dogs (see Fischer &
Lilje, *Dogs in Motion*, VDH 2011). The scapula is 0.15 m, not the 0.08 m
listed there: with 0.08 m the withers could not stand higher than about
0.48 m over these leg bones, and a Labrador's scapula, dorsal border to
glenoid, measures about 0.15-0.17 m. Trunk and neck dimensions are estimated
from the breed's conformation: shoulder-hip distance 0.52 m, scapula tops
0.44 m (the spinous processes and muscle of the withers rise above them) and
hip joints 0.37 m above the ground when standing.

Joints (stable order, parent first)::

    root            ground point under the body centre (carries heading and lean)
    spine_mid       body centre, mid back
    spine_front, chest, neck1, neck2, head          forward chain
    spine_rear, pelvis, tail1..tail4                backward chain
    {L,R}F_scapula, _humerus, _radius, _metacarpus, _paw   fore legs (parent chest)
    {L,R}H_femur, _tibia, _metatarsus, _paw                hind legs (parent pelvis)
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np
from numpy.typing import NDArray

LEGS = ("LF", "RF", "LH", "RH")
#: Standing hip joint height of the size-1 dog, metres (the planners' stride length and
#: Froude scaling use it; the rest pose below has the hip joints at this height).
HIP_HEIGHT = 0.37
FORE_BONES = ("scapula", "humerus", "radius", "metacarpus", "paw")
HIND_BONES = ("femur", "tibia", "metatarsus", "paw")

# Rest offsets of each joint from its parent, size 1 (metres).
_AXIAL: tuple[tuple[str, str | None, tuple[float, float, float]], ...] = (
    ("root", None, (0.0, 0.0, 0.0)),
    ("spine_mid", "root", (0.0, 0.0, 0.44)),
    ("spine_front", "spine_mid", (0.13, 0.0, 0.0)),
    ("chest", "spine_front", (0.13, 0.0, 0.01)),
    ("neck1", "chest", (0.09, 0.0, 0.03)),
    ("neck2", "neck1", (0.08, 0.0, 0.08)),
    ("head", "neck2", (0.05, 0.0, 0.06)),
    ("spine_rear", "spine_mid", (-0.13, 0.0, 0.0)),
    ("pelvis", "spine_rear", (-0.13, 0.0, 0.0)),
    ("tail1", "pelvis", (-0.07, 0.0, 0.02)),
    # The tail hangs from the croup in the rest pose (a Labrador's otter tail).
    ("tail2", "tail1", (-0.07, 0.0, -0.04)),
    ("tail3", "tail2", (-0.05, 0.0, -0.065)),
    ("tail4", "tail3", (-0.03, 0.0, -0.075)),
)

#: Limb segment lengths at size 1, metres (Labrador retriever).
FORE_LENGTHS = {"scapula": 0.15, "humerus": 0.15, "radius": 0.18, "metacarpus": 0.07}
HIND_LENGTHS = {"femur": 0.16, "tibia": 0.18, "metatarsus": 0.11}

# Where each limb attaches to its girdle, size 1: scapula top beside the chest
# (forward and down of the withers), hip joint below and behind the pelvis.
_SCAPULA_ATTACH = (0.0, 0.065, -0.01)
_HIP_ATTACH = (-0.02, 0.07, -0.07)


@dataclass(frozen=True, eq=False)
class Skeleton:
    """A joint hierarchy with its rest pose.

    Parameters
    ----------
    names : tuple of str, length J
    parents : array of int, shape (J,)
        Parent index, -1 for the root; parents come before children.
    offsets : array, shape (J, 3)
        Rest translation of each joint in its parent's frame, metres.
    size : float
        Scale relative to the Labrador-sized default.
    """

    names: tuple[str, ...]
    parents: NDArray[np.intp]
    offsets: NDArray[np.float64]
    size: float = 1.0

    def __len__(self) -> int:
        return len(self.names)

    def index(self, name: str) -> int:
        """Index of a joint by name; InputError (a ValueError) naming it when absent."""
        try:
            return self.names.index(name)
        except ValueError:
            from quadwalk.errors import InputError

            raise InputError(
                f"no joint {name!r}: this is not quadwalk's dog skeleton (an animation of a "
                "user's rig is exported with quadwalk walk --rig, not re-posed as the dog)"
            ) from None

    @cached_property
    def rest_positions(self) -> NDArray[np.float64]:
        """World joint positions in the rest pose, shape (J, 3), metres."""
        p = np.zeros((len(self), 3))
        for j, parent in enumerate(self.parents):
            if parent >= 0:
                p[j] = p[parent] + self.offsets[j]
        return p

    @cached_property
    def paw_indices(self) -> NDArray[np.intp]:
        """Joint indices of the four paws in :data:`LEGS` order."""
        return np.array([self.index(f"{leg}_paw") for leg in LEGS])

    def leg_joint(self, leg: str, bone: str) -> int:
        """Index of ``{leg}_{bone}``, e.g. ``leg_joint("LF", "radius")``."""
        return self.index(f"{leg}_{bone}")

    @property
    def fore_lengths(self) -> dict[str, float]:
        """Fore limb segment lengths at this size, metres."""
        return {k: v * self.size for k, v in FORE_LENGTHS.items()}

    @property
    def hind_lengths(self) -> dict[str, float]:
        """Hind limb segment lengths at this size, metres."""
        return {k: v * self.size for k, v in HIND_LENGTHS.items()}


@dataclass(frozen=True, eq=False)
class Proportions:
    """The measurements a walk is planned from; the Labrador's by default.

    A rig's proportions come from its rest pose (:func:`quadwalk.rig.drive.measure`).
    Speeds, strides and gait changes are Froude-scaled by ``hip_height``
    (``size`` is ``hip_height`` over the Labrador's 0.37 m), footholds sit
    under the rig's own feet and the swing clears the ground in proportion.

    Parameters
    ----------
    hip_height, shoulder_height : float
        Hip and shoulder joints above the ground at rest, metres.
    hip_width, shoulder_width : float
        Distance between the left and right hip (shoulder) joints, metres.
    footprint_x, footprint_y : array, shape (4,)
        Rest foot contact points relative to the body centre (LF RF LH RH),
        metres, x forward, y left.
    fore_length, hind_length : float
        Length of the fore (hind) leg chain, joint to joint, metres.
    clearance : float
        Peak swing height, metres.
    """

    hip_height: float
    shoulder_height: float
    hip_width: float
    shoulder_width: float
    footprint_x: NDArray[np.float64]
    footprint_y: NDArray[np.float64]
    fore_length: float
    hind_length: float
    clearance: float

    @property
    def size(self) -> float:
        """Froude-equivalent size: hip height over the Labrador's (1 = Labrador)."""
        return self.hip_height / HIP_HEIGHT


def dog_skeleton(size: float = 1.0) -> Skeleton:
    """The dog skeleton, scaled uniformly by ``size`` (1 = Labrador, withers 0.57 m)."""
    if not (np.isfinite(size) and size > 0):
        from quadwalk.errors import InputError

        raise InputError(f"size must be a positive number, got {size}", field="size")
    names: list[str] = []
    parents: list[int] = []
    offsets: list[tuple[float, float, float]] = []
    for name, parent, off in _AXIAL:
        names.append(name)
        parents.append(-1 if parent is None else names.index(parent))
        offsets.append(off)
    for leg in LEGS:
        side = 1.0 if leg[0] == "L" else -1.0
        fore = leg[1] == "F"
        bones = FORE_BONES if fore else HIND_BONES
        lengths = FORE_LENGTHS if fore else HIND_LENGTHS
        attach = _SCAPULA_ATTACH if fore else _HIP_ATTACH
        parent = names.index("chest" if fore else "pelvis")
        for k, bone in enumerate(bones):
            names.append(f"{leg}_{bone}")
            parents.append(parent)
            if k == 0:
                offsets.append((attach[0], side * attach[1], attach[2]))
            else:
                offsets.append((0.0, 0.0, -lengths[bones[k - 1]]))
            parent = len(names) - 1
    return Skeleton(
        names=tuple(names),
        parents=np.array(parents),
        offsets=np.array(offsets) * size,
        size=float(size),
    )
