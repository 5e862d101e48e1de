"""Issue 3, body and legs: forward kinematics of the saved file reaches the
feet, joint limits, elbows back and stifles forward, no pops at tangent
points, size scaling, batches of dogs, and the reach errors.

Forward kinematics, quaternion maths and thresholds are recomputed here;
reach limits quoted in error messages are verified by walking just inside
and just outside them.
"""

from __future__ import annotations

import math
import re

import numpy as np
import pytest

from quadwalk.animate import ReachError, walk, walk_many
from quadwalk.animation import save_animation
from quadwalk.body.ik import JOINT_LIMITS
from quadwalk.errors import InputError
from quadwalk.metrics import MAX_ANGULAR_VELOCITY, check, joint_angles
from quadwalk.path import CCW, CW, PathGraph, build_path
from walk_tools import example, line_graph, quat_matrix, stadium

LEGS = ("LF", "RF", "LH", "RH")


def fk(parents, offsets, rotation, root):
    """World matrices (F, J, 3, 3) and positions (F, J, 3) of a joint tree."""
    local = quat_matrix(rotation)
    W = np.empty_like(local)
    P = np.empty((*local.shape[:2], 3))
    for j, p in enumerate(parents):
        if p < 0:
            W[:, j], P[:, j] = local[:, j], root
        else:
            W[:, j] = W[:, p] @ local[:, j]
            P[:, j] = P[:, p] + W[:, p] @ offsets[j]
    return W, P


def fk_of(anim):
    return fk(
        anim.skeleton.parents,
        anim.skeleton.offsets,
        anim.joint_rotation.astype(np.float64),
        anim.root_position,
    )


# --------------------------------------------------------------------------
# Forward kinematics of the saved file


@pytest.mark.parametrize(("name", "gait", "V"), [("fig2", "walk", 1.0), ("figure8", "trot", 1.8)])
def test_paws_of_the_reloaded_file_reach_the_feet(tmp_path, name, gait, V) -> None:
    anim = walk(example(name), speed=V, gait=gait, fps=24.0)
    f = tmp_path / "a.npz"
    save_animation(anim, f)
    with np.load(f) as z:
        d = {k: z[k] for k in z.files}
    names = [str(n) for n in d["joint_names"]]
    _, P = fk(d["joint_parents"], d["joint_offsets"], d["joint_rotation"], d["root_position"])
    paws = P[:, [names.index(f"{leg}_paw") for leg in LEGS]]
    err = np.linalg.norm(paws - d["foot_position"], axis=-1)
    assert err.max() <= 1e-6
    # The stored world positions are the FK of the stored float32 rotations.
    assert np.abs(P - d["joint_position"]).max() <= 1e-9
    # And the root stands on the ground under the body (only the bob lifts it).
    assert np.abs(d["root_position"][:, 2]).max() < 0.02


# --------------------------------------------------------------------------
# Joint limits, knee directions, angular velocity


@pytest.mark.parametrize(
    ("name", "gait", "V"),
    [("fig2", "walk", 1.0), ("fig2", "trot", 1.8), ("figure8", "pace", 1.5), ("open", "walk", 0.6)],
)
def test_joint_angles_within_limits_and_knees_point_the_right_way(name, gait, V) -> None:
    anim = walk(example(name), speed=V, gait=gait, fps=24.0)
    ang = joint_angles(anim)
    assert set(ang) == set(JOINT_LIMITS)
    for k, a in ang.items():
        lo, hi = JOINT_LIMITS[k]
        assert np.isfinite(a).all()
        assert a.min() >= lo and a.max() <= hi, k
        assert np.ptp(a) > 0.01, k  # the joint moves
    W, P = fk_of(anim)
    idx = anim.skeleton.index

    def side_offset(girdle, top, mid, end):
        """Forward (girdle x) offset of ``mid`` from the line top-end, metres."""
        Wg = W[:, idx(girdle)]
        d = np.einsum("fji,fj->fi", Wg, P[:, idx(end)] - P[:, idx(top)])
        e = np.einsum("fji,fj->fi", Wg, P[:, idx(mid)] - P[:, idx(top)])
        perp = e - (np.einsum("fi,fi->f", e, d) / np.einsum("fi,fi->f", d, d))[:, None] * d
        return perp[:, 0]

    for leg in ("LF", "RF"):
        # Elbow behind the shoulder-carpus line in the chest frame.
        off = side_offset("chest", f"{leg}_humerus", f"{leg}_radius", f"{leg}_metacarpus")
        assert off.max() < -0.005
    for leg in ("LH", "RH"):
        # Stifle in front of the hip-hock line, hock behind the stifle-paw line.
        off = side_offset("pelvis", f"{leg}_femur", f"{leg}_tibia", f"{leg}_metatarsus")
        assert off.min() > 0.005
        off = side_offset("pelvis", f"{leg}_tibia", f"{leg}_metatarsus", f"{leg}_paw")
        assert off.max() < -0.005


def angular_speed(anim):
    Q = anim.joint_rotation.astype(np.float64)
    Q = Q / np.linalg.norm(Q, axis=-1, keepdims=True)
    dots = np.clip(np.abs(np.einsum("fjk,fjk->fj", Q[1:], Q[:-1])), 0.0, 1.0)
    w = 2.0 * np.arccos(dots) * anim.fps
    w[:, 0] = 0.0  # the root carries the heading
    return w


@pytest.mark.parametrize(("gait", "V"), [("walk", 1.0), ("trot", 1.8)])
def test_no_pops_at_tangent_points(gait: str, V: float) -> None:
    g = example("fig2")
    path = build_path(g)
    anim = walk(g, speed=V, gait=gait, fps=60.0)
    w = angular_speed(anim)
    assert w.max() < MAX_ANGULAR_VELOCITY
    s = anim.s[1:] % path.total_length
    joints = np.concatenate([path.s0, [path.total_length]])
    near = np.abs(s[:, None] - joints[None]).min(axis=1) < 0.3
    assert near.sum() > 100 and (~near).sum() > 100
    # Nothing spins faster near a tangent point than it does elsewhere.
    assert w[near].max() <= 1.05 * w[~near].max()
    names = anim.skeleton.names
    axial = [j for j, n in enumerate(names) if n[:2] not in LEGS and j > 0]
    assert w[near][:, axial].max() <= 1.05 * w[~near][:, axial].max()
    assert check(anim)["peak joint angular velocity"].ok


# --------------------------------------------------------------------------
# Size


@pytest.mark.parametrize("size", [0.6, 1.4])
def test_size_scales_the_whole_motion(size: float) -> None:
    # Dynamic similarity: path x size, speed x sqrt(size), frame times x sqrt(size)
    # give the same motion scaled by size (same Froude number, same phase).
    ref = walk(line_graph(4.0, 1.0), speed=1.0, fps=60.0)
    sc = walk(
        line_graph(4.0 * size, size),
        speed=math.sqrt(size),
        fps=60.0 / math.sqrt(size),
        size=size,
    )
    assert sc.n_frames == ref.n_frames
    np.testing.assert_allclose(sc.skeleton.offsets, size * ref.skeleton.offsets, atol=1e-15)
    assert np.abs(sc.joint_position - size * ref.joint_position).max() <= 1e-9
    assert np.abs(sc.foot_position - size * ref.foot_position).max() <= 1e-9
    assert np.abs(sc.joint_rotation - ref.joint_rotation).max() <= 1e-6
    # Withers (scapula tops) about 0.57 m x size when standing.
    top = sc.joint_position[:, sc.skeleton.index("LF_scapula"), 2]
    assert 0.4 * size < top.mean() < 0.6 * size


@pytest.mark.parametrize(("size", "V"), [(0.6, 0.75), (1.4, 1.2)])
def test_small_and_large_dogs_walk_the_examples(size: float, V: float) -> None:
    for name in ("fig2", "figure8"):
        anim = walk(example(name), speed=V, size=size, fps=24.0)
        rep = check(anim)
        assert rep.ok, rep.table()
        assert anim.skeleton.size == size


# --------------------------------------------------------------------------
# Many dogs


def test_walk_many_equals_separate_walks() -> None:
    dogs = [
        {"graph": example("fig2"), "speed": 1.0, "gait": "walk", "fps": 24.0, "size": 1.0},
        {"graph": example("open"), "speed": 1.6, "gait": "trot", "fps": 30.0, "size": 1.2},
        {
            "graph": stadium(2.0, 4.0, CW),
            "speed": [(0.0, 0.8), (5.0, 1.1)],
            "gait": "pace",
            "fps": 40.0,
            "size": 0.8,
            "laps": 2.0,
        },
    ]
    many = walk_many(dogs)
    assert len(many) == 3
    for d, a in zip(dogs, many, strict=True):
        one = walk(d["graph"], **{k: v for k, v in d.items() if k != "graph"})
        assert a.n_frames == one.n_frames and a.gait == d["gait"]
        assert a.skeleton.size == d["size"] and a.fps == d["fps"]
        np.testing.assert_array_equal(a.contact, one.contact)
        np.testing.assert_allclose(a.foot_position, one.foot_position, atol=1e-12)
        np.testing.assert_allclose(a.root_position, one.root_position, atol=1e-12)
        np.testing.assert_allclose(a.s, one.s, atol=1e-12)
        np.testing.assert_allclose(a.lean, one.lean, atol=1e-12)
        # Rotations are float32: agree to its rounding.
        assert np.abs(a.joint_rotation - one.joint_rotation).max() <= 2e-7
        assert np.abs(a.joint_position - one.joint_position).max() <= 1e-6
        rep = check(a)
        assert rep.ok, rep.table()
    # Different dogs really are different.
    assert many[0].n_frames != many[1].n_frames


def test_walk_many_names_the_failing_dog_and_returns_nothing() -> None:
    dogs = [
        {"graph": example("fig2"), "fps": 20.0},
        {"graph": line_graph(3.0), "speed": 2.5, "gait": "walk", "fps": 20.0},
    ]
    with pytest.raises(ReachError, match=r"^dog 2: speed 2\.5 m/s"):
        walk_many(dogs)
    with pytest.raises(InputError, match=r"^dog 1: .*gait"):
        walk_many([{"graph": example("fig2"), "gait": "amble"}, dogs[0]])


# --------------------------------------------------------------------------
# Reach errors


def tight_graph(r: float) -> PathGraph:
    """L2, then around C2 (radius r, cw) on A3, then L4."""
    return PathGraph.from_tangents(
        [[0.0, 0.0], [4.0, 3.0], [8.0, 0.0]],
        [1.0, r, 1.0],
        ["internal", "internal"],
        closed=False,
        first_sense=CCW,
    )


def test_too_tight_radius_names_arc_radius_and_the_limit() -> None:
    assert build_path(tight_graph(0.2)).labels == ("L2", "A3", "L4")
    with pytest.raises(ReachError) as e:
        walk(tight_graph(0.2), speed=1.0)
    msg = str(e.value)
    assert isinstance(e.value, InputError)
    assert "\n" not in msg
    m = re.search(r"radius 0\.2 m on A3 .*minimum turning radius ([0-9.]+) m at 1 m/s", msg)
    assert m, msg
    r_min = float(m.group(1))
    assert 0.2 < r_min < 1.0
    # The quoted limit is real: a little above it walks, a little below it does not.
    anim = walk(stadium(1.15 * r_min, 2.0), speed=1.0, fps=30.0)
    assert check(anim).ok
    with pytest.raises(ReachError, match="minimum turning radius"):
        walk(stadium(0.85 * r_min, 2.0), speed=1.0, fps=30.0)


def test_too_fast_for_the_walk_names_speed_and_fastest_walk() -> None:
    with pytest.raises(ReachError) as e:
        walk(line_graph(4.0), speed=2.0, gait="walk")
    msg = str(e.value)
    m = re.search(r"speed 2 m/s on L2 is too fast for a walk.*fastest walk is ([0-9.]+) m/s", msg)
    assert m, msg
    v_max = float(m.group(1))
    assert 0.8 < v_max < 2.0
    assert check(walk(line_graph(4.0), speed=0.9 * v_max, fps=30.0)).ok
    with pytest.raises(ReachError, match="too fast"):
        walk(line_graph(4.0), speed=1.1 * v_max, gait="walk", fps=30.0)
    # Left to choose (auto), the dog walks off and trots instead.
    chosen = walk(line_graph(4.0), speed=1.1 * v_max, fps=30.0)
    assert set(chosen.frame_gait) == {"walk", "trot"} and check(chosen).ok
    # A trot reaches 2 m/s on the same line.
    assert check(walk(line_graph(4.0), speed=2.0, gait="trot", fps=30.0)).ok
