"""The gait chosen by speed: Froude thresholds, hysteresis, phase-continuous blends."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from quadwalk.errors import InputError
from quadwalk.gait.patterns import GAITS, G, froude, stride_length
from quadwalk.gait.select import (
    AUTO_GAITS,
    AUTO_THRESHOLDS,
    auto_index,
    check_gait_range,
    gait_track,
    hysteresis,
)

H = 0.37  # hip height of the size-1 dog, metres


def v_at(fr: float) -> float:
    return float(np.sqrt(fr * G * H))


def test_hysteresis_switch() -> None:
    x = np.array([0.0, 0.5, 1.1, 0.9, 0.6, 0.4, 0.7, 1.2, 0.2])
    on = hysteresis(x, up=1.0, down=0.5, start=False)
    assert on.tolist() == [False, False, True, True, True, False, False, True, False]
    assert hysteresis(np.array([0.7, 0.8]), 1.0, 0.5, start=True).tolist() == [True, True]


@settings(max_examples=200, deadline=None)
@given(
    st.lists(st.sampled_from([0.0, 0.3, 0.5, 0.7, 1.0, 1.3]), max_size=40),
    st.booleans(),
)
def test_hysteresis_is_the_switch_sample_by_sample(xs: list[float], start: bool) -> None:
    # The definition, one sample at a time: on at >= up, off at <= down, else as it was.
    state, want = start, []
    for x in xs:
        state = True if x >= 1.0 else False if x <= 0.5 else state
        want.append(state)
    got = hysteresis(np.array(xs, dtype=float), up=1.0, down=0.5, start=start)
    assert got.dtype == bool and got.tolist() == want


def test_auto_index_follows_the_froude_thresholds_up_and_down() -> None:
    fr = np.concatenate([np.linspace(0.05, 6.0, 3000), np.linspace(6.0, 0.05, 3000)])
    idx = auto_index(fr)
    up = fr[:3000]
    for k, (u, d) in enumerate(AUTO_THRESHOLDS):
        # Going up, gait k+1 starts at the first sample at or above its threshold...
        first_up = int(np.argmax(idx[:3000] >= k + 1))
        assert up[first_up] >= u and up[first_up - 1] < u
        # ... and going down it stays until the speed falls to the lower one.
        first_down = 3000 + int(np.argmax(idx[3000:] <= k))
        assert fr[first_down] <= d and fr[first_down - 1] > d
    assert np.all(np.diff(idx[:3000]) >= 0) and np.all(np.diff(idx[3000:]) <= 0)
    assert [AUTO_GAITS[i] for i in (idx[0], idx[2999])] == ["walk", "gallop"]


def test_speed_hovering_near_a_threshold_does_not_flicker() -> None:
    u, d = AUTO_THRESHOLDS[0]
    fr = 0.5 * (u + d) + 0.45 * (u - d) * np.sin(np.linspace(0, 40 * np.pi, 5000))
    fr[:10] = u + 0.01  # once into a trot
    assert np.all(auto_index(fr) == 1)


def phase_of(s: np.ndarray, inv_stride: np.ndarray) -> np.ndarray:
    steps = np.diff(s) * 0.5 * (inv_stride[1:] + inv_stride[:-1])
    return np.concatenate([[0.0], np.cumsum(steps)])


def accelerating(v0: float, v1: float, n: int = 20000) -> tuple[np.ndarray, np.ndarray]:
    s = np.linspace(0.0, 200.0, n)
    return s, v0 + (v1 - v0) * np.clip((s - 20.0) / 160.0, 0, 1)


def test_one_gait_is_a_constant_track() -> None:
    s, V = accelerating(1.0, 1.0, 500)
    tr = gait_track("walk", s, V, H)
    assert tr.names == ("walk",) and np.all(tr.weight == 1.0)
    assert np.allclose(tr.duty, 0.70) and np.allclose(tr.offsets, GAITS["walk"].phase_offsets)
    assert np.allclose(tr.inv_stride, 1 / stride_length(GAITS["walk"], V, H))


def test_auto_track_through_every_gait_is_phase_continuous() -> None:
    s, V = accelerating(0.6, v_at(6.0))
    tr = gait_track("auto", s, V, H)
    assert tr.names == AUTO_GAITS
    assert np.allclose(tr.weight.sum(axis=1), 1.0)
    phase = phase_of(s, tr.inv_stride)
    leg_phase = phase[:, None] - tr.offsets
    # Every leg's own phase keeps increasing: no foot steps backwards or jumps.
    rate = np.diff(leg_phase, axis=0) / np.diff(phase)[:, None]
    assert rate.min() > 0.2, rate.min()
    # Duty factor and offsets change smoothly, at most this much per gait cycle.
    dphi = np.diff(phase)
    assert (np.abs(np.diff(tr.duty)) / dphi).max() < 0.4
    assert (np.abs(np.diff(tr.offsets, axis=0)) / dphi[:, None]).max() < 0.7
    # The blend spreads each change over about one and a half strides.
    dom = tr.dominant()
    for k in range(1, 4):
        i = int(np.argmax(dom == k))
        blending = (tr.weight[:, k] > 0.01) & (tr.weight[:, k] < 0.99)
        a = i - int(np.argmin(blending[i::-1]))  # the run of blending samples around i
        b = i + int(np.argmin(blending[i:]))
        assert 0.8 < phase[b] - phase[a] < 2.0, (k, phase[b] - phase[a])


def test_gallop_duty_falls_with_speed_and_stride_frequency_levels_off() -> None:
    g, t = GAITS["gallop"], GAITS["trot"]
    V = np.array([v_at(3.0), v_at(6.0), v_at(12.0)])
    duty = g.duty_at(froude(V, H))
    assert np.all(np.diff(duty) < 0) and duty[0] <= 0.32 and duty[-1] >= 0.15
    f_gallop = V / stride_length(g, V, H)
    f_trot = V / stride_length(t, V, H)
    # Heglund & Taylor 1988: frequency rises in the trot, nearly levels off in the gallop.
    assert f_gallop[-1] / f_gallop[0] < 1.2 < f_trot[-1] / f_trot[0]


@pytest.mark.parametrize("name", ["canter", "gallop", "transverse-gallop"])
def test_fast_gaits_have_flight_every_stride(name: str) -> None:
    g = GAITS[name]
    u = np.linspace(0, 1, 1000, endpoint=False)
    for duty in (g.duty_factor, g.duty_fast):
        down = ((u[:, None] - np.asarray(g.phase_offsets)) % 1.0) < duty
        assert (~down.any(axis=1)).mean() > 0.03, (name, duty)


def test_a_gallop_asked_too_slow_names_its_range() -> None:
    with pytest.raises(
        InputError, match=r"too slow for a gallop.*starts at 2\.3 m/s \(Froude number 1\.5\)"
    ):
        check_gait_range(GAITS["gallop"], np.array([0.8, 3.0]), H)
    check_gait_range(GAITS["gallop"], np.array([3.0]), H)


@settings(max_examples=30, deadline=None)
@given(st.lists(st.floats(0.3, 9.0), min_size=2, max_size=6))
def test_any_speed_profile_gives_increasing_leg_phases(knots: list[float]) -> None:
    s = np.linspace(0.0, 30.0 * len(knots), 6000)
    V = np.interp(s, np.linspace(0.0, s[-1], len(knots)), knots)
    tr = gait_track("auto", s, V, H)
    phase = phase_of(s, tr.inv_stride)
    assert np.all(np.diff(phase[:, None] - tr.offsets, axis=0) > 0)
