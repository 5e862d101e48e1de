"""Speed profile, timeline and gait phase; contact schedule, footholds, swing.

The body travels the path with speed ``V(s)``. Time and gait phase are both
integrals over arc length, computed once on a fine grid::

    t(s)   = integral ds / V(s)
    phi(s) = integral ds / lambda(V(s))       (lambda: stride length)

so the phase is the integral of the stride frequency ``f = V / lambda`` over
time and a change of speed never makes a foot jump. Frames sample ``t`` at
``fps``; ``s`` and ``phi`` at each frame follow by interpolation.

Leg ``l`` with phase offset ``o_l`` is in stance while ``frac(phi - o_l) <
duty_factor``. Its k-th foothold is the leg's nominal footprint at the body
position of mid-stance (``phi = k + o_l + duty/2``): the point on the leg's
own offset curve of the path, ``P(s + x_l) + y_l n(s + x_l)``. On an arc of
radius R that curve is a circle about the same centre of radius ``R - sigma
y_l``, so inner legs take shorter strides than outer ones and every step's
chord is turned by half the swept angle from the heading at its start (the
paper's Angle = theta_k / 2, eq. 4). A stance foot stays exactly at its
foothold; a swing foot moves along a minimum-jerk curve between footholds
with a vertical clearance bump, so its velocity is zero at lift-off and at
touch-down and it lands exactly on the ground.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from quadwalk.compiled import kernels
from quadwalk.errors import InputError
from quadwalk.gait.patterns import Gait
from quadwalk.gait.select import GaitTrack, gait_track
from quadwalk.path.segments import Path

_GRID_STEP = 0.01  # metres between samples of t(s), phi(s) and the lean


@dataclass(frozen=True)
class SpeedProfile:
    """Body speed as a function of arc length, piecewise linear between knots.

    Parameters
    ----------
    s : tuple of float
        Knot arc lengths, metres, increasing (cumulative over laps).
    v : tuple of float
        Speeds at the knots, m/s, > 0. Constant beyond the first/last knot.
    """

    s: tuple[float, ...]
    v: tuple[float, ...]

    def __post_init__(self) -> None:
        if len(self.s) != len(self.v) or not self.s:
            raise InputError("speed profile: needs matching, non-empty s and v knots")
        if any(not np.isfinite(v) or v <= 0 for v in self.v):
            raise InputError(f"speed must be a positive number of m/s, got {list(self.v)}",
                             field="speed")  # fmt: skip
        if any(b <= a for a, b in zip(self.s, self.s[1:], strict=False)):
            raise InputError("speed profile: knot positions must increase")

    def __call__(self, s: ArrayLike) -> NDArray[np.float64]:
        return np.interp(np.asarray(s, dtype=float), self.s, self.v)


def speed_profile(
    spec: float | SpeedProfile | Sequence[tuple[float, float]] | Callable[[np.ndarray], np.ndarray],
) -> Callable[[np.ndarray], np.ndarray]:
    """A vectorised ``V(s)`` from a constant, (s, V) knots, a profile in arc length or
    in time (:class:`~quadwalk.gait.speed.TimeProfile`), or a function."""
    from quadwalk.gait.speed import TimeProfile

    if isinstance(spec, SpeedProfile):
        return spec
    if isinstance(spec, TimeProfile):
        return SpeedProfile(*spec.knots_in_arc_length())
    if callable(spec):
        fn = spec

        def broadcast(s: np.ndarray) -> np.ndarray:
            # A function may answer one number for all s: a constant speed.
            try:
                return np.broadcast_to(np.asarray(fn(s), dtype=float), np.shape(s))
            except (TypeError, ValueError) as e:
                raise InputError(f"speed function must return m/s for an array of s: {e}") from None

        return broadcast
    if isinstance(spec, bool) or spec is None or isinstance(spec, str | bytes):
        raise InputError(f"speed must be a number of m/s or (s, V) knots, got {spec!r}")
    if isinstance(spec, int | float | np.integer | np.floating):
        return SpeedProfile((0.0,), (float(spec),))
    try:
        knots = [(float(a), float(b)) for a, b in spec]
    except (TypeError, ValueError):
        raise InputError(
            f"speed profile must be (s, V) pairs of numbers (metres, m/s), got {spec!r}"
        ) from None
    return SpeedProfile(tuple(a for a, _ in knots), tuple(b for _, b in knots))


@dataclass(frozen=True, eq=False)
class Timeline:
    """Per-frame body arc length, speed and phase, plus the fine grid behind them.

    Time and phase are driven by a *virtual* arc length ``sigma`` that may run
    past the ends of an open path: there the body stands (``s`` clamped to
    ``body_range``, speed 0) while the legs finish or start their steps.

    Attributes
    ----------
    time, s, speed, phase : array, shape (F,)
        Seconds, body metres, body m/s, cycles.
    sigma : array, shape (F,)
        Virtual arc length, metres (equal to ``s`` while the body moves).
    s_grid, t_grid, phase_grid : array, shape (G,)
        The fine grid over ``sigma`` (extending past both ends) they come from.
    body_range : (float, float)
        Where the body may be; infinite for closed paths.
    track : GaitTrack
        The gait along the grid (one gait, or ``auto``'s blend of several).
    duty, gait_index : array, shape (F,), (F,)
        Per frame: the duty factor, and the index into ``track.gaits`` of the
        dominant gait (the offsets each leg keeps are the foot schedule's:
        ``FootSchedule.leg_phase``).
    hip_height : float
        The dog's hip height, metres (for Froude numbers).
    """

    fps: float
    time: NDArray[np.float64]
    s: NDArray[np.float64]
    speed: NDArray[np.float64]
    phase: NDArray[np.float64]
    s_grid: NDArray[np.float64]
    t_grid: NDArray[np.float64]
    phase_grid: NDArray[np.float64]
    sigma: NDArray[np.float64]
    body_range: tuple[float, float] = (-np.inf, np.inf)
    track: GaitTrack | None = None
    duty: NDArray[np.float64] | None = None
    gait_index: NDArray[np.intp] | None = None
    hip_height: float = 0.37

    def s_at_phase(self, phi: ArrayLike) -> NDArray[np.float64]:
        """Body arc length where the gait phase reaches ``phi``, shape of ``phi``."""
        return np.clip(np.interp(phi, self.phase_grid, self.s_grid), *self.body_range)


def make_timeline(
    distance: float,
    speed: Callable[[np.ndarray], np.ndarray],
    gait: Gait | str,
    hip_height: float,
    fps: float,
    pad: float,
    *,
    lead: float = 0.0,
    grid_step: float = _GRID_STEP,
) -> Timeline:
    """Sample a walk of ``distance`` metres at ``fps``.

    Parameters
    ----------
    distance : float
        Arc length the body covers, metres.
    speed : callable
        ``V(sigma)``, m/s, vectorised; called for ``sigma`` in
        ``[-lead, distance + lead]``.
    gait : Gait, its name, or ``"auto"``
        ``auto`` chooses the gait along the walk by speed
        (:mod:`quadwalk.gait.select`).
    hip_height : float
        Metres, for the stride length.
    pad : float
        Metres of grid beyond the walk at both ends, for footholds.
    lead : float
        Virtual metres before and after the path during which the body stands
        still while the gait phase runs (a standing start and stop); 0 for a
        walk already under way (closed paths).
    grid_step : float
        Metres between grid samples (scale it with the dog, so that dogs of
        different sizes are exact scaled copies).
    """
    if not (np.isfinite(fps) and fps > 0):
        raise InputError(f"fps must be a positive number, got {fps}", field="fps")
    first, last = -lead, distance + lead
    n = int(np.ceil((last - first + 2 * pad) / grid_step)) + 1
    s_g = np.linspace(first - pad, last + pad, n)
    V_g = np.asarray(speed(np.clip(s_g, first, last)), dtype=float)
    if V_g.shape != s_g.shape or not np.all(np.isfinite(V_g)) or np.any(V_g <= 0):
        raise InputError("speed must be a positive, finite number of m/s everywhere on the path")
    ds = np.diff(s_g)
    t_g = np.concatenate([[0.0], np.cumsum(0.5 * ds * (1 / V_g[1:] + 1 / V_g[:-1]))])
    track = gait_track(gait, s_g, V_g, hip_height)
    inv_lam = track.inv_stride
    p_g = np.concatenate([[0.0], np.cumsum(0.5 * ds * (inv_lam[1:] + inv_lam[:-1]))])
    t_g -= np.interp(first, s_g, t_g)
    p_g -= np.interp(0.0, s_g, p_g)
    duration = float(np.interp(last, s_g, t_g))
    F = max(2, int(np.floor(duration * fps + 1e-9)) + 1)
    time = np.arange(F) / fps
    sigma = np.interp(time, t_g, s_g)
    body = (0.0, distance) if lead > 0 else (-np.inf, np.inf)
    moving = (sigma > body[0]) & (sigma < body[1]) if lead > 0 else np.ones(F, bool)
    V = np.asarray(speed(np.clip(sigma, first, last)), dtype=float)
    if len(track.gaits) == 1:
        gait_index = np.zeros(F, np.intp)
    else:
        nearest = np.clip(np.searchsorted(s_g, sigma), 0, len(s_g) - 1)
        gait_index = track.dominant()[nearest]
    return Timeline(
        fps=float(fps),
        time=time,
        s=np.clip(sigma, *body),
        speed=np.where(moving, V, 0.0),
        phase=np.interp(sigma, s_g, p_g),
        s_grid=s_g,
        t_grid=t_g,
        phase_grid=p_g,
        sigma=sigma,
        body_range=body,
        track=track,
        duty=along(sigma, s_g, track.duty),
        gait_index=gait_index,
        hip_height=float(hip_height),
    )


def along(x: NDArray[np.float64], xp: NDArray[np.float64], fp: NDArray[np.float64]) -> NDArray:
    """``np.interp(x, xp, fp)``, without the search when ``fp`` is one constant (one gait)."""
    if fp[0] == fp[-1] and np.all(fp == fp[0]):
        return np.full(len(x), fp[0])
    return np.interp(x, xp, fp)


def leg_footprints(path: Path, s: ArrayLike, x: ArrayLike, y: ArrayLike) -> NDArray[np.float64]:
    """Nominal footprints on each leg's offset curve of the path.

    Parameters
    ----------
    s : array, shape (...)
        Body arc length, metres.
    x, y : array, broadcastable with ``s``
        Leg's footprint offset ahead of and left of the body centre, metres.

    Returns
    -------
    P : array, shape (..., 2)
        ``P(s + x) + y n(s + x)``, n the left normal.
    """
    pts = path.evaluate(np.asarray(s) + np.asarray(x), extend=True)
    n = np.stack([-np.sin(pts.heading), np.cos(pts.heading)], axis=-1)
    return pts.position + np.asarray(y)[..., None] * n


def min_jerk(w: NDArray[np.float64]) -> NDArray[np.float64]:
    """Minimum-jerk blend 10w^3 - 15w^4 + 6w^5: zero velocity and acceleration at ends."""
    return w * w * w * (10.0 + w * (-15.0 + 6.0 * w))


def swing_bump(w: NDArray[np.float64]) -> NDArray[np.float64]:
    """64 w^3 (1 - w)^3: 1 at mid-swing, zero value, slope and curvature at the ends."""
    return 64.0 * (w * (1.0 - w)) ** 3


@dataclass(frozen=True, eq=False)
class FootSchedule:
    """Where the feet are.

    Attributes
    ----------
    position : array, shape (F, 4, 3)
        World foot positions, metres (z = 0 in stance).
    contact : array of bool, shape (F, 4)
    swing : array, shape (F, 4)
        Swing progress in [0, 1) during swing, 0 in stance.
    footholds : list of array, shape (K_l, 2), one per leg
        Every foothold of the walk in order, metres.
    foothold_s : list of array, shape (K_l,)
        Body arc length at each foothold's mid-stance, metres.
    first_step : array of int, shape (4,)
        Step number of ``footholds[l][0]``.
    touchdown, liftoff : list of array, shape (K_l,), one per leg
        Gait phase (cycles) of each step's touch-down and lift-off.
    leg_phase : array, shape (F, 4)
        Each leg's own phase, cycles: whole numbers at touch-down, ``k + duty``
        at lift-off; ``phase - leg_phase`` is the phase offset it keeps.
    """

    position: NDArray[np.float64]
    contact: NDArray[np.bool_]
    swing: NDArray[np.float64]
    footholds: list[NDArray[np.float64]]
    foothold_s: list[NDArray[np.float64]]
    first_step: NDArray[np.intp]
    touchdown: list[NDArray[np.float64]] | None = None
    liftoff: list[NDArray[np.float64]] | None = None
    leg_phase: NDArray[np.float64] | None = None


#: Shortest swing, as a share of the gait's own (1 - duty) cycles: a leg changing its
#: phase offset in a gait transition does it in swing, by landing earlier or later,
#: never by a longer or shorter stance (which would stretch it or make it slide).
SWING_MIN = 0.6


def step_phases(
    phase_grid: NDArray[np.float64],
    offsets: NDArray[np.float64],
    duty: NDArray[np.float64],
    phase_range: tuple[float, float],
) -> tuple[NDArray[np.intp], NDArray[np.float64], NDArray[np.float64]]:
    """One leg's steps: step numbers, touch-down and lift-off phases, shapes (K,).

    Step ``k`` lands at the phase ``TD`` where ``TD - offset(TD) = k`` and
    lifts off ``duty(TD)`` cycles later, so every stance lasts exactly its
    duty factor in phase. When the offset moves (a gait change) the swing
    before a step takes up the difference, but it never shrinks below
    :data:`SWING_MIN` of its own length: a leg that would have to hurry more
    lands a little late and catches up over the next steps.

    Parameters
    ----------
    phase_grid : array, shape (G,)
        Gait phase along the timeline grid, increasing.
    offsets, duty : array, shape (G,)
        The leg's phase offset and the duty factor along the grid.
    phase_range : (float, float)
        Phases the steps must cover.
    """
    lo, hi = phase_range
    ks = np.arange(int(np.floor(lo - offsets.max())) - 1, int(np.ceil(hi - offsets.min())) + 2)
    td = ks + np.interp(ks + offsets[0], phase_grid, offsets)
    for _ in range(4):  # fixed point of TD = k + offset(TD); |d offset / d phase| < 1
        td = ks + np.interp(td, phase_grid, offsets)
    d = np.interp(td, phase_grid, duty)
    least = d + SWING_MIN * (1.0 - d)  # touch-down to the next, at the least
    before = np.concatenate([[0.0], np.cumsum(least[:-1])])
    td = np.maximum.accumulate(td - before) + before
    return ks, td, td + d


def foot_schedule(
    path: Path,
    timeline: Timeline,
    gait: Gait | None,
    footprint_x: NDArray[np.float64],
    footprint_y: NDArray[np.float64],
    clearance: float,
) -> FootSchedule:
    """Contact flags, footholds and foot trajectories for all frames and legs.

    Steps come from :func:`step_phases` on the timeline's gait track (duty
    factor and phase offsets change through a gait transition); ``gait`` is
    not used and may be None.

    Parameters
    ----------
    footprint_x, footprint_y : array, shape (4,)
        Nominal footprint of each leg relative to the body centre, metres.
    clearance : float
        Peak swing height, metres.
    """
    tl = timeline
    track = tl.track
    phi = tl.phase
    F = len(phi)
    compiled = kernels(F)  # quadwalk.kernels for long walks, else None: numpy
    span = (float(phi.min()), float(phi.max()))
    contact = np.empty((F, 4), bool)
    w = np.empty((F, 4))
    leg_phase = np.empty((F, 4))
    position = np.empty((F, 4, 3))
    footholds, foothold_s, firsts, tds, los = [], [], [], [], []
    # One gait's offsets are one row broadcast down the grid (stride 0): the same row,
    # without comparing the broadcast element by element (~0.8 ms on a long walk).
    off_g = track.offsets
    steady = np.all(track.duty == track.duty[0]) and (
        off_g.strides[0] == 0 or np.all(off_g == off_g[0])
    )
    if steady:  # one gait: every step alike, found for all legs at once by a floor
        off, d = track.offsets[0], float(track.duty[0])
        psi = phi[:, None] - off
        step = np.floor(psi).astype(np.intp)
        u = psi - step
        contact = u < d
        w = np.where(contact, 0.0, (u - d) / (1.0 - d))
        leg_phase = psi
        first = step.min(axis=0)
    for leg in range(4):
        if steady:
            ks = np.arange(first[leg], step[:, leg].max() + 2)
            td = ks + off[leg]
            lo = td + d
            i = step[:, leg] - first[leg]
            down, wl = contact[:, leg], w[:, leg]
        else:
            ks, td, lo = step_phases(tl.phase_grid, track.offsets[:, leg], track.duty, span)
            i = np.searchsorted(td, phi, side="right") - 1  # the step under way
            down = phi < lo[i]
            wl = np.where(down, 0.0, (phi - lo[i]) / (td[i + 1] - lo[i]))
            leg_phase[:, leg] = ks[i] + np.where(
                down, phi - td[i], (lo[i] - td[i]) + wl * (1.0 - (lo[i] - td[i]))
            )
        # Each foothold is the leg's nominal footprint at the body position of mid-stance.
        s_mid = tl.s_at_phase(0.5 * (td + lo))
        fh = leg_footprints(path, s_mid, footprint_x[leg], footprint_y[leg])
        # Between footholds along a minimum-jerk blend; where the body stands (a
        # standing start or stop) consecutive footholds coincide, and the foot
        # stays down instead of stepping in place.
        if compiled is not None:
            compiled.swing_feet(fh, i, down, wl, position[:, leg, :2], contact[:, leg], w[:, leg])
        else:
            a, b = fh[i], fh[i + 1]
            still = ~down & np.all(a == b, axis=-1)
            down |= still
            wl = np.where(still, 0.0, wl)
            position[:, leg, :2] = a + min_jerk(wl)[:, None] * (b - a)
            contact[:, leg], w[:, leg] = down, wl
        footholds.append(fh)
        foothold_s.append(s_mid)
        firsts.append(ks[0])
        tds.append(td)
        los.append(lo)
    # Stance feet (w = 0) stay on the ground; numpy's SIMD power takes a slow path
    # for zeros, which most feet are, so the bump is taken of a stand-in there.
    lifted = w > 0
    position[:, :, 2] = np.where(lifted, clearance * swing_bump(np.where(lifted, w, 0.5)), 0.0)
    # Stance feet sit exactly on their foothold (blend = 0 gives a + 0 * (b - a),
    # which is a to the last bit).
    return FootSchedule(
        position, contact, w, footholds, foothold_s, np.asarray(firsts, np.intp), tds, los,
        leg_phase,
    )  # fmt: skip
