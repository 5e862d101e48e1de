"""Common tangents between directed circles, on whole arrays.

A directed circle has centre ``c`` (metres), radius ``r > 0`` and travel sense
``sigma`` (+1 counter-clockwise, -1 clockwise). The directed tangent from
circle a to circle b is the line a point travelling along a in its sense can
leave by and join b in b's sense (the paper's common internal and external
tangents; §1 of the project's design notes, ``shared/DESIGN.md``, outside this
repository). With ``d = c_b - c_a``, ``D = |d|``, ``k = sigma_b r_b - sigma_a r_a``
and ``perp(x, y) = (-y, x)``::

    lambda = sqrt(D^2 - k^2)
    u      = (lambda d - k perp(d)) / D^2
    p_a    = c_a - sigma_a r_a perp(u)
    p_b    = c_b - sigma_b r_b perp(u)

Equal senses give the external tangent, opposite senses the internal one.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

#: Relative tolerance under which ``D^2 - k^2 < 0`` is treated as touching
#: circles (a zero-length tangent) instead of a missing one.
TOUCH_RTOL = 1e-9


def perp(v: NDArray[np.float64]) -> NDArray[np.float64]:
    """Rotate 2D vectors by +90 degrees.

    Parameters
    ----------
    v : array, shape (..., 2)

    Returns
    -------
    w : array, shape (..., 2)
        ``(-v_y, v_x)``.
    """
    return np.stack([-v[..., 1], v[..., 0]], axis=-1)


def directed_tangents(
    c_a: ArrayLike, r_a: ArrayLike, s_a: ArrayLike, c_b: ArrayLike, r_b: ArrayLike, s_b: ArrayLike
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64], NDArray[np.bool_]]:
    """Directed common tangents from circles a to circles b.

    Parameters
    ----------
    c_a, c_b : array, shape (..., 2)
        Centres, metres.
    r_a, r_b : array, shape (...)
        Radii, metres.
    s_a, s_b : array, shape (...)
        Senses, +1 (ccw) or -1 (cw).

    Returns
    -------
    p_a : array, shape (..., 2)
        Tangent point on circle a (where the line leaves a).
    p_b : array, shape (..., 2)
        Tangent point on circle b (where the line joins b).
    u : array, shape (..., 2)
        Unit direction of travel along the line.
    ok : array of bool, shape (...)
        Where the tangent exists. Touching circles (``D = |k|`` within
        :data:`TOUCH_RTOL`) give a zero-length tangent and count as existing.
        Elsewhere the other outputs are NaN.
    """
    c_a = np.asarray(c_a, float)
    c_b = np.asarray(c_b, float)
    r_a = np.asarray(r_a, float)
    r_b = np.asarray(r_b, float)
    s_a = np.asarray(s_a, float)
    s_b = np.asarray(s_b, float)
    d = c_b - c_a
    D2 = np.einsum("...i,...i->...", d, d)
    k = s_b * r_b - s_a * r_a
    slack = D2 - k * k
    scale = np.maximum(D2, (r_a + r_b) ** 2)
    ok = (slack >= -TOUCH_RTOL * scale) & (D2 > 0)
    with np.errstate(invalid="ignore", divide="ignore"):
        lam = np.sqrt(np.where(ok, np.maximum(slack, 0.0), np.nan))
        u = (lam[..., None] * d - k[..., None] * perp(d)) / D2[..., None]
        # Renormalise: near-touching circles lose a few ulps in D^2 - k^2.
        u = u / np.linalg.norm(u, axis=-1, keepdims=True)
    pu = perp(u)
    p_a = c_a - (s_a * r_a)[..., None] * pu
    p_b = c_b - (s_b * r_b)[..., None] * pu
    return p_a, p_b, u, ok
