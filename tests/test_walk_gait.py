"""Issue 3, feet: zero slide, gait timing measured from the contacts, per-leg
footholds on arcs (each leg's own circle, eq. 4), straight steps, swing.

Expected values come from the gait definitions, the Alexander-Jayes stride
length and circle geometry; the generator's helpers are not used for them.
"""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

from quadwalk.animate import walk
from quadwalk.metrics import check
from quadwalk.path import CCW, CW
from walk_tools import example, line_graph, stadium, stride, wrap

DUTY = {"walk": 0.70, "trot": 0.45, "pace": 0.50}
LEGS = ("LF", "RF", "LH", "RH")
# Touch-down phase of each leg relative to LH, cycles (the gait definitions):
# walk: lateral sequence LH -> LF -> RH -> RF a quarter cycle apart;
# trot: diagonal pairs (LF+RH, RF+LH) half a cycle apart; pace: lateral pairs.
REL_OFFSET = {
    "walk": {"LH": 0.0, "LF": 0.25, "RH": 0.5, "RF": 0.75},
    "trot": {"LH": 0.0, "RF": 0.0, "LF": 0.5, "RH": 0.5},
    "pace": {"LH": 0.0, "LF": 0.0, "RH": 0.5, "RF": 0.5},
}
SPEED = {"walk": 1.0, "trot": 1.8, "pace": 1.5}


def runs(c: np.ndarray) -> list[tuple[int, int]]:
    """(first, end) frame ranges where the boolean array is True."""
    x = np.concatenate([[0], c.astype(int), [0]])
    d = np.diff(x)
    return list(zip(np.flatnonzero(d == 1), np.flatnonzero(d == -1), strict=True))


def touchdowns(contact: np.ndarray, leg: int, first: bool = False) -> np.ndarray:
    """Frames where the leg's stance begins (frame 0 only if ``first``)."""
    c = contact[:, leg]
    f = np.flatnonzero(c & ~np.concatenate([[False], c[:-1]]))
    return f if first else f[f > 0]


# --------------------------------------------------------------------------
# Zero slide, stance on the ground


@pytest.mark.parametrize(
    ("graph", "gait"),
    [
        ("fig2", "walk"),
        ("fig2", "trot"),
        ("open", "pace"),
        ("figure8", "walk"),
        ("stadium_ccw", "trot"),
        ("stadium_cw", "walk"),
    ],
)
def test_zero_slide_and_stance_on_the_ground(graph: str, gait: str) -> None:
    g = {
        "stadium_ccw": lambda: stadium(1.5, 3.0, CCW),
        "stadium_cw": lambda: stadium(1.5, 3.0, CW),
    }.get(graph, lambda: example(graph))()
    anim = walk(g, speed=SPEED[gait], gait=gait, fps=30.0)
    F = anim.foot_position
    n_intervals = 0
    for leg in range(4):
        for a, b in runs(anim.contact[:, leg]):
            d = np.linalg.norm(F[a:b, leg, :2] - F[a, leg, :2], axis=1)
            assert d.max() <= 1e-6
            assert d.max() == 0.0  # really zero: the foothold is stored once
            assert np.abs(F[a:b, leg, 2]).max() <= 1e-12
            n_intervals += 1
        # Swing feet are off the ground (the first swing frame may fall exactly
        # on lift-off, still on the foothold).
        for a, b in runs(~anim.contact[:, leg]):
            assert (F[a + 1 : b, leg, 2] > 0).all() and F[a, leg, 2] >= 0
            if F[a, leg, 2] == 0 and a > 0:
                assert np.array_equal(F[a, leg], F[a - 1, leg])
    assert n_intervals > 40


# --------------------------------------------------------------------------
# Gait timing from the contact flags alone


@pytest.mark.parametrize("gait", ["walk", "trot", "pace"])
def test_duty_factor_and_phase_offsets_measured(gait: str) -> None:
    fps, V = 120.0, SPEED[gait]
    anim = walk(line_graph(8.0), speed=V, gait=gait, fps=fps, start_stop=False)
    T = float(stride(V, gait)) / V
    beta = DUTY[gait]
    tol = 1.5 / fps  # events are known to a frame
    t_td = {}
    for leg, name in enumerate(LEGS):
        iv = [(a, b) for a, b in runs(anim.contact[:, leg]) if a > 0 and b < anim.n_frames]
        assert len(iv) >= 5
        stance = np.array([(b - a) / fps for a, b in iv])
        assert np.abs(stance - beta * T).max() <= tol
        swings = [(a, b) for a, b in runs(~anim.contact[:, leg]) if a > 0 and b < anim.n_frames]
        swing = np.array([(b - a) / fps for a, b in swings])
        assert np.abs(swing - (1 - beta) * T).max() <= tol
        t_td[name] = touchdowns(anim.contact, leg) / fps
        assert np.abs(np.diff(t_td[name]) - T).max() <= tol
    ref = t_td["LH"][1]
    for name in LEGS:
        ph = (t_td[name] - ref) / T
        err = wrap(2 * np.pi * (ph - REL_OFFSET[gait][name])) / (2 * np.pi)
        assert np.abs(err).max() <= tol / T
    # The metric agrees with the definitions.
    rep = check(anim)
    assert rep["duty factor error"].ok and rep["phase offset error"].ok


def test_walk_touchdown_order_is_lateral_sequence() -> None:
    anim = walk(example("fig2"), speed=1.0, fps=30.0)
    events = []
    for leg, name in enumerate(LEGS):
        events += [(int(f), name) for f in touchdowns(anim.contact, leg)]
    events.sort()
    seq = [n for _, n in events]
    assert len(seq) > 100
    nxt = {"LH": "LF", "LF": "RH", "RH": "RF", "RF": "LH"}
    assert all(nxt[a] == b for a, b in itertools.pairwise(seq))
    # No two touch-downs on the same frame in the walk.
    frames = [f for f, _ in events]
    assert len(set(frames)) == len(frames)


@pytest.mark.parametrize("name", ["fig2", "figure8", "open"])
def test_walk_always_has_at_least_two_feet_down(name: str) -> None:
    anim = walk(example(name), speed=1.0, fps=30.0, start_stop=False)
    n = anim.contact.sum(axis=1)
    # beta = 0.70 with four legs a quarter apart: 2 or 3 feet, never fewer.
    assert n.min() == 2
    assert set(np.unique(n)) <= {2, 3}
    assert n.mean() == pytest.approx(4 * 0.70, abs=0.05)


def test_trot_and_pace_pairs_move_together() -> None:
    for gait, pairs in (("trot", [(0, 3), (1, 2)]), ("pace", [(0, 2), (1, 3)])):
        anim = walk(line_graph(5.0), speed=SPEED[gait], gait=gait, fps=60.0)
        for a, b in pairs:
            assert np.array_equal(anim.contact[:, a], anim.contact[:, b])
        assert not np.array_equal(anim.contact[:, pairs[0][0]], anim.contact[:, pairs[1][0]])


@pytest.mark.parametrize("gait", ["walk", "trot"])
def test_stride_frequency_rises_with_speed(gait: str) -> None:
    fps = 120.0
    speeds = (0.5, 0.8, 1.1) if gait == "walk" else (1.2, 1.6, 2.0)
    freq = []
    for V in speeds:
        anim = walk(line_graph(6.0), speed=V, gait=gait, fps=fps, start_stop=False)
        td = touchdowns(anim.contact, 2)
        f = 1.0 / (np.diff(td).mean() / fps)
        # Alexander & Jayes: f = V / lambda(V), rising as V^0.4.
        assert f == pytest.approx(V / float(stride(V, gait)), rel=0.01)
        freq.append(f)
    assert freq[0] < freq[1] < freq[2]


# --------------------------------------------------------------------------
# Footholds on arcs: each leg its own circle, eq. 4


def footholds(anim, leg: int) -> np.ndarray:
    return anim.foot_position[touchdowns(anim.contact, leg, first=True), leg, :2]


@pytest.mark.parametrize(("R", "sense"), [(3.0, CCW), (3.0, CW), (1.5, CCW), (1.5, CW)])
def test_each_leg_walks_its_own_circle_and_eq4_holds(R: float, sense: int) -> None:
    D, V = 6.0, 1.0
    anim = walk(stadium(R, D, sense), speed=V, fps=30.0)
    lam = float(stride(V))
    dtheta = lam / R  # the body sweeps V T / R per cycle (eq. 1)
    y_leg = {}
    for leg, name in enumerate(LEGS):
        fh = footholds(anim, leg)
        # On L2 (y = -sigma R, heading +x) the foothold's lateral offset is the
        # leg's track: left legs left (+), right legs right (-).
        on_line = (fh[:, 0] > 1e-9) & (fh[:, 0] < D - 1e-9) & (np.sign(fh[:, 1]) == -sense)
        y = fh[on_line, 1] + sense * R
        assert on_line.sum() >= 5 and np.ptp(y) < 1e-12
        y_leg[name] = float(y[0])
        assert np.sign(y_leg[name]) == (1 if name[0] == "L" else -1)
        # Straight: every step is lambda straight ahead.
        pairs = on_line[:-1] & on_line[1:]
        d = np.diff(fh, axis=0)[pairs]
        assert pairs.sum() >= 3
        np.testing.assert_allclose(d, np.tile([lam, 0.0], (len(d), 1)), atol=1e-9)

        r_leg = R - sense * y_leg[name]
        n_arc = 0
        for centre, region in (((0.0, 0.0), fh[:, 0] < -1e-9), ((D, 0.0), fh[:, 0] > D + 1e-9)):
            rel = fh - centre
            r = np.linalg.norm(rel, axis=1)
            # On its own circle about CC of radius R - sigma y.
            np.testing.assert_allclose(r[region], r_leg, atol=1e-9)
            both = region[:-1] & region[1:]
            a, b = rel[:-1][both], rel[1:][both]
            swept = sense * wrap(np.arctan2(b[:, 1], b[:, 0]) - np.arctan2(a[:, 1], a[:, 0]))
            np.testing.assert_allclose(swept, dtheta, atol=1e-9)
            chord = b - a
            np.testing.assert_allclose(
                np.linalg.norm(chord, axis=1), 2 * r_leg * math.sin(dtheta / 2), atol=1e-9
            )
            # Heading of the leg's circle at the step's start, then eq. 4.
            tang = sense * np.column_stack([-a[:, 1], a[:, 0]])
            angle = wrap(np.arctan2(chord[:, 1], chord[:, 0]) - np.arctan2(tang[:, 1], tang[:, 0]))
            err = np.abs(angle - sense * dtheta / 2)
            assert np.degrees(err).max() <= 0.01
            assert err.max() < 1e-9
            n_arc += int(both.sum())
        assert n_arc >= 4
    # Inner legs: shorter strides, in the ratio of their circles.
    inner, outer = ("LF", "RF") if sense == CCW else ("RF", "LF")
    yi, yo = abs(y_leg[inner]), abs(y_leg[outer])
    assert yi == pytest.approx(yo, abs=1e-12)
    c_in = 2 * (R - yi) * math.sin(dtheta / 2)
    c_out = 2 * (R + yo) * math.sin(dtheta / 2)
    li = footholds(anim, LEGS.index(inner))
    lo = footholds(anim, LEGS.index(outer))
    step_in = np.linalg.norm(np.diff(li[li[:, 0] > D + 1e-9], axis=0), axis=1)
    step_out = np.linalg.norm(np.diff(lo[lo[:, 0] > D + 1e-9], axis=0), axis=1)
    assert step_in.max() < step_out.min()
    assert step_in.mean() / step_out.mean() == pytest.approx((R - yi) / (R + yo), abs=1e-9)
    assert step_in.mean() == pytest.approx(c_in, abs=1e-9)
    assert step_out.mean() == pytest.approx(c_out, abs=1e-9)
    assert check(anim)["step direction error (eq.4)"].value <= 0.01


# --------------------------------------------------------------------------
# Swing


def swing_intervals(anim, leg):
    return [(a, b) for a, b in runs(~anim.contact[:, leg]) if a > 0 and b < anim.n_frames]


def test_swing_starts_and_ends_at_rest_and_lands_exactly() -> None:
    fps, V = 240.0, 1.0
    anim = walk(line_graph(4.0), speed=V, fps=fps)
    F = anim.foot_position
    n = 0
    for leg in range(4):
        for a, b in swing_intervals(anim, leg):
            # a = first swing frame, a - 1 the last stance frame; b the touch-down.
            mean_speed = np.linalg.norm(F[b, leg] - F[a - 1, leg]) / ((b - a + 1) / fps)
            v_lift = np.linalg.norm(F[a, leg] - F[a - 1, leg]) * fps
            v_land = np.linalg.norm(F[b, leg] - F[b - 1, leg]) * fps
            assert v_lift < 0.02 * mean_speed
            assert v_land < 0.02 * mean_speed
            # Mid-swing it is moving fast (so the ends really are slow).
            v_mid = np.linalg.norm(np.diff(F[a:b, leg], axis=0), axis=1).max() * fps
            assert v_mid > 1.5 * mean_speed
            # Lands exactly on the ground, on its next foothold, and stays.
            assert F[b, leg, 2] == 0.0
            assert (F[a + 1 : b, leg, 2] > 0).all() and F[a, leg, 2] >= 0
            n += 1
    assert n >= 12


def test_swing_clearance_scales_with_size() -> None:
    peaks = {}
    for size in (0.6, 1.0, 1.4):
        # Same Froude number: V proportional to sqrt(size).
        V = 1.0 * math.sqrt(size)
        anim = walk(line_graph(4.0 * size), speed=V, fps=240.0 / math.sqrt(size), size=size)
        z = [
            anim.foot_position[a:b, leg, 2].max()
            for leg in range(4)
            for a, b in swing_intervals(anim, leg)
        ]
        assert len(z) >= 8
        peaks[size] = np.array(z)
    per_size = {s: p.mean() / s for s, p in peaks.items()}
    for s in (0.6, 1.4):
        assert per_size[s] == pytest.approx(per_size[1.0], rel=0.01)
    assert 0.02 < per_size[1.0] < 0.15  # a few centimetres for a Labrador
    assert peaks[1.4].min() > peaks[1.0].max() > peaks[0.6].max()
