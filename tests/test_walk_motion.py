"""Issue 3, body motion: the root on the path (paper eqs. 1-3), the lean
(eq. 5) and its ramps, the leading head and the bending spine, speed profiles.

Expectations come from the paper's formulas and plain geometry of a stadium
(two equal circles joined by their external tangents), never from the
generator's helpers.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import cumulative_trapezoid

from quadwalk.animate import walk
from quadwalk.body.torso import LEAN_RAMP_TIME
from quadwalk.metrics import check
from quadwalk.path import CCW, CW
from walk_tools import G, line_graph, quat_matrix, stadium, stride, wrap


def stadium_geometry(s, R, D, sense):
    """Expected position, heading, piece (0 A1, 1 L2, 2 A3, 3 L4), offset within it.

    A1 on C1 starts at (0, sigma R); L2 runs from (0, -sigma R) heading +x;
    A3 on C2 starts at (D, -sigma R); L4 runs back from (D, sigma R) heading -x.
    """
    sg = float(sense)
    P = 2 * math.pi * R + 2 * D
    u = np.mod(np.asarray(s, float), P)
    a = math.pi * R
    bounds = np.array([0.0, a, a + D, 2 * a + D, P])
    piece = np.searchsorted(bounds, u, side="right") - 1
    t = u - bounds[piece]
    pos = np.empty((len(u), 2))
    head = np.empty(len(u))
    # A1
    m = piece == 0
    ang = sg * math.pi / 2 + sg * t[m] / R
    pos[m] = np.column_stack([R * np.cos(ang), R * np.sin(ang)])
    head[m] = ang + sg * math.pi / 2
    m = piece == 1
    pos[m] = np.column_stack([t[m], np.full(m.sum(), -sg * R)])
    head[m] = 0.0
    m = piece == 2
    ang = -sg * math.pi / 2 + sg * t[m] / R
    pos[m] = np.column_stack([D + R * np.cos(ang), R * np.sin(ang)])
    head[m] = ang + sg * math.pi / 2
    m = piece == 3
    pos[m] = np.column_stack([D - t[m], np.full(m.sum(), sg * R)])
    head[m] = math.pi
    return pos, head, piece, t


def world_matrices(anim):
    local = quat_matrix(anim.joint_rotation.astype(np.float64))
    W = np.empty_like(local)
    for j, p in enumerate(anim.skeleton.parents):
        W[:, j] = local[:, j] if p < 0 else W[:, p] @ local[:, j]
    return W


def yaw_of(W):
    return np.arctan2(W[..., 1, 0], W[..., 0, 0])


# --------------------------------------------------------------------------
# Body centre on the path: eqs. 1-3


@pytest.mark.parametrize("sense", [CCW, CW])
def test_root_follows_eq3_on_arcs_and_lines(sense: int) -> None:
    R, D, V, fps = 3.0, 6.0, 1.0, 30.0
    anim = walk(stadium(R, D, sense), speed=V, fps=fps)
    # Constant speed: s = V t, t = k / N.
    k = np.arange(anim.n_frames)
    np.testing.assert_allclose(anim.time, k / fps, atol=1e-12)
    np.testing.assert_allclose(anim.s, V * k / fps, atol=1e-9)
    pos, head, piece, _ = stadium_geometry(anim.s, R, D, sense)
    assert set(piece) == {0, 1, 2, 3}
    err = np.linalg.norm(anim.root_position[:, :2] - pos, axis=1)
    assert err.max() <= 1e-6
    # The root's heading (yaw of its world rotation) is the path tangent.
    yaw = yaw_of(quat_matrix(anim.joint_rotation[:, 0]))
    assert np.abs(wrap(yaw - head)).max() < 1e-6
    # Curvature per frame: sigma / R on arcs, 0 on lines.
    want_k = np.where(piece % 2 == 0, sense / R, 0.0)
    np.testing.assert_allclose(anim.curvature, want_k, atol=1e-12)


@pytest.mark.parametrize("sense", [CCW, CW])
def test_eq1_eq2_angle_swept_per_frame_and_per_cycle(sense: int) -> None:
    R, D, V, fps = 3.0, 6.0, 1.0, 30.0
    anim = walk(stadium(R, D, sense), speed=V, fps=fps)
    lam = float(stride(V))
    T = lam / V  # cycle period
    theta = V * T / R  # eq. 1: V T = R theta
    n = T * fps  # frames per cycle
    _, _, piece, _ = stadium_geometry(anim.s, R, D, sense)
    on = np.flatnonzero(piece == 2)  # A3, centre (D, 0)
    rel = anim.root_position[on, :2] - [D, 0.0]
    np.testing.assert_allclose(np.linalg.norm(rel, axis=1), R, atol=1e-9)
    ang = np.unwrap(np.arctan2(rel[:, 1], rel[:, 0]))
    kk = on - on[0]
    # eq. 2: theta_k = (theta / n) k, with the sense of the arc
    np.testing.assert_allclose(ang - ang[0], sense * theta / n * kk, atol=1e-9)
    # eq. 1 per cycle: the body advances V T (= lambda) and sweeps theta = VT/R.
    cycles = np.arange(1, int(anim.phase[-1]))
    s_at = np.interp(cycles, anim.phase, anim.s)
    t_at = np.interp(cycles, anim.phase, anim.time)
    np.testing.assert_allclose(np.diff(s_at), V * T, atol=1e-9)
    np.testing.assert_allclose(np.diff(t_at), T, atol=1e-9)
    # Measured from the contacts alone: the left hind foot touches down once per T.
    c = anim.contact[:, 2].astype(int)
    td = np.flatnonzero(np.diff(c) == 1) + 1
    assert len(td) >= 10
    assert abs(np.diff(td).mean() / fps - T) < 1.0 / fps / len(td) + 1e-9


# --------------------------------------------------------------------------
# Lean: eq. 5, sign, ramps


def lean_case(gait: str, V: float, sense: int, fps: float = 60.0):
    R, D = 4.0, 6.0
    anim = walk(stadium(R, D, sense), speed=V, gait=gait, fps=fps)
    return anim, R, D


@pytest.mark.parametrize("sense", [CCW, CW])
@pytest.mark.parametrize(("gait", "V"), [("walk", 1.0), ("trot", 2.0)])
def test_lean_equals_eq5_in_steady_state_with_sign(gait: str, V: float, sense: int) -> None:
    anim, R, D = lean_case(gait, V, sense)
    _, head, piece, t = stadium_geometry(anim.s, R, D, sense)
    margin = 0.5 * V * LEAN_RAMP_TIME + 0.05
    arc_len = math.pi * R
    line = piece % 2 == 1
    steady_arc = (piece % 2 == 0) & (t > margin) & (arc_len - t > margin)
    steady_line = line & (t > margin) & (D - t > margin)
    assert steady_arc.sum() > 200 and steady_line.sum() > 100
    phi = math.atan(V * V / (R * G))  # eq. 5, tan(phi) = V^2 / (R g)
    # + toward the left: a ccw (left) turn leans left.
    want = sense * phi
    assert np.degrees(np.abs(anim.lean[steady_arc] - want)).max() <= 0.01
    assert np.degrees(np.abs(anim.lean[steady_arc] - want)).max() <= 1e-9
    assert np.abs(anim.lean[steady_line]).max() < 1e-12
    # The body really rolls: the root's up axis tilts toward the inside by phi,
    # so the body centre (spine_mid, 0.44 m above the root) is sin(phi) 0.44 m
    # nearer the arc centre than the path.
    Wroot = quat_matrix(anim.joint_rotation[:, 0])
    up = Wroot[:, :, 2]
    left = np.column_stack([-np.sin(head), np.cos(head), np.zeros_like(head)])
    rolled = np.arcsin(np.einsum("fi,fi->f", up, left))
    assert np.abs(rolled[steady_arc] - want).max() < 1e-6
    P = world_positions(anim)
    mid = P[:, anim.skeleton.index("spine_mid"), :2]
    centre = np.where((piece == 0)[:, None], [0.0, 0.0], [D, 0.0])
    dist = np.linalg.norm(mid - centre, axis=1)[steady_arc]
    np.testing.assert_allclose(dist, R - 0.44 * math.sin(phi), atol=2e-6)
    assert check(anim)["lean error on steady arcs"].ok


def world_positions(anim):
    W = world_matrices(anim)
    off = anim.skeleton.offsets
    P = np.empty((*W.shape[:2], 3))
    for j, p in enumerate(anim.skeleton.parents):
        P[:, j] = anim.root_position if p < 0 else P[:, p] + W[:, p] @ off[j]
    return P


@pytest.mark.parametrize("sense", [CCW, CW])
@pytest.mark.parametrize(("gait", "V"), [("walk", 1.0), ("trot", 2.0)])
def test_lean_is_continuous_and_so_is_its_rate(gait: str, V: float, sense: int) -> None:
    fps = 60.0
    anim, R, D = lean_case(gait, V, sense, fps)
    phi = math.atan(V * V / (R * G))
    tau = LEAN_RAMP_TIME
    lean = anim.lean
    d1 = np.abs(np.diff(lean))
    d2 = np.abs(np.diff(lean, 2))
    # The ramp does change the lean (it is not stuck) ...
    assert np.abs(lean).max() == pytest.approx(phi, abs=1e-12)
    ramp_slope = phi / (tau * fps)  # average change per frame over a ramp of tau
    assert d1.max() > 0.9 * ramp_slope
    # ... but never faster than a C1 (raised-cosine) ramp over tau: at most
    # twice the average slope, where a jump would be phi in one frame.
    assert d1.max() <= 2.0 * ramp_slope * 1.02
    # Its rate has no jump either: the second difference stays within the
    # raised cosine's curvature 2 pi phi / (tau fps)^2; a kink (rate jump) would
    # give the ramp slope itself, ~5x larger at 60 fps.
    assert d2.max() <= 2 * math.pi * phi / (tau * fps) ** 2 * 1.05
    assert d2.max() < 0.35 * ramp_slope
    # Ramps happen where the curvature jumps: the lean goes from 0 to phi
    # within about tau of each tangent point.
    _, _, piece, t = stadium_geometry(anim.s, R, D, sense)
    changing = (d1 > 1e-9) & (piece[1:] == piece[:-1])
    near_end = np.minimum(t[1:], np.where(piece[1:] % 2 == 0, math.pi * R, D) - t[1:])
    assert near_end[changing].max() <= 0.5 * V * tau + V / fps + 0.01


# --------------------------------------------------------------------------
# The head leads, the forelegs enter first, the spine bends inward


@pytest.mark.parametrize("sense", [CCW, CW])
def test_head_turns_before_shoulders_and_forelegs_enter_first(sense: int) -> None:
    R, D, V = 3.0, 6.0, 1.0
    anim = walk(stadium(R, D, sense), speed=V, fps=60.0)
    _, _, piece, t = stadium_geometry(anim.s, R, D, sense)
    W = world_matrices(anim)
    idx = anim.skeleton.index
    # From the middle of L2 (heading 0) towards A3.
    k0 = int(np.flatnonzero((piece == 1) & (t > D / 2))[0])
    first_turn = {}
    for name in ("head", "chest", "root", "pelvis"):
        yaw = yaw_of(W[k0:, idx(name)])
        assert abs(yaw[0]) < 1e-6
        first_turn[name] = int(np.flatnonzero(np.abs(yaw) > 0.01)[0])
        # ... and it turns the way of the arc.
        assert np.sign(yaw[first_turn[name]]) == sense
    assert first_turn["head"] < first_turn["chest"] < first_turn["root"] < first_turn["pelvis"]
    # The root starts turning exactly when the body centre reaches A3.
    k_arc = int(np.flatnonzero(piece[k0:] == 2)[0])
    assert first_turn["root"] >= k_arc
    # The head has turned well before the body centre gets there.
    assert anim.s[k0 + k_arc] - anim.s[k0 + first_turn["head"]] > 0.5
    # Forelegs' footholds enter the arc (x > D) before the hind legs'.
    touch = anim.contact & ~np.vstack([np.zeros((1, 4), bool), anim.contact[:-1]])
    entered = {}
    for leg in range(4):
        f = np.flatnonzero(touch[k0:, leg])
        on_arc = f[anim.foot_position[k0 + f, leg, 0] > D + 1e-9]
        entered[leg] = int(on_arc[0])
    assert max(entered[0], entered[1]) < min(entered[2], entered[3])


@pytest.mark.parametrize("sense", [CCW, CW])
@pytest.mark.parametrize("R", [2.0, 4.0])
def test_spine_bends_toward_the_inside_on_arcs(sense: int, R: float) -> None:
    D, V = 6.0, 1.0
    anim = walk(stadium(R, D, sense), speed=V, fps=30.0)
    _, head, piece, t = stadium_geometry(anim.s, R, D, sense)
    W = world_matrices(anim)
    idx = anim.skeleton.index
    chest = yaw_of(W[:, idx("chest")])
    pelvis = yaw_of(W[:, idx("pelvis")])
    steady_arc = (piece % 2 == 0) & (t > 1.0) & (math.pi * R - t > 1.0)
    steady_line = (piece % 2 == 1) & (t > 1.0) & (D - t > 1.0)
    bend = wrap(chest - pelvis)
    # Rest distance chest - pelvis along the back: 0.52 m; following the
    # circle the two ends differ in heading by about 0.52 / R, toward the inside.
    want = 0.52 / R
    b = sense * bend[steady_arc]
    assert b.min() > 0.7 * want and b.max() < 1.4 * want
    assert np.ptp(b) < 1e-5  # steady
    assert np.abs(bend[steady_line]).max() < 1e-6
    # The chest turns ahead of the root's heading, the pelvis lags behind.
    assert (sense * wrap(chest - head)[steady_arc]).min() > 0
    assert (sense * wrap(head - pelvis)[steady_arc]).min() > 0


# --------------------------------------------------------------------------
# Speed profiles


PROFILES = {
    "knots": [(0.0, 0.6), (2.5, 0.6), (2.6, 1.1), (6.0, 1.1)],
    "callable": lambda s: 0.8 + 0.25 * np.sin(1.3 * np.asarray(s)),
}


def profile_values(name, s):
    if name == "knots":
        k = np.array(PROFILES["knots"])
        return np.interp(s, k[:, 0], k[:, 1])
    return 0.8 + 0.25 * np.sin(1.3 * s)


@pytest.mark.parametrize("name", list(PROFILES))
def test_speed_profile_time_phase_and_no_foot_jump(name: str) -> None:
    L, fps, beta = 6.0, 60.0, 0.70
    anim = walk(line_graph(L), speed=PROFILES[name], fps=fps, start_stop=False)
    # Independent integrals on a fine grid: t(s) = int ds / V, phi(s) = int ds / lambda(V).
    sg = np.linspace(0.0, L, 60001)
    Vg = profile_values(name, sg)
    tg = cumulative_trapezoid(1.0 / Vg, sg, initial=0.0)
    pg = cumulative_trapezoid(1.0 / stride(Vg), sg, initial=0.0)
    assert anim.time[-1] == pytest.approx(tg[-1], abs=1.0 / fps)
    # The generator integrates on a 1 cm grid and interpolates s(t) linearly in
    # it: inside the steep knot ramp (0.6 -> 1.1 m/s over 0.1 m) that is off
    # by ~3e-4 s; elsewhere ~1e-12 s (constant V) or ~4e-5 s (after a ramp).
    np.testing.assert_allclose(anim.time, np.interp(anim.s, sg, tg), atol=5e-4)
    np.testing.assert_allclose(anim.phase, np.interp(anim.s, sg, pg), atol=5e-4)
    np.testing.assert_allclose(anim.speed, profile_values(name, anim.s), atol=1e-9)
    # Phase strictly increases, and s too.
    assert np.diff(anim.phase).min() > 0 and np.diff(anim.s).min() > 0
    # Zero slide still.
    F = anim.foot_position
    for leg in range(4):
        c = anim.contact[:, leg]
        starts = np.flatnonzero(c & ~np.concatenate([[False], c[:-1]]))
        for a in starts:
            b = a + np.argmin(np.concatenate([c[a:], [False]]))
            assert np.abs(F[a:b, leg] - F[a, leg]).max() == 0.0
    # No jump: every per-frame foot displacement is below the fastest a swing
    # can move. A min-jerk swing peaks at 1.875x its mean speed; its step is
    # at most lambda(Vmax) done in at least (1 - beta) T_min.
    Vmax = Vg.max()
    T_min = float(stride(Vmax)) / Vmax
    swing = (1 - beta) * T_min
    w = np.linspace(0, 1, 10001)
    bump_slope = np.abs(np.gradient(64 * (w * (1 - w)) ** 3, w)).max()
    v_h = 1.875 * float(stride(Vmax)) / swing
    v_z = 0.06 * bump_slope / swing
    bound = math.hypot(v_h, v_z) / fps * 1.05
    step = np.linalg.norm(np.diff(F, axis=0), axis=-1)
    assert step.max() <= bound
    assert step.max() > 0.3 * bound  # the bound is not vacuous
    assert check(anim).ok


def test_stride_frequency_follows_the_local_speed() -> None:
    """Slow part then fast part: touch-downs come faster where V is higher,
    at the Alexander-Jayes frequency V / lambda(V)."""
    fps = 120.0
    knots = [(0.0, 0.6), (3.0, 0.6), (3.2, 1.1), (7.0, 1.1)]
    anim = walk(line_graph(7.0), speed=knots, fps=fps, start_stop=False)
    c = anim.contact[:, 2].astype(int)  # LH
    td = np.flatnonzero(np.diff(c) == 1) + 1
    s_td = anim.s[td]
    dt = np.diff(td) / fps
    slow = dt[(s_td[1:] < 2.8) & (s_td[:-1] > 0.5)]
    fast = dt[s_td[:-1] > 3.8]
    assert len(slow) >= 2 and len(fast) >= 2
    for V, d in ((0.6, slow), (1.1, fast)):
        T = float(stride(V)) / V
        assert np.abs(d - T).max() <= 1.0 / fps + 1e-9
    assert fast.mean() < slow.mean()


def test_lean_follows_the_local_speed_of_a_profile() -> None:
    """Slow on A1, fast on A3 (knots): each steady arc leans by eq. 5 at its own V."""
    R, D = 3.0, 6.0
    P = 2 * math.pi * R + 2 * D
    a1 = math.pi * R
    knots = [(0.0, 0.7), (a1 + 1.0, 0.7), (a1 + 3.0, 1.15), (P, 1.15)]
    anim = walk(stadium(R, D, CCW), speed=knots, fps=30.0)
    _, _, piece, t = stadium_geometry(anim.s, R, D, CCW)
    for arc, V in ((0, 0.7), (2, 1.15)):
        m = (piece == arc) & (t > 0.6) & (a1 - t > 0.6)
        assert m.sum() > 100
        np.testing.assert_allclose(anim.speed[m], V, atol=1e-12)
        err = np.degrees(np.abs(anim.lean[m] - math.atan(V * V / (R * G))))
        assert err.max() <= 0.01
    assert check(anim).ok
