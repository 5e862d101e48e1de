"""The stride classifier of ``quadwalk check``, on contact patterns made from gait diagrams."""

from __future__ import annotations

import numpy as np
import pytest

from quadwalk.gait.patterns import GAITS
from quadwalk.strides import classify, strides, transitions


def contacts(offsets, duty: float, hz: float = 2.0, fps: float = 240.0, seconds: float = 6.0):
    t = np.arange(0.0, seconds, 1.0 / fps)
    u = (hz * t[:, None] - np.asarray(offsets)) % 1.0
    return u < duty, t


@pytest.mark.parametrize("name", list(GAITS))
def test_every_gait_diagram_is_named_back(name: str) -> None:
    g = GAITS[name]
    for duty in {g.duty_factor, g.duty_fast or g.duty_factor}:
        c, t = contacts(g.phase_offsets, duty)
        st = strides(c, t, np.full(len(t), 1.5))
        assert len(st) >= 10 and set(st.gait) == {name}, (name, duty, set(st.gait))
        assert np.allclose(st.duty, duty, atol=2 / 120)
        assert np.allclose(st.frequency, 2.0, rtol=1e-6) and np.allclose(st.speed, 1.5)
        lh = np.asarray(g.phase_offsets)[2]
        assert np.allclose(st.limb_phase, (np.asarray(g.phase_offsets) - lh) % 1.0, atol=0.01)


def test_flight_is_the_share_with_no_foot_down() -> None:
    g = GAITS["gallop"]
    c, t = contacts(g.phase_offsets, 0.32)
    st = strides(c, t, np.ones(len(t)))
    u = np.linspace(0, 1, 100000, endpoint=False)
    want = (~(((u[:, None] - np.asarray(g.phase_offsets)) % 1.0) < 0.32).any(axis=1)).mean()
    assert np.allclose(st.flight, want, atol=0.01)
    walk = strides(*contacts(GAITS["walk"].phase_offsets, 0.7), np.ones(len(t)))
    assert np.all(walk.flight == 0)


def test_a_gait_change_is_found_where_it_happens() -> None:
    cw, _ = contacts(GAITS["walk"].phase_offsets, 0.7, seconds=4.0)
    ct, _ = contacts(GAITS["trot"].phase_offsets, 0.45, seconds=4.0)
    c = np.vstack([cw, ct])
    tt = np.arange(len(c)) / 240.0
    s = 1.5 * tt
    st = strides(c, tt, np.full(len(tt), 1.5))
    changes = transitions(st, s)
    assert len(changes) == 1, (changes, st.gait)
    where, a, b = changes[0]
    assert (a, b) == ("walk", "trot") and abs(where - 6.0) < 1.0
    walking = st.frames_of("walk", len(tt))
    assert walking[200:800].all() and not walking[-500:].any()


def test_rotary_and_transverse_differ_by_the_fore_order() -> None:
    lp = np.array([[0.55, 0.45, 0.0, 0.10], [0.45, 0.55, 0.0, 0.10], [0.30, 0.05, 0.0, 0.75]])
    assert classify(np.full((3, 4), 0.3), lp).tolist() == ["gallop", "transverse-gallop", "canter"]
