"""Standing start and stop on open paths: the dog stands, walks off, slows, stands."""

from __future__ import annotations

import numpy as np
import pytest

from quadwalk import InputError, check, load_path_graph, walk
from quadwalk.animate import ACCELERATION, STANDING_SPEED
from quadwalk.cli import example_file


@pytest.fixture(scope="module")
def anim():
    return walk(load_path_graph(example_file("open")), speed=1.0, fps=60.0)


def test_open_paths_start_and_end_with_all_four_feet_down(anim) -> None:
    assert anim.contact[0].all() and anim.contact[-1].all()
    standing = anim.speed == 0
    assert standing[0] and standing[-1]
    # While the body stands the root does not move and no foot steps in
    # place: a foot lifts at most once, for the first real step, before the
    # body moves off.
    start = np.flatnonzero(~standing)[0]
    end = np.flatnonzero(~standing)[-1]
    lifts = np.sum(anim.contact[: start - 1] & ~anim.contact[1:start], axis=0)
    assert lifts.max() <= 1
    after = anim.contact[end:]
    # Once the body stops a foot may take one last step to square up, no more.
    assert np.sum(after[:-1] & ~after[1:], axis=0).max() <= 1
    assert after[-1].all()
    assert np.ptp(anim.root_position[:start, :2], axis=0).max() == 0.0
    assert np.ptp(anim.root_position[end + 1 :, :2], axis=0).max() == 0.0
    assert anim.s[0] == 0.0
    assert anim.s[-1] == pytest.approx(29.186282991833025, abs=1e-12)
    # The body does not bob while it stands.
    assert np.abs(anim.root_position[standing, 2]).max() == 0.0


def test_speed_ramps_with_bounded_acceleration_to_the_asked_speed(anim) -> None:
    v = anim.speed
    moving = v > 0
    assert v.max() == pytest.approx(1.0, abs=1e-12)
    assert v[moving].min() >= STANDING_SPEED * 0.99
    acc = np.diff(v[moving]) * anim.fps
    # dv/dt = a for v = sqrt(v0^2 + 2 a s); one-frame differences of the
    # sampled timeline stay close to it.
    ramp = np.abs(acc) > 1e-6
    assert np.median(np.abs(acc[ramp])) == pytest.approx(ACCELERATION, rel=0.05)
    assert np.abs(acc).max() <= ACCELERATION * 1.2
    # It starts slow, ends slow and cruises at the asked speed in between.
    assert v[moving][0] < 0.2 and v[moving][-1] < 0.2
    assert np.mean(v[moving] == 1.0) > 0.8


def test_start_stop_motion_passes_every_hard_limit(anim) -> None:
    rep = check(anim)
    assert rep.ok, rep.table()
    assert rep["foot slide"].value == 0.0


def test_every_leg_steps_off_from_where_it_stood(anim) -> None:
    # The first swing of each leg starts from its standing foothold: no foot
    # jumps between frames anywhere.
    def peak_foot_speed(a) -> float:
        return float(np.linalg.norm(np.diff(a.foot_position, axis=0), axis=-1).max() * a.fps)

    steady = walk(load_path_graph(example_file("open")), speed=1.0, fps=60.0, start_stop=False)
    assert peak_foot_speed(anim) <= 1.02 * peak_foot_speed(steady)
    for leg in range(4):
        first_lift = np.flatnonzero(~anim.contact[:, leg])[0]
        np.testing.assert_array_equal(
            anim.foot_position[first_lift - 1, leg], anim.foot_position[0, leg]
        )


def test_closed_paths_refuse_a_standing_start() -> None:
    with pytest.raises(InputError, match="open path graphs only"):
        walk(load_path_graph(example_file("fig2")), start_stop=True)


def test_without_start_stop_an_open_walk_is_under_way_from_the_first_frame() -> None:
    a = walk(load_path_graph(example_file("open")), speed=1.0, fps=30.0, start_stop=False)
    np.testing.assert_allclose(a.speed, 1.0)
    assert not a.contact[0].all()  # a walk (duty 0.7) always has a foot in the air
