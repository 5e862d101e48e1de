"""The path graph: numbered directed circles and the tangents between them.

A :class:`PathGraph` is the user's design (paper §3): circles C1..Cn on the
ground plane, each with a travel sense, joined in order by common tangents.
The tangent kind between neighbours follows from their senses: equal senses
are joined by the *external* tangent, opposite senses by the *internal* one.
:func:`build_path` turns a graph into a :class:`~quadwalk.path.segments.Path`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from quadwalk.errors import InputError, circle_ref, tangent_ref
from quadwalk.path.geometry import directed_tangents
from quadwalk.path.segments import Path

CW = -1
CCW = 1
SENSE_NAMES = {CW: "cw", CCW: "ccw"}
TANGENT_KINDS = ("external", "internal")

# Arcs this close to a full turn are entry and exit points that coincide up
# to rounding: a zero-length arc, not a full loop (sweeps live in [0, 2 pi)).
# The test is on the missing *length*: when two circles' centres nearly
# coincide their tangent's direction, and so the tangent points' angles, are
# only known to (coordinate rounding) / (centre distance), far above any fixed
# angle tolerance, while the points themselves are known to ~1e-15 m.
_FULL_TURN_ATOL = 1e-9  # radians, for large circles
_FULL_TURN_LTOL = 1e-9  # metres per metre of coordinate magnitude

#: Bounds on coordinates and radii, metres. Far beyond any walk, and far
#: inside the range where the tangent formula's squares overflow or 1/r does.
MAX_EXTENT = 1e9
MIN_RADIUS = 1e-9


@dataclass(frozen=True)
class Circle:
    """A directed circle of the path graph.

    Parameters
    ----------
    center : tuple of float, shape (2,)
        Centre on the ground plane, metres.
    radius : float
        Radius, metres, > 0.
    sense : int
        +1 counter-clockwise (left turn), -1 clockwise (right turn).
    """

    center: tuple[float, float]
    radius: float
    sense: int = CW


@dataclass(frozen=True)
class PathGraph:
    """Circles C1..Cn joined in order by common tangents (closed: Cn -> C1 too).

    Parameters
    ----------
    circles : tuple of Circle
        At least two; their senses fix the tangent kinds.
    closed : bool
        Whether the tangent Cn -> C1 closes the loop.
    start_angle, end_angle : float or None
        Open graphs only: where the walk starts on C1 and ends on Cn, radians
        counter-clockwise from +x. ``None`` starts at the tangent point leaving
        C1 and ends at the tangent point entering Cn (no A1 and no A(2n-1)).
    """

    circles: tuple[Circle, ...]
    closed: bool = False
    start_angle: float | None = None
    end_angle: float | None = None

    def __post_init__(self) -> None:
        if len(self.circles) < 2:
            raise InputError(f"a path graph needs at least two circles, got {len(self.circles)}")
        for i, c in enumerate(self.circles, 1):
            ref = (circle_ref(i - 1),)
            if len(c.center) != 2 or not all(math.isfinite(v) for v in c.center):
                raise InputError(f"C{i}: center must be two finite numbers, got {list(c.center)}",
                                 field=("circles", i - 1, "center"), objects=ref)  # fmt: skip
            if not math.isfinite(c.radius):
                raise InputError(f"C{i}: radius must be a finite number, got {c.radius}",
                                 field=("circles", i - 1, "radius"), objects=ref)  # fmt: skip
            if c.radius <= 0:
                raise InputError(f"C{i}: radius must be > 0, got {c.radius:g}",
                                 field=("circles", i - 1, "radius"), objects=ref)  # fmt: skip
            if not MIN_RADIUS <= c.radius <= MAX_EXTENT:
                raise InputError(
                    f"C{i}: radius must be between {MIN_RADIUS:g} and {MAX_EXTENT:g} m, "
                    f"got {c.radius:g}", field=("circles", i - 1, "radius"), objects=ref,
                )  # fmt: skip
            if max(abs(v) for v in c.center) > MAX_EXTENT:
                raise InputError(
                    f"C{i}: center must lie within {MAX_EXTENT:g} m of the origin in x and y, "
                    f"got {list(c.center)}", field=("circles", i - 1, "center"), objects=ref,
                )  # fmt: skip
            if c.sense not in (CW, CCW):
                raise InputError(f"C{i}: sense must be +1 (ccw) or -1 (cw), got {c.sense}",
                                 field=("circles", i - 1, "sense"), objects=ref)  # fmt: skip
        if self.closed and (self.start_angle is not None or self.end_angle is not None):
            which = "start_angle" if self.start_angle is not None else "end_angle"
            raise InputError("start_angle/end_angle apply to open graphs only", field=which)
        for name in ("start_angle", "end_angle"):
            v = getattr(self, name)
            if v is not None and not math.isfinite(v):
                raise InputError(f"{name} must be a finite number, got {v}", field=name)

    @classmethod
    def from_tangents(
        cls,
        centers: Sequence[Sequence[float]],
        radii: Sequence[float],
        tangents: Sequence[str],
        *,
        closed: bool = False,
        first_sense: int = CW,
        start_angle: float | None = None,
        end_angle: float | None = None,
    ) -> PathGraph:
        """Build a graph from tangent kinds; senses follow from ``first_sense``.

        Parameters
        ----------
        centers : array-like, shape (n, 2)
            Metres.
        radii : array-like, shape (n,)
            Metres.
        tangents : sequence of {"external", "internal"}
            n entries when closed (the last joins Cn -> C1), n - 1 when open.
        first_sense : {-1, +1}
            Sense of C1; clockwise by default, as the paper numbers circles.
        """
        n = len(centers)
        if n < 2:
            raise InputError(f"a path graph needs at least two circles, got {n}")
        if len(radii) != n:
            raise InputError(f"got {n} centres but {len(radii)} radii")
        senses = senses_from_tangents(first_sense, tangents, n, closed)
        circles = tuple(
            Circle((float(c[0]), float(c[1])), float(r), s)
            for c, r, s in zip(centers, radii, senses, strict=True)
        )
        return cls(circles, closed, start_angle, end_angle)

    @property
    def tangents(self) -> tuple[str, ...]:
        """Tangent kinds between neighbours, "external" or "internal"."""
        n = len(self.circles)
        pairs = range(n if self.closed else n - 1)
        return tuple(
            "external" if self.circles[i].sense == self.circles[(i + 1) % n].sense else "internal"
            for i in pairs
        )

    @property
    def centers(self) -> np.ndarray:
        """Circle centres, array, shape (n, 2), metres."""
        return np.array([c.center for c in self.circles], float)

    @property
    def radii(self) -> np.ndarray:
        """Circle radii, array, shape (n,), metres."""
        return np.array([c.radius for c in self.circles], float)

    @property
    def senses(self) -> np.ndarray:
        """Circle senses, array of int, shape (n,), +1 ccw / -1 cw."""
        return np.array([c.sense for c in self.circles], int)


def senses_from_tangents(
    first_sense: int, tangents: Sequence[str], n: int, closed: bool
) -> list[int]:
    """Propagate C1's sense along the tangent kinds (internal flips, external keeps)."""
    expected = n if closed else n - 1
    if len(tangents) != expected:
        kind = "a closed" if closed else "an open"
        raise InputError(
            f"tangents: {kind} graph of {n} circles needs {expected} entries, got {len(tangents)}",
            field="tangents",
        )
    for i, t in enumerate(tangents):
        if t not in TANGENT_KINDS:
            raise InputError(f"tangents[{i}]: must be 'external' or 'internal', got {t!r}",
                             field=("tangents", i), objects=(tangent_ref(i),))  # fmt: skip
    if first_sense not in (CW, CCW):
        raise InputError(f"first_sense must be 'cw' or 'ccw', got {first_sense!r}",
                         field="first_sense")  # fmt: skip
    senses = [first_sense]
    for t in tangents[: n - 1]:
        senses.append(senses[-1] * (-1 if t == "internal" else 1))
    if closed:
        n_internal = sum(t == "internal" for t in tangents)
        if n_internal % 2:
            raise InputError(
                f"tangents: a closed graph needs an even number of internal tangents, got "
                f"{n_internal}: an odd number flips the sense on the way round, so the loop "
                "cannot close; switch one tangent", field="tangents",
            )  # fmt: skip
    return senses


def _missing_tangent_message(graph: PathGraph, i: int, j: int) -> str:
    a, b = graph.circles[i], graph.circles[j]
    na, nb = f"C{i + 1}", f"C{j + 1}"
    D = math.dist(a.center, b.center)
    if D == 0 and a.radius == b.radius:
        return f"{na} and {nb} coincide: no tangent between them"
    if a.sense != b.sense:
        return (
            f"{na} and {nb} overlap: no internal tangent between them "
            f"(centres {D:g} m apart, radii sum to {a.radius + b.radius:g} m)"
        )
    inner, outer = (na, nb) if a.radius < b.radius else (nb, na)
    return f"{inner} lies inside {outer}: no external tangent between them"


def build_path(graph: PathGraph) -> Path:
    """Turn a path graph into its arc-length parameterised path.

    Segments alternate arcs and lines and are labelled as in the paper: the arc
    on C_i is ``A(2i-1)``, the tangent leaving C_i is ``L(2i)``.

    Raises
    ------
    InputError
        When a chosen tangent does not exist, naming both circles and why.
    """
    n = len(graph.circles)
    C, R, S = graph.centers, graph.radii, graph.senses.astype(float)
    m = n if graph.closed else n - 1
    ia = np.arange(m)
    ib = (ia + 1) % n
    p_a, p_b, u, ok = directed_tangents(C[ia], R[ia], S[ia], C[ib], R[ib], S[ib])
    if not ok.all():
        i = int(np.flatnonzero(~ok)[0])
        a, b = int(ia[i]), int(ib[i])
        raise InputError(_missing_tangent_message(graph, a, b),
                         objects=(circle_ref(a), circle_ref(b), tangent_ref(i)))  # fmt: skip

    # Entry and exit angles of every circle that carries an arc.
    def angle_of(p: np.ndarray, i: int) -> float:
        return math.atan2(p[1] - C[i, 1], p[0] - C[i, 0])

    arcs: dict[int, tuple[float, float]] = {}
    for i in range(n):
        if graph.closed:
            entry, exit_ = angle_of(p_b[(i - 1) % n], i), angle_of(p_a[i], i)
        elif i == 0:
            if graph.start_angle is None:
                continue
            entry, exit_ = graph.start_angle, angle_of(p_a[0], 0)
        elif i == n - 1:
            if graph.end_angle is None:
                continue
            entry, exit_ = angle_of(p_b[n - 2], i), graph.end_angle
        else:
            entry, exit_ = angle_of(p_b[i - 1], i), angle_of(p_a[i], i)
        arcs[i] = (entry, exit_)

    labels: list[str] = []
    is_arc: list[bool] = []
    start: list[np.ndarray] = []
    end: list[np.ndarray] = []
    direction0: list[float] = []  # wrapped heading at segment start
    curvature: list[float] = []
    length: list[float] = []
    center: list[np.ndarray] = []
    radius: list[float] = []
    circle: list[int] = []
    for i in range(n):
        if i in arcs:
            entry, exit_ = arcs[i]
            sweep = (S[i] * (exit_ - entry)) % (2 * math.pi)
            missing = 2 * math.pi - sweep
            scale = max(1.0, abs(C[i, 0]), abs(C[i, 1]), R[i])
            if missing < _FULL_TURN_ATOL or R[i] * missing < _FULL_TURN_LTOL * scale:
                sweep = 0.0
            c = C[i]
            p0 = c + R[i] * np.array([math.cos(entry), math.sin(entry)])
            end_angle = entry + S[i] * sweep
            p1 = (
                p_a[i] if i < m else c + R[i] * np.array([math.cos(end_angle), math.sin(end_angle)])
            )
            labels.append(f"A{2 * i + 1}")
            is_arc.append(True)
            start.append(p0)
            end.append(p1)
            direction0.append(entry + S[i] * math.pi / 2)
            curvature.append(S[i] / R[i])
            length.append(R[i] * sweep)
            center.append(c)
            radius.append(R[i])
            circle.append(i)
        if i < m:
            labels.append(f"L{2 * i + 2}")
            is_arc.append(False)
            start.append(p_a[i])
            end.append(p_b[i])
            direction0.append(math.atan2(u[i, 1], u[i, 0]))
            curvature.append(0.0)
            length.append(float(np.dot(p_b[i] - p_a[i], u[i])) if ok[i] else 0.0)
            center.append(np.array([np.nan, np.nan]))
            radius.append(math.inf)
            circle.append(-1)

    # Unwrap headings so they are continuous from segment to segment.
    heading0 = np.empty(len(labels))
    prev_end = None
    for j, h in enumerate(direction0):
        if prev_end is not None:
            h += 2 * math.pi * round((prev_end - h) / (2 * math.pi))
        heading0[j] = h
        prev_end = h + curvature[j] * length[j]

    return Path(
        labels=tuple(labels),
        is_arc=np.array(is_arc),
        start=np.array(start),
        end=np.array(end),
        heading0=heading0,
        curvature=np.array(curvature),
        length=np.maximum(np.array(length), 0.0),
        center=np.array(center),
        radius=np.array(radius),
        circle=np.array(circle),
        closed=graph.closed,
    )


def candidate_tangents(graph: PathGraph) -> np.ndarray:
    """All four common tangents of every neighbouring pair, shape (K, 2, 2).

    Each row is a segment ``[[x0, y0], [x1, y1]]``; pairs where a tangent does
    not exist contribute nothing.
    """
    n = len(graph.circles)
    m = n if graph.closed else n - 1
    ia = np.arange(m)
    ib = (ia + 1) % n
    C, R = graph.centers, graph.radii
    segs = []
    for sa, sb in ((1, 1), (-1, -1), (1, -1), (-1, 1)):
        p_a, p_b, _, ok = directed_tangents(
            C[ia], R[ia], np.full(m, sa), C[ib], R[ib], np.full(m, sb)
        )
        segs.append(np.stack([p_a[ok], p_b[ok]], axis=1))
    return np.concatenate(segs, axis=0)
