"""Torso motion laws: lean into turns, vertical bob, ballistic flight, spine flexion.

Pure array functions; the caller samples the path and hands in arrays. (Where
the spine, neck, head and tail point along the path is sampled in
:mod:`quadwalk.animate`, which has the path; the laws of their motion are here.)

Lean (paper eq. 5): a body turning with curvature kappa at speed V leans
inward by ``phi = atan(V^2 kappa / g)``. Curvature jumps at tangent points,
the lean must not: the steady-state lean is smoothed along the path with a
raised-cosine (Hann) window of width ``V tau``. The window is C1, so lean and
its rate are continuous, and it has compact support, so wherever an arc is
longer than the window the lean equals eq. 5 exactly.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray
from scipy.ndimage import gaussian_filter1d
from scipy.signal import oaconvolve

from quadwalk.constants import G

#: Time over which the lean ramps in and out at a tangent point, seconds.
LEAN_RAMP_TIME = 0.5


def steady_lean(speed: NDArray[np.float64], curvature: NDArray[np.float64]) -> NDArray:
    """Paper eq. 5, ``atan(V^2 kappa / g)``, radians, + toward the left."""
    return np.arctan(speed * speed * curvature / G)


def smooth_lean(
    speed: NDArray[np.float64], curvature: NDArray[np.float64], ds: float, width: float
) -> NDArray[np.float64]:
    """Lean along a uniform arc-length grid, ramped across curvature jumps.

    Parameters
    ----------
    speed, curvature : array, shape (G,)
        On a uniform grid of spacing ``ds`` metres, m/s and 1/m.
    width : float
        Window width, metres.

    Returns
    -------
    lean : array, shape (G,)
        Radians; equal to :func:`steady_lean` where it is constant over a
        window. Within half a window of the grid's ends the window is
        renormalised.
    """
    target = steady_lean(speed, curvature)
    half = max(1, round(0.5 * width / ds))
    k = np.hanning(2 * half + 3)[1:-1]
    k /= k.sum()
    num = oaconvolve(target, k, mode="same")
    den = oaconvolve(np.ones_like(target), k, mode="same")
    out = num / den
    # Convolution by FFT leaves ~1e-16 noise on constant stretches; snap it
    # back so that steady arcs reproduce eq. 5 to the last bit.
    flat = np.abs(out - target) < 1e-12
    out[flat] = target[flat]
    return out


def bob(phase: NDArray[np.float64], amplitude: float) -> NDArray[np.float64]:
    """Vertical body oscillation at twice the stride frequency, metres.

    Lowest at mid-stance of the legs (phase 0 and 0.5 of the cycle).
    """
    return -amplitude * np.cos(4.0 * np.pi * phase)


def ballistic_height(
    airborne: NDArray[np.bool_], fps: float, stride_frames: float
) -> NDArray[np.float64]:
    """Vertical trunk offset of a gait with flight phases, metres, shape (F,).

    While no foot is down the trunk is a projectile: its vertical acceleration
    is ``-g``. The feet then give back, spread over the stance, what the
    flight took: a constant ``+g f / (1 - f)`` with ``f`` the local share of
    flight, so velocity and height come back to where they were every stride.
    Height is the double integral of that acceleration with its slow drift
    (any mean left over a stride) removed by a high-pass over
    ``stride_frames``; a walk without flight gets zero.

    Parameters
    ----------
    airborne : array of bool, shape (F,)
        No foot on the ground.
    fps : float
        Frames per second.
    stride_frames : float
        Frames of one stride (the high-pass width).
    """
    if not airborne.any():
        return np.zeros(len(airborne))
    dt = 1.0 / fps
    sigma = max(1.0, stride_frames)
    share = np.clip(gaussian_filter1d(airborne.astype(float), sigma, mode="nearest"), 0.0, 0.9)
    a = np.where(airborne, -G, G * share / (1.0 - share))
    v = np.cumsum(a) * dt
    v -= gaussian_filter1d(v, sigma, mode="nearest")
    z = np.cumsum(v) * dt
    return z - gaussian_filter1d(z, sigma, mode="nearest")


def spine_flex(leg_phase: NDArray[np.float64], amplitude: NDArray[np.float64]) -> NDArray:
    """Spine pitch with the stride of a bounding gait, radians, + flexed (back rounded).

    Most flexed (gathered) just before the hind feet land, most extended half
    a stride later, as the fore feet reach out (Hildebrand 1959 on the
    cheetah's and the dog's gallop). ``leg_phase``: the left hind's own phase
    (cycles, touch-down at whole numbers); ``amplitude``: radians.
    """
    return amplitude * np.cos(2.0 * np.pi * (leg_phase + 0.05))


def wrap_angle(a: NDArray[np.float64]) -> NDArray[np.float64]:
    """Angles wrapped to [-pi, pi)."""
    return (a + np.pi) % (2 * np.pi) - np.pi
