"""The whole speed range in one walk: from a standstill through every gait and back.

Checks what the animation shows, from its own arrays: stance feet never slide,
no foot jumps, the footfalls of steady strides name the planned gait, the
trunk falls at -g in flight, and ``auto`` changes gait where the Froude
thresholds say.
"""

from __future__ import annotations

import numpy as np
import pytest

from quadwalk.animate import walk
from quadwalk.errors import InputError
from quadwalk.gait.patterns import G, froude
from quadwalk.gait.select import AUTO_GAITS, AUTO_THRESHOLDS
from quadwalk.metrics import check, foot_slide
from quadwalk.path import PathGraph
from quadwalk.path.graph import CCW
from quadwalk.strides import strides, transitions
from quadwalk.walkspec import HIP_HEIGHT

H = HIP_HEIGHT  # size 1
LINE = PathGraph.from_tangents([[0.0, 0.0], [170.0, 0.0]], [1.0, 1.0], ["external"],
                               closed=False, first_sense=CCW)  # fmt: skip
#: Speed knots (arc length m, m/s): standstill, up through every gait, down again.
RAMP = [(0.0, 0.6), (10.0, 0.8), (40.0, 3.2), (60.0, 4.0), (100.0, 4.0), (140.0, 0.8)]


@pytest.fixture(scope="module")
def ramp():
    return walk(LINE, speed=RAMP, gait="auto", fps=240.0)


def v_at(fr: float) -> float:
    return float(np.sqrt(fr * G * H))


def test_the_ramp_uses_every_gait_and_breaks_no_hard_limit(ramp) -> None:
    assert ramp.gait == "auto" and ramp.gait_names == AUTO_GAITS
    assert set(ramp.frame_gait) == set(AUTO_GAITS)
    rep = check(ramp)
    assert rep.ok, rep.table()
    assert rep["foot slide"].value == 0.0  # zero slide through every transition
    assert rep["gait classification error"].value == 0.0
    changes = rep["gait transitions"].detail
    assert changes.startswith("walk->trot") and "canter->gallop" in changes
    assert changes.endswith(changes.split(", ")[-1]) and "trot->walk" in changes


def test_no_foot_ever_jumps(ramp) -> None:
    step = np.linalg.norm(np.diff(ramp.foot_position, axis=0), axis=-1)  # (F-1, 4) metres
    # A swing foot moves at most a few times the body speed (min-jerk peaks at 1.875x
    # the mean of a swing that is shorter than the stride).
    v_max = 4.0
    assert step.max() * ramp.fps < 6 * v_max, step.max() * ramp.fps
    assert foot_slide(ramp) == 0.0


def test_steady_strides_are_named_by_their_footfalls() -> None:
    # Hold each gait's speed long enough for steady strides, through the chooser.
    for fr, name in ((0.15, "walk"), (1.0, "trot"), (2.5, "canter"), (4.0, "gallop")):
        V = v_at(fr)
        a = walk(LINE, speed=V, gait="auto", fps=240.0, start_stop=False)
        assert set(a.frame_gait) == {name}, (name, set(a.frame_gait))
        st = strides(a.contact, a.time, a.speed)
        assert len(st) > 10 and set(st.gait) == {name}, (name, set(st.gait))


@pytest.mark.parametrize("gait", ["canter", "gallop", "transverse-gallop", "trot"])
def test_flight_is_ballistic(gait: str) -> None:
    V = {"canter": v_at(2.5), "gallop": v_at(4.0), "transverse-gallop": v_at(4.0),
         "trot": 2.9}[gait]  # fmt: skip
    fps = 1000.0
    a = walk(LINE, speed=V, gait=gait, fps=fps, start_stop=False)
    air = ~a.contact.any(axis=1)
    assert air.mean() > 0.05, f"{gait}: flight {air.mean():.0%}"
    z = a.root_position[:, 2]
    acc = (z[2:] - 2 * z[1:-1] + z[:-2]) * fps * fps
    # Deep inside each flight (away from touch-down and lift-off by 3 ms).
    inner = air[1:-1] & (np.convolve(air, np.ones(7), "same")[1:-1] == 7)
    assert inner.sum() > 50
    assert np.median(acc[inner]) == pytest.approx(-G, rel=0.1), np.median(acc[inner])
    assert np.percentile(np.abs(acc[inner] + G), 90) < 0.25 * G


def test_auto_changes_gait_where_the_froude_thresholds_say(ramp) -> None:
    fr = froude(ramp.speed, H)
    idx = ramp.gait_index.astype(int)
    up = np.flatnonzero(np.diff(idx) > 0) + 1
    down = np.flatnonzero(np.diff(idx) < 0) + 1
    assert len(up) == 3 and len(down) == 3
    stride_s = 1.5  # metres: no transition blend reaches further than about a stride
    rising, falling = ramp.s < 60.0, ramp.s > 100.0  # the speed's way up and way down
    for k, (u, d) in enumerate(AUTO_THRESHOLDS):
        # The dominant gait flips halfway through the blend, centred on the crossing.
        s_up = float(np.interp(u, fr[rising], ramp.s[rising]))
        assert abs(ramp.s[up[k]] - s_up) < stride_s, (k, ramp.s[up[k]], s_up)
        s_dn = float(np.interp(-d, -fr[falling], ramp.s[falling]))
        assert abs(ramp.s[down[2 - k]] - s_dn) < stride_s, (k, ramp.s[down[2 - k]], s_dn)
    # The classifier sees the same changes in the footfalls.
    names = [(a, b) for _, a, b in transitions(strides(ramp.contact, ramp.time, ramp.speed),
                                               ramp.s)]  # fmt: skip
    assert names == [("walk", "trot"), ("trot", "canter"), ("canter", "gallop"),
                     ("gallop", "canter"), ("canter", "trot"), ("trot", "walk")]  # fmt: skip


def test_the_lean_and_head_keep_working_at_a_gallop() -> None:
    # A wide turn at a gallop: eq. 5 on the steady arc, the check's own rows.
    graph = PathGraph.from_tangents([[0.0, 0.0], [30.0, 0.0]], [8.0, 8.0],
                                    ["external", "external"], closed=True,
                                    first_sense=CCW)  # fmt: skip
    a = walk(graph, speed=v_at(3.5), gait="auto", fps=120.0, laps=1.0)
    rep = check(a)
    assert rep.ok, rep.table()
    assert set(a.frame_gait) == {"gallop"}
    assert rep["lean error on steady arcs"].value < 0.01
    assert rep["largest lean"].value > 8.0  # atan(V^2 / (R g)) = atan(12.7 / 78.5) = 9.2 deg


def test_explicit_gaits_outside_their_range_are_clear_errors() -> None:
    with pytest.raises(InputError, match=r"too slow for a canter.*starts at"):
        walk(LINE, speed=1.0, gait="canter")
    with pytest.raises(InputError, match=r"too fast for a walk"):
        walk(LINE, speed=3.0, gait="walk")
    with pytest.raises(InputError, match=r"too fast for a gallop"):
        walk(LINE, speed=9.0, gait="auto")


# ------------------------------------------------------------------ speed profiles


def test_a_speed_profile_in_time() -> None:
    from quadwalk.gait.speed import TimeProfile

    prof = TimeProfile((0.0, 6.0, 12.0), (0.8, 3.0, 3.0))
    a = walk(LINE, speed=prof, fps=120.0, start_stop=False)
    want = np.interp(a.time, prof.t, prof.v)
    assert np.abs(a.speed - want).max() < 2e-3  # linear in time, as asked
    assert a.s[-1] - a.s[0] == pytest.approx(170.0, abs=0.5)
    assert {"walk", "trot", "canter"} <= set(a.frame_gait)


def test_an_acceleration_no_dog_has_is_refused_naming_the_knots() -> None:
    msg = r"from knot 2 \(10 m, 0\.8 m/s\) to knot 3 \(11 m, 4 m/s\) the dog would speed up at 12.8"
    with pytest.raises(InputError, match=msg):
        walk(LINE, speed=[(0.0, 0.8), (10.0, 0.8), (11.0, 4.0)])
    with pytest.raises(InputError, match=r"slow down .* at most 5\.89 m/s²"):
        walk(LINE, speed=[(0.0, 3.0), (1.0, 0.5)])
    walk(LINE, speed=[(0.0, 0.8), (10.0, 0.8), (14.0, 3.0)], fps=20.0)  # 1.65 m/s² is fine


def test_easing_takes_each_arc_as_fast_as_the_dog_can() -> None:
    from quadwalk.cli import example_file
    from quadwalk.gait.speed import EASE_ACCELERATION
    from quadwalk.path import build_path, load_path_graph
    from quadwalk.walkspec import ReachError

    graph = load_path_graph(example_file("fig2"))
    with pytest.raises(ReachError, match="minimum turning radius"):
        walk(graph, speed=3.5, fps=30.0)
    a = walk(graph, speed=3.5, fps=30.0, ease_arcs=True)
    rep = check(a)
    assert rep.ok, rep.table()
    path = build_path(graph)
    on_arc = path.is_arc[path.locate(a.s)[0]]
    # Slower on every arc than asked, back up to the asked speed on the long straights.
    assert a.speed[on_arc].max() < 3.0 and a.speed.max() == pytest.approx(3.5)
    # Speed changes gently: at most the easing's acceleration.
    dv = np.gradient(a.speed, a.s)
    assert np.abs(a.speed * dv).max() < EASE_ACCELERATION * 1.05
