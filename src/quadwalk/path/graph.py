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
from dataclasses import dataclass, replace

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


def _arc_angles(
    graph: PathGraph, p_a: np.ndarray, p_b: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Entry and exit angles (radians, ccw from +x) on every circle, shape (n,),
    and which circles carry an arc: all of a closed graph's; on an open one C1
    and Cn only with their ``start_angle`` / ``end_angle``."""
    n = len(graph.circles)
    C = graph.centers
    into = np.roll(p_b, 1, axis=0) if graph.closed else np.vstack([C[:1], p_b])
    out_of = p_a if graph.closed else np.vstack([p_a, C[-1:]])
    entry = np.arctan2(into[:, 1] - C[:, 1], into[:, 0] - C[:, 0])
    exit_ = np.arctan2(out_of[:, 1] - C[:, 1], out_of[:, 0] - C[:, 0])
    has_arc = np.ones(n, bool)
    if not graph.closed:
        has_arc[0] = graph.start_angle is not None
        has_arc[-1] = graph.end_angle is not None
        entry[0] = graph.start_angle if has_arc[0] else entry[0]
        exit_[-1] = graph.end_angle if has_arc[-1] else exit_[-1]
    return entry, exit_, has_arc


def _sweeps(
    entry: np.ndarray, exit_: np.ndarray, S: np.ndarray, C: np.ndarray, R: np.ndarray
) -> np.ndarray:
    """Radians swept from ``entry`` to ``exit_`` in sense ``S``, in [0, 2 pi); a
    sweep a rounding short of a full turn is 0 (see ``_FULL_TURN_ATOL``)."""
    sweep = (S * (exit_ - entry)) % (2 * math.pi)
    missing = 2 * math.pi - sweep
    scale = np.maximum.reduce([np.ones_like(R), np.abs(C[:, 0]), np.abs(C[:, 1]), R])
    full_turn = (missing < _FULL_TURN_ATOL) | (R * missing < _FULL_TURN_LTOL * scale)
    return np.where(full_turn, 0.0, sweep)


def _unwrapped(direction0: np.ndarray, turn: np.ndarray) -> np.ndarray:
    """Start headings made continuous: each segment's start heading moved by whole
    turns to within half a turn of where the previous one ended (its start plus
    ``turn``, its curvature times length)."""
    step = np.round((direction0[:-1] + turn[:-1] - direction0[1:]) / (2 * math.pi))
    return direction0 + 2 * math.pi * np.concatenate([[0.0], np.cumsum(step)])


def build_path(graph: PathGraph) -> Path:
    """Turn a path graph into its arc-length parameterised path.

    Segments alternate arcs and lines and are labelled as in the paper: the arc
    on C_i is ``A(2i-1)``, the tangent leaving it ``L(2i)``.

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

    entry, exit_, has_arc = _arc_angles(graph, p_a, p_b)
    a = np.flatnonzero(has_arc)  # the circles with an arc, in order
    sweep = _sweeps(entry[a], exit_[a], S[a], C[a], R[a])
    stop = entry[a] + S[a] * sweep
    on_circle = C[a] + R[a, None] * np.stack([np.cos(stop), np.sin(stop)], axis=-1)
    arc_end = np.where((a < m)[:, None], p_a[np.minimum(a, m - 1)], on_circle)
    arc_start = C[a] + R[a, None] * np.stack([np.cos(entry[a]), np.sin(entry[a])], axis=-1)
    line_length = np.einsum("ij,ij->i", p_b - p_a, u)

    # Arcs and lines in travel order: A(2i+1) on C_i, then L(2i+2) leaving it.
    order = np.argsort(np.concatenate([2 * a, 2 * ia + 1]), kind="stable")
    arc_is = np.concatenate([np.ones(len(a), bool), np.zeros(m, bool)])[order]
    labels = [f"A{2 * i + 1}" for i in a] + [f"L{2 * i + 2}" for i in ia]
    curvature = np.concatenate([S[a] / R[a], np.zeros(m)])[order]
    length = np.concatenate([R[a] * sweep, line_length])[order]
    direction0 = np.concatenate([entry[a] + S[a] * math.pi / 2, np.arctan2(u[:, 1], u[:, 0])])
    return Path(
        labels=tuple(labels[k] for k in order),
        is_arc=arc_is,
        start=np.concatenate([arc_start, p_a])[order],
        end=np.concatenate([arc_end, p_b])[order],
        heading0=_unwrapped(direction0[order], curvature * length),
        curvature=curvature,
        length=np.maximum(length, 0.0),
        center=np.concatenate([C[a], np.full((m, 2), np.nan)])[order],
        radius=np.concatenate([R[a], np.full(m, math.inf)])[order],
        circle=np.concatenate([a, np.full(m, -1)])[order],
        closed=graph.closed,
    )


def half_turn_arcs(path: Path) -> list[tuple[str, float]]:
    """``(label, |sweep|)`` (radians) of every arc sweeping more than a half-turn."""
    big = np.flatnonzero(path.is_arc & (np.abs(path.sweep) > math.pi))
    return [(path.labels[j], float(abs(path.sweep[j]))) for j in big]


def sense_warnings(graph: PathGraph, path: Path | None = None) -> list[str]:
    """Warnings on the senses of ``graph`` (built as ``path``): a warning is not
    an error, the graph is valid. Empty, or one line when arcs sweep more than a
    half-turn and flipping every sense (``first_sense`` the other way, same
    tangent kinds) gives fewer such arcs; typically circles listed
    counter-clockwise round the course with the default clockwise first sense,
    which makes the path loop round each circle and cross itself.
    """
    path = build_path(graph) if path is None else path
    big = half_turn_arcs(path)
    if not big:
        return []
    flipped = replace(graph, circles=tuple(replace(c, sense=-c.sense) for c in graph.circles))
    try:
        other = half_turn_arcs(build_path(flipped))
    except InputError:  # no such tangent the other way round
        return []
    if len(other) >= len(big):
        return []
    arcs = ", ".join(f"{label} {math.degrees(w):.0f}°" for label, w in big)
    sense = SENSE_NAMES[-graph.circles[0].sense]
    fix = "would avoid them" if not other else f"would leave {len(other)}"
    return [
        f"{arcs} sweep{'s' if len(big) == 1 else ''} more than a half-turn (the path loops "
        f"round the circle{'s' if len(big) > 1 else ''}): first_sense {sense!r} (C1 "
        f"{'counter-clockwise' if sense == 'ccw' else 'clockwise'}, every sense flipped) {fix}"
    ]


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
