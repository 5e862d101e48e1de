"""Analytic leg inverse kinematics, vectorised over frames and legs.

Each leg works in its girdle's frame (chest for the fore legs, pelvis for the
hind legs; x forward, y left, z up) from its attachment point (the top of the
scapula, the hip joint). An abduction angle ``alpha`` about the girdle's x
axis turns the leg's sagittal plane onto the foot target; inside that plane a
bone's direction is the angle ``theta`` from straight down towards forward,
``(sin theta, 0, -cos theta)``.

Fore limb (scapula, humerus, radius/ulna, metacarpus): the scapula slopes
forward-down and swings with the leg; the metacarpus (pastern) keeps a small
forward slope in stance and folds back in swing; humerus and radius solve the
two-link problem from the shoulder joint to the carpus with the **elbow
pointing back**.

Hind limb (femur, tibia, metatarsus): the metatarsus stays parallel to the
femur (the pantograph-like coupling of the canine hind limb), which makes the
three-segment limb a two-link problem with links ``femur + metatarsus`` and
``tibia``, solved with the **stifle pointing forward** (and the hock back).

All lengths are for a size-1 dog; callers divide positions by the dog's size.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from quadwalk.body.skeleton import FORE_LENGTHS, HIND_LENGTHS

#: Scapula slope at rest (forward-down from vertical) and its share of the
#: leg's swing, radians and fraction.
SCAPULA_SLOPE = 0.45
SCAPULA_FOLLOW = 1.0
#: Pastern slope in stance and its fold at mid-swing, radians.
PASTERN_SLOPE = 0.2
PASTERN_FOLD = 1.1

#: Hard anatomical limits of the joint angles, radians: (low, high) of the
#: angle named (see :class:`LegAngles`).
JOINT_LIMITS: dict[str, tuple[float, float]] = {
    "abduction": np.radians((-35.0, 35.0)),
    "scapula": np.radians((-15.0, 75.0)),
    "shoulder": np.radians((-120.0, 30.0)),
    "elbow": np.radians((0.0, 150.0)),
    "carpus": np.radians((-150.0, 45.0)),
    "hip": np.radians((-50.0, 120.0)),
    "stifle": np.radians((-155.0, 0.0)),
    "hock": np.radians((0.0, 155.0)),
    # Lateral flexion of each spine joint (spine_front, chest, spine_rear,
    # pelvis): the canine thoracolumbar spine bends about 30 degrees a joint
    # here, so a 0.5 m body cannot curl tighter than about 0.4 m radius.
    "spine": np.radians((-30.0, 30.0)),
}

#: Fraction of full extension a leg may use; beyond it the knee would lock.
MAX_EXTENSION = 0.995


@dataclass(frozen=True, eq=False)
class LegSolution:
    """A leg's bone directions.

    Attributes
    ----------
    alpha : array, shape (...)
        Abduction about the girdle's x axis, radians.
    theta : array, shape (..., B)
        In-plane direction of each bone (fore: scapula, humerus, radius,
        metacarpus; hind: femur, tibia, metatarsus), radians.
    extension : array, shape (...)
        Distance spanned by the two-link part over its full length (reach
        ratio); > MAX_EXTENSION means out of reach.
    angles : dict of str to array, shape (...)
        Joint angles checked against :data:`JOINT_LIMITS`.
    """

    alpha: NDArray[np.float64]
    theta: NDArray[np.float64]
    extension: NDArray[np.float64]
    angles: dict[str, NDArray[np.float64]]


def _plane(d: NDArray[np.float64]) -> tuple[NDArray, NDArray, NDArray]:
    """Abduction and in-plane (x, z) coordinates of girdle-frame vectors (..., 3)."""
    alpha = np.arctan2(d[..., 1], -d[..., 2])
    return alpha, d[..., 0], np.negative(np.hypot(d[..., 1], d[..., 2]))


def _two_link(
    x: NDArray, z: NDArray, l1: float, l2: float, bend: float
) -> tuple[NDArray, NDArray, NDArray]:
    """Directions of two links from the origin to (x, z) in the plane.

    ``bend`` = -1 puts the middle joint behind the line (elbow back),
    +1 in front of it (stifle forward). Returns theta1, theta2, reach ratio.
    """
    if np.ndim(x) == 0 and np.ndim(z) == 0:  # one point: the in-place steps need arrays
        t1, t2, ratio = _two_link(np.atleast_1d(x), np.atleast_1d(z), l1, l2, bend)
        return t1[0], t2[0], ratio[0]
    D = np.hypot(x, z)
    ratio = D / (l1 + l2)
    # np.minimum/np.maximum are np.clip's numbers, several times faster on numpy 1.26.
    Dc = np.maximum(D, abs(l1 - l2) * 1.0001)
    np.minimum(Dc, (l1 + l2) * MAX_EXTENSION, out=Dc)
    # The same operations in place (a few large temporaries instead of twenty):
    # c = (l1^2 + Dc^2 - l2^2) / (2 l1 Dc), t1 = line + bend a.
    t1 = np.arctan2(x, -z)
    c = Dc * Dc
    c += l1 * l1
    c -= l2 * l2
    Dc *= 2 * l1
    c /= Dc
    np.maximum(c, -1.0, out=c)
    np.minimum(c, 1.0, out=c)
    a = np.arccos(c, out=c)
    a *= bend
    t1 += a
    # The middle joint (mx, mz) = l1 (sin t1, -cos t1); t2 aims from it at (x, z).
    mx = np.sin(t1, out=Dc)
    mx *= l1
    mz = np.cos(t1, out=c)
    mz *= -l1
    np.subtract(x, mx, out=mx)
    np.subtract(z, mz, out=mz)
    np.negative(mz, out=mz)
    return t1, np.arctan2(mx, mz, out=mx), ratio


def fore_leg_ik(d: NDArray[np.float64], fold: NDArray[np.float64]) -> LegSolution:
    """Fore leg from the scapula top to the paw.

    Parameters
    ----------
    d : array, shape (..., 3)
        Paw target minus scapula top, in the chest frame, size-1 metres.
    fold : array, shape (...)
        0 in stance, rising to 1 at mid-swing (pastern fold).
    """
    L = FORE_LENGTHS
    alpha, x, z = _plane(d)
    if np.ndim(x) == 0:  # one leg: the in-place steps below need arrays
        one = fore_leg_ik(np.asarray(d, dtype=float)[None], np.atleast_1d(fold))
        return LegSolution(
            one.alpha[0], one.theta[0], one.extension[0], {k: v[0] for k, v in one.angles.items()}
        )
    # In place, the same operations as th_s = SCAPULA_SLOPE + SCAPULA_FOLLOW * atan2(x, -z),
    # s = l_s (sin th_s, -cos th_s), th_m = PASTERN_SLOPE - PASTERN_FOLD * fold and
    # c = (x, z) - l_m (sin th_m, -cos th_m): the scapula's and the metacarpus's ends.
    th_s = np.arctan2(x, -z)
    th_s *= SCAPULA_FOLLOW
    th_s += SCAPULA_SLOPE
    sx = np.sin(th_s)
    sx *= L["scapula"]
    sz = np.cos(th_s)
    sz *= -L["scapula"]
    th_m = np.multiply(fold, PASTERN_FOLD)
    np.subtract(PASTERN_SLOPE, th_m, out=th_m)
    cx = np.sin(th_m)
    cx *= L["metacarpus"]
    np.subtract(x, cx, out=cx)
    cz = np.cos(th_m)
    cz *= L["metacarpus"]
    cz += z
    cx -= sx
    cz -= sz
    th_h, th_r, ratio = _two_link(cx, cz, L["humerus"], L["radius"], -1.0)
    theta = np.stack([th_s, th_h, th_r, th_m], axis=-1)
    angles = {
        "abduction": alpha,
        "scapula": th_s,
        "shoulder": th_h - th_s,
        "elbow": th_r - th_h,
        "carpus": th_m - th_r,
    }
    return LegSolution(alpha, theta, ratio, angles)


def hind_leg_ik(d: NDArray[np.float64]) -> LegSolution:
    """Hind leg from the hip joint to the paw.

    Parameters
    ----------
    d : array, shape (..., 3)
        Paw target minus hip joint, in the pelvis frame, size-1 metres.
    """
    L = HIND_LENGTHS
    alpha, x, z = _plane(d)
    th_f, th_t, ratio = _two_link(x, z, L["femur"] + L["metatarsus"], L["tibia"], 1.0)
    theta = np.stack([th_f, th_t, th_f], axis=-1)
    angles = {"abduction": alpha, "hip": th_f, "stifle": th_t - th_f, "hock": th_f - th_t}
    return LegSolution(alpha, theta, ratio, angles)


def limit_violations(angles: dict[str, NDArray[np.float64]]) -> dict[str, float]:
    """Largest excursion beyond each joint's hard limit, radians (0 = within)."""
    out = {}
    for name, a in angles.items():
        lo, hi = JOINT_LIMITS[name]
        out[name] = float(max(0.0, np.max(lo - a, initial=0.0), np.max(a - hi, initial=0.0)))
    return out
