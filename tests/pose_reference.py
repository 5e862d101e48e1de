"""The foot schedule as it was before the compiled kernels, kept as the reference.

Plain numpy over all frames (``tests/test_walk_kernels.py`` tests
:func:`quadwalk.gait.schedule.foot_schedule` with the kernels of
:mod:`quadwalk.kernels` against it). The numpy pose it was kept with is
still in the package: :func:`quadwalk.animate.posing.pose_numpy`.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from quadwalk.gait.patterns import Gait
from quadwalk.gait.schedule import (
    FootSchedule,
    Timeline,
    leg_footprints,
    min_jerk,
    step_phases,
    swing_bump,
)
from quadwalk.path.segments import Path


def reference_foot_schedule(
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
    span = (float(phi.min()), float(phi.max()))
    contact = np.empty((F, 4), bool)
    w = np.empty((F, 4))
    leg_phase = np.empty((F, 4))
    position = np.empty((F, 4, 3))
    footholds, foothold_s, firsts, tds, los = [], [], [], [], []
    steady = np.all(track.duty == track.duty[0]) and np.all(track.offsets == track.offsets[0])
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
        a, b = fh[i], fh[i + 1]
        # Where the body stands (a standing start or stop) consecutive
        # footholds coincide: the foot stays down instead of stepping in place.
        still = ~down & np.all(a == b, axis=-1)
        down |= still
        wl = np.where(still, 0.0, wl)
        blend = min_jerk(wl)[:, None]
        position[:, leg, :2] = a + blend * (b - a)
        position[:, leg, 2] = clearance * swing_bump(wl)
        contact[:, leg], w[:, leg] = down, wl
        footholds.append(fh)
        foothold_s.append(s_mid)
        firsts.append(ks[0])
        tds.append(td)
        los.append(lo)
    # Stance feet sit exactly on their foothold (blend = 0 gives a + 0 * (b - a),
    # which is a to the last bit).
    return FootSchedule(
        position, contact, w, footholds, foothold_s, np.asarray(firsts, np.intp), tds, los,
        leg_phase,
    )  # fmt: skip
