"""The path as a sequence of lines and arcs, evaluated by arc length on arrays.

A :class:`Path` holds M segments as parallel arrays. Segment ``j`` starts at
arc length ``s0[j]`` with heading ``heading0[j]`` (radians, unwrapped so it is
continuous along the path) and has constant signed curvature ``curvature[j]``
(``sigma / r`` on arcs, 0 on lines). Every query takes an array of ``s`` of any
shape and answers with arrays of the same leading shape; there is no Python
loop over samples.

Closed paths repeat: ``s`` beyond the total length runs further laps, and the
heading keeps growing by the loop's total turning per lap, so it stays
continuous across laps. Open paths clamp ``s`` to ``[0, length]``.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property
from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from quadwalk.compiled import kernels
from quadwalk.errors import Ref

#: Queries of at least this many arc lengths are answered by compiled loops once the
#: walk has loaded them (:mod:`quadwalk.compiled`; the same numbers as numpy's).
_COMPILED = 4096


class PathPoints(NamedTuple):
    """Path quantities at arc lengths ``s``, shape ``(...)`` of the query.

    Attributes
    ----------
    position : array, shape (..., 2)
        Metres.
    heading : array, shape (...)
        Direction of travel, radians counter-clockwise from +x, unwrapped.
    curvature : array, shape (...)
        Signed curvature, 1/m; + turning left (ccw). At a joint between
        segments, the curvature of the segment that starts there.
    segment : array of int, shape (...)
        Index of the segment ``s`` falls on.
    """

    position: NDArray[np.float64]
    heading: NDArray[np.float64]
    curvature: NDArray[np.float64]
    segment: NDArray[np.intp]


@dataclass(frozen=True, eq=False)
class Path:
    """An arc-length parameterised, G1-continuous chain of lines and arcs.

    Parameters
    ----------
    labels : tuple of str, length M
        Paper labels: ``A1, L2, A3, ...``.
    is_arc : array of bool, shape (M,)
    start, end : array, shape (M, 2)
        Segment end points, metres.
    heading0 : array, shape (M,)
        Unwrapped heading at each segment's start, radians.
    curvature : array, shape (M,)
        Signed curvature, 1/m.
    length : array, shape (M,)
        Metres, >= 0 (zero-length segments are allowed).
    center : array, shape (M, 2)
        Arc centres; NaN on lines.
    radius : array, shape (M,)
        Arc radii; inf on lines.
    circle : array of int, shape (M,)
        Index of the circle an arc lies on; -1 on lines.
    closed : bool
    """

    labels: tuple[str, ...]
    is_arc: NDArray[np.bool_]
    start: NDArray[np.float64]
    end: NDArray[np.float64]
    heading0: NDArray[np.float64]
    curvature: NDArray[np.float64]
    length: NDArray[np.float64]
    center: NDArray[np.float64]
    radius: NDArray[np.float64]
    circle: NDArray[np.intp]
    closed: bool

    def __len__(self) -> int:
        return len(self.labels)

    def refs(self, j: int) -> tuple[Ref, Ref]:
        """Segment ``j`` as the objects an error names: the segment, and the circle it
        lies on (an arc) or the tangent it is (a line; lines are the tangents in order)."""
        seg = Ref("segment", j, self.labels[j])
        if self.is_arc[j]:
            return seg, Ref("circle", int(self.circle[j]))
        return seg, Ref("tangent", int(np.count_nonzero(~self.is_arc[:j])))

    @cached_property
    def s0(self) -> NDArray[np.float64]:
        """Arc length at each segment's start, shape (M,), metres."""
        return np.concatenate([[0.0], np.cumsum(self.length)[:-1]])

    @cached_property
    def s1(self) -> NDArray[np.float64]:
        """Arc length at each segment's end, shape (M,), metres."""
        return np.cumsum(self.length)

    @property
    def total_length(self) -> float:
        """Total arc length, metres (the sum of the segment lengths)."""
        return float(self.s1[-1])

    @property
    def heading1(self) -> NDArray[np.float64]:
        """Unwrapped heading at each segment's end, shape (M,), radians."""
        return self.heading0 + self.curvature * self.length

    @property
    def sweep(self) -> NDArray[np.float64]:
        """Signed turning of each segment, radians (+ ccw); 0 on lines."""
        return self.curvature * self.length

    @cached_property
    def turn_per_lap(self) -> float:
        """Heading gained over the whole path, radians (2 pi x winding for loops)."""
        return float(self.heading1[-1] - self.heading0[0])

    @cached_property
    def _affine(self) -> tuple[NDArray[np.float64], ...]:
        # One formula for both kinds: p = A + t B + rho (sin h, -cos h).
        # Lines: A = start, B = unit direction, rho = 0.
        # Arcs:  A = centre, B = 0, rho = 1 / curvature = sigma r.
        arc = self.is_arc
        with np.errstate(divide="ignore"):
            rho = np.where(arc, 1.0 / np.where(arc, self.curvature, 1.0), 0.0)
        u = np.stack([np.cos(self.heading0), np.sin(self.heading0)], axis=-1)
        A = np.where(arc[:, None], self.center, self.start)
        B = np.where(arc[:, None], 0.0, u)
        return (
            np.ascontiguousarray(A[:, 0]),
            np.ascontiguousarray(A[:, 1]),
            np.ascontiguousarray(B[:, 0]),
            np.ascontiguousarray(B[:, 1]),
            rho,
        )

    def locate(self, s: ArrayLike) -> tuple[NDArray[np.intp], NDArray[np.float64], NDArray]:
        """Segment index, distance into it and lap number of arc lengths ``s``.

        Parameters
        ----------
        s : array-like, shape (...)
            Arc length, metres.

        Returns
        -------
        segment : array of int, shape (...)
        t : array, shape (...)
            Metres from the segment's start, in ``[0, length[segment]]``.
        lap : array, shape (...)
            Whole laps completed (closed paths), else 0.
        """
        s = np.asarray(s, dtype=float)
        compiled = kernels() if s.size >= _COMPILED else None
        if compiled is not None:
            seg, t, lap = np.empty(s.shape, np.intp), np.empty(s.shape), np.empty(s.shape)
            flat = np.ascontiguousarray(s).reshape(-1)
            compiled.path_locate(
                flat, self.s0, self.s1, self.closed, *(a.reshape(-1) for a in (seg, t, lap))
            )
            return seg, t, lap
        L = self.total_length
        if self.closed and L > 0:
            lap = np.floor(s / L)
            s_loc = s - lap * L
        else:
            lap = np.zeros_like(s)
            s_loc = np.clip(s, 0.0, L)
        # side="right" on segment ends never lands on a zero-length segment
        # and gives the segment that *starts* at a joint.
        seg = np.searchsorted(self.s1, s_loc, side="right")
        seg = np.minimum(seg, len(self) - 1)  # no out=: a 0-d query gives a scalar
        t = s_loc - self.s0[seg]
        return seg, t, lap

    def evaluate(self, s: ArrayLike, *, extend: bool = False) -> PathPoints:
        """Position, unwrapped heading, curvature and segment at arc lengths ``s``.

        Parameters
        ----------
        s : array-like, shape (...)
            Arc length, metres.
        extend : bool
            Open paths only: continue straight along the end tangents for
            ``s < 0`` and ``s > total_length`` instead of clamping (the dog's
            shoulders and feet reach past the ends of the path).

        Returns
        -------
        PathPoints
            Arrays of shape ``(...)`` (position ``(..., 2)``).
        """
        seg, t, lap = self.locate(s)
        pts = self._at(seg, t, lap)
        if extend and not self.closed:
            s = np.asarray(s, dtype=float)
            L = self.total_length
            before = np.minimum(s, 0.0)
            after = np.maximum(s - L, 0.0)
            h0, h1 = self.heading0[0], self.heading1[-1]
            u0 = np.array([np.cos(h0), np.sin(h0)])
            u1 = np.array([np.cos(h1), np.sin(h1)])
            pos = pts.position + before[..., None] * u0 + after[..., None] * u1
            outside = (s < 0.0) | (s > L)
            k = np.where(outside, 0.0, pts.curvature)
            pts = PathPoints(pos, pts.heading, k, pts.segment)
        return pts

    def heading_at(self, s: ArrayLike) -> NDArray[np.float64]:
        """Unwrapped heading at arc lengths ``s``, radians, shape of ``s``: the
        ``heading`` of :meth:`evaluate` (with or without ``extend``), without the
        positions' trigonometry."""
        s = np.asarray(s, dtype=float)
        compiled = kernels() if s.size >= _COMPILED else None
        if compiled is None:
            seg, t, lap = self.locate(s)
            h = self.heading0[seg] + self.curvature[seg] * t
            return h + lap * self.turn_per_lap if self.closed else h
        out = np.empty(s.shape)
        compiled.path_headings(
            np.ascontiguousarray(s).reshape(-1), self.s0, self.s1, self.heading0,
            self.curvature, self.closed, self.turn_per_lap, out.reshape(-1),
        )  # fmt: skip
        return out

    def curvature_at(self, s: ArrayLike, *, extend: bool = False) -> NDArray[np.float64]:
        """Signed curvature at arc lengths ``s``, 1/m: the ``curvature`` of
        :meth:`evaluate` (0 beyond the ends of an open path with ``extend``)."""
        k = self.curvature[self.locate(s)[0]]
        if extend and not self.closed:
            s = np.asarray(s, dtype=float)
            k = np.where((s < 0.0) | (s > self.total_length), 0.0, k)
        return k

    def _at(self, seg: NDArray[np.intp], t: NDArray, lap: NDArray | float = 0.0) -> PathPoints:
        compiled = kernels() if np.size(seg) >= _COMPILED else None
        if compiled is not None:
            shape = np.shape(seg)
            xy, h, k = np.empty((*shape, 2)), np.empty(shape), np.empty(shape)
            lap = np.broadcast_to(np.asarray(lap, dtype=float), shape)
            flat = [np.ascontiguousarray(a).reshape(-1) for a in (seg, t, lap)]
            compiled.path_points(
                *flat, self._affine, self.heading0, self.curvature, self.is_arc,
                self.turn_per_lap if self.closed else 0.0,
                xy.reshape(-1, 2), h.reshape(-1), k.reshape(-1),
            )  # fmt: skip
            return PathPoints(xy, h, k, seg)
        Ax, Ay, Bx, By, rho = self._affine
        k = self.curvature[seg]
        h = self.heading0[seg] + k * t
        # Arrays, 0-d for a scalar query (not numpy scalars), so the in-place arc terms
        # below land in x, y and not in a temporary copy.
        x = np.asarray(Ax[seg] + t * Bx[seg], dtype=float)
        y = np.asarray(Ay[seg] + t * By[seg], dtype=float)
        # Trigonometry only where it is needed: on lines rho = 0 and the
        # sines would be thrown away (they are most of the cost).
        on_arc = np.flatnonzero(self.is_arc[seg])
        if on_arc.size:
            hf = h.reshape(-1)[on_arc]
            r = rho[seg.reshape(-1)[on_arc]]
            x.reshape(-1)[on_arc] += r * np.sin(hf)
            y.reshape(-1)[on_arc] -= r * np.cos(hf)
        if self.closed:
            h = h + lap * self.turn_per_lap
        return PathPoints(np.stack([x, y], axis=-1), h, k, seg)

    def nearest(self, points: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Arc length of the path point nearest to each query point.

        Parameters
        ----------
        points : array-like, shape (..., 2)
            Metres.

        Returns
        -------
        s : array, shape (...)
            In ``[0, total_length]``; the first lap for closed paths.
        distance : array, shape (...)
            Metres from each point to the path.
        """
        q = np.asarray(points, dtype=float)
        batch = q.shape[:-1]
        q = q.reshape(-1, 1, 2)  # (P, 1, 2) against M segments
        L = self.length[None, :]
        # Lines: orthogonal projection clamped to the segment.
        u = np.stack([np.cos(self.heading0), np.sin(self.heading0)], axis=-1)
        t_line = np.clip(np.einsum("pmi,mi->pm", q - self.start[None], u), 0.0, L)
        # Arcs: angle of the point about the centre, measured along the travel
        # sense from the arc's start; outside the sweep, the nearer end wins.
        sigma = np.sign(self.curvature)
        c = np.where(self.is_arc[:, None], self.center, 0.0)
        a0 = np.arctan2(self.start[:, 1] - c[:, 1], self.start[:, 0] - c[:, 0])
        aq = np.arctan2(q[..., 1] - c[:, 1], q[..., 0] - c[:, 0])
        phi = np.mod(sigma * (aq - a0), 2 * np.pi)
        sweep = np.abs(self.sweep)[None, :]
        to_start = 2 * np.pi - phi
        to_end = phi - sweep
        r = np.where(self.is_arc, self.radius, 0.0)[None, :]
        t_arc = np.where(phi <= sweep, r * phi, np.where(to_start < to_end, 0.0, L))
        t = np.where(self.is_arc[None, :], t_arc, t_line)
        t = np.clip(t, 0.0, L)
        seg = np.broadcast_to(np.arange(len(self)), t.shape)
        pts = self._at(seg, t).position
        dist = np.linalg.norm(pts - q, axis=-1)
        best = np.argmin(dist, axis=1)
        rows = np.arange(len(best))
        s = self.s0[best] + t[rows, best]
        return s.reshape(batch), dist[rows, best].reshape(batch)
