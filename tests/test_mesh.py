"""The procedural dog mesh and its linear blend skinning."""

from __future__ import annotations

import dataclasses
from pathlib import Path as FilePath

import numpy as np
import pytest

from anim_fixtures import synthetic_animation
from quadwalk.animate import walk
from quadwalk.animation import Animation
from quadwalk.body.skeleton import LEGS, dog_skeleton
from quadwalk.export.mesh import DogMesh, _unit_mesh, dog_mesh, skin_normals, skin_vertices
from quadwalk.path import load_path_graph

FIGURE8 = FilePath(__file__).resolve().parents[1] / "examples" / "figure8.json"
FIG2 = FIGURE8.with_name("fig2.json")


@pytest.fixture(scope="module")
def mesh() -> DogMesh:
    return dog_mesh(dog_skeleton())


@pytest.fixture(scope="module")
def anim() -> Animation:
    return synthetic_animation(60)


def test_contract_shapes_and_dtypes(mesh: DogMesh) -> None:
    V = mesh.n_vertices
    assert 10_000 <= mesh.n_triangles <= 45_000
    for name, shape, dtype in [
        ("positions", (V, 3), np.float32),
        ("normals", (V, 3), np.float32),
        ("colors", (V, 3), np.float32),
        ("joints", (V, 4), np.uint16),
        ("weights", (V, 4), np.float32),
        ("part", (V,), np.uint8),
        ("shell", (V,), np.uint8),
    ]:
        a = getattr(mesh, name)
        assert a.shape == shape and a.dtype == dtype, name
    assert mesh.indices.dtype == np.uint32 and mesh.indices.shape[1] == 3
    assert mesh.indices.max() < V
    assert np.all((mesh.colors >= 0) & (mesh.colors <= 1))
    np.testing.assert_allclose(np.linalg.norm(mesh.normals, axis=1), 1.0, atol=1e-6)


def test_weights_normalised_and_distinct(mesh: DogMesh) -> None:
    J = len(dog_skeleton())
    w, j = mesh.weights, mesh.joints
    assert np.all(w >= 0)
    assert np.abs(w.sum(axis=1, dtype=np.float32) - 1).max() < 1e-6
    assert j.max() < J
    assert np.all(j[w == 0] == 0)
    # no joint twice in one vertex with non-zero weight
    for a in range(4):
        for b in range(a + 1, 4):
            assert not np.any((j[:, a] == j[:, b]) & (w[:, a] > 0) & (w[:, b] > 0))
    # smooth weights: many vertices blend two or more joints, no leg takes another's
    assert np.mean((w > 0).sum(axis=1) >= 2) > 0.2
    sk = dog_skeleton()
    for leg in LEGS:
        sel = mesh.part == mesh.part_names.index(f"{leg}_paw")
        others = [sk.index(n) for n in sk.names if n[:2] in LEGS and n[:2] != leg]
        assert not np.isin(j[sel][w[sel] > 0], others).any(), leg


def _components(mesh: DogMesh, faces: np.ndarray) -> int:
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    V = mesh.n_vertices
    used = np.unique(faces)
    e = np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]]])
    A = coo_matrix((np.ones(len(e)), (e[:, 0], e[:, 1])), shape=(V, V))
    _, label = connected_components(A, directed=False)
    return len(np.unique(label[used]))


def test_one_body_two_ears_two_eyes_each_closed_and_outward(mesh: DogMesh) -> None:
    """The body is one connected watertight surface; the drop ears and the eyes are four
    more."""
    tri_shell = mesh.shell[mesh.indices[:, 0]]
    assert sorted(np.unique(mesh.shell).tolist()) == [0, 1, 2, 3, 4]
    for i in range(5):
        f = mesh.indices[tri_shell == i].astype(np.int64)
        assert np.all(mesh.shell[f] == i)
        assert _components(mesh, f) == 1, i
        # watertight and manifold: every directed edge appears once, its reverse once
        e = np.concatenate([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]])
        fwd = {tuple(x) for x in e.tolist()}
        assert len(fwd) == len(e), i
        assert all((b, a) in fwd for a, b in fwd), i
        p = mesh.positions.astype(float)[f]
        vol = np.einsum("ij,ij->i", p[:, 0], np.cross(p[:, 1], p[:, 2])).sum() / 6
        assert vol > 0, i
    body = mesh.indices[tri_shell == 0].astype(np.int64)
    p = mesh.positions.astype(float)
    vol = np.einsum("ij,ij->i", p[body[:, 0]], np.cross(p[body[:, 1]], p[body[:, 2]])).sum() / 6
    assert 0.02 < vol < 0.05  # m^3: a 30 kg dog of density about 1
    # the vertex normals point out of the surface they sit on
    fn = np.cross(p[body[:, 1]] - p[body[:, 0]], p[body[:, 2]] - p[body[:, 0]])
    assert np.mean(np.einsum("ij,ij->i", fn, mesh.normals[body[:, 0]]) > 0) > 0.99


def test_no_degenerate_triangles(mesh: DogMesh) -> None:
    f = mesh.indices.astype(np.int64)
    assert np.all((f[:, 0] != f[:, 1]) & (f[:, 1] != f[:, 2]) & (f[:, 2] != f[:, 0]))
    p = mesh.positions.astype(float)[f]
    area = 0.5 * np.linalg.norm(np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0]), axis=1)
    assert area.min() > 1e-10  # m^2
    edges = np.linalg.norm(p - np.roll(p, 1, axis=1), axis=2)
    assert edges.max() < 0.03  # no stray long triangles


def test_looks_like_a_dog(mesh: DogMesh) -> None:
    """Anatomy measured on the rest mesh: deep chest, tucked waist, head forward and up,
    a hanging tail, paws standing on their soles, dark nose and pads."""
    sk = dog_skeleton()
    rest = sk.rest_positions
    p = mesh.positions.astype(float)
    body = p[mesh.shell == 0]

    def depth(x: float) -> tuple[float, float]:
        """Bottom and top of the body's mid-line section at x (the legs are off it)."""
        sel = (np.abs(body[:, 0] - x) < 0.01) & (np.abs(body[:, 1]) < 0.012)
        return float(body[sel, 2].min()), float(body[sel, 2].max())

    chest, waist = depth(0.16), depth(-0.06)
    assert chest[1] - chest[0] > 0.26 and waist[1] - waist[0] < 0.2
    assert chest[0] < waist[0] - 0.08  # tucked up behind a deep chest

    def width(x: float, z: float) -> float:
        sel = (np.abs(body[:, 0] - x) < 0.01) & (np.abs(body[:, 2] - z) < 0.01)
        return float(np.ptp(body[sel, 1]))

    # muscled thighs: wider over the hips than the loin
    assert width(-0.29, 0.33) > width(-0.06, 0.46) + 0.02
    part = mesh.part
    head = p[part == mesh.part_names.index("head")]
    trunk = p[part == mesh.part_names.index("trunk")]
    assert head[:, 0].max() > trunk[:, 0].max() + 0.25
    assert head[:, 2].max() > trunk[:, 2].max() + 0.1
    tail = p[part == mesh.part_names.index("tail")]
    base = rest[sk.index("tail1")]
    tip = tail[np.argmin(tail[:, 0])]
    assert tip[2] < base[2] - 0.12  # the tail hangs
    assert tail[:, 0].min() < trunk[:, 0].min() - 0.1
    for side in ("L", "R"):
        ear = p[part == mesh.part_names.index(f"ear_{side}")]
        assert ear[:, 2].min() < rest[sk.index("head"), 2] - 0.02  # the ears hang
    for leg in LEGS:
        j = sk.index(f"{leg}_paw")
        sel = part == mesh.part_names.index(f"{leg}_paw")
        # the sole sits at the paw joint's height (the ground contact point)
        assert abs(p[sel, 2].min() - rest[j, 2]) < 1e-4
        near = np.linalg.norm(p[:, :2] - rest[j, :2], axis=1) < 0.08
        assert abs(p[near, 2].min() - rest[j, 2]) < 1e-4
    # the pasterns are slender, the forearms thicker
    fore = p[(part == mesh.part_names.index("LF_leg")) & (p[:, 1] > 0)]

    def leg_width(z: float) -> float:
        sel = np.abs(fore[:, 2] - z) < 0.006
        return float(np.ptp(fore[sel, 0]))

    w = rest[sk.index("LF_metacarpus"), 2]
    e = rest[sk.index("LF_radius"), 2]
    assert leg_width(w - 0.03) < 0.05 < leg_width(e - 0.03)
    lum = mesh.colors.sum(axis=1)
    nose = lum[part == mesh.part_names.index("nose")].mean()
    coat = np.median(lum[part == mesh.part_names.index("trunk")])
    soles = np.zeros(mesh.n_vertices, bool)
    for leg in LEGS:
        soles |= (part == mesh.part_names.index(f"{leg}_paw")) & (
            p[:, 2] < rest[sk.index(f"{leg}_paw"), 2] + 1e-4
        )
    assert nose < 0.3 * coat and lum[soles].mean() < 0.4 * coat


def test_ears_and_nose_ride_on_the_head(mesh: DogMesh) -> None:
    head = dog_skeleton().index("head")
    for name in ("ear_L", "ear_R", "eye_L", "eye_R", "nose"):
        sel = mesh.part == mesh.part_names.index(name)
        assert np.all(mesh.joints[sel, 0] == head) and np.all(mesh.weights[sel, 0] == 1), name


def test_built_once_per_skeleton_shape() -> None:
    a, b = dog_mesh(dog_skeleton(1.0)), dog_mesh(dog_skeleton(2.0))
    np.testing.assert_allclose(b.positions, 2.0 * a.positions, rtol=1e-6)
    assert _unit_mesh.cache_info().hits >= 1


def test_size_scales_the_mesh(mesh: DogMesh) -> None:
    small = dog_mesh(dog_skeleton(0.5))
    np.testing.assert_allclose(small.positions, 0.5 * mesh.positions, atol=1e-6)
    np.testing.assert_array_equal(small.indices, mesh.indices)


def test_rest_pose_skins_to_rest(mesh: DogMesh, anim: Animation) -> None:
    """Identity rotations with the root at the origin give back the rest mesh."""
    F = 2
    still = dataclasses.replace(
        anim,
        time=anim.time[:F],
        root_position=np.zeros((F, 3)),
        joint_rotation=np.tile(np.float32([0, 0, 0, 1]), (F, len(anim.skeleton), 1)),
    )
    got = skin_vertices(mesh, still, [0, 1])
    np.testing.assert_allclose(got, np.broadcast_to(mesh.positions, got.shape), atol=1e-6)


def test_rigid_parts_follow_their_joint(mesh: DogMesh, anim: Animation) -> None:
    frames = np.arange(0, anim.n_frames, 7)
    posed = skin_vertices(mesh, anim, frames).astype(float)
    assert posed.shape == (len(frames), mesh.n_vertices, 3)
    sk = anim.skeleton
    R = anim.world_matrices[frames]
    P = anim.joint_position[frames]
    for name, joint in [("nose", "head"), ("ear_L", "head"), ("ear_R", "head")]:
        sel = mesh.part == mesh.part_names.index(name)
        j = sk.index(joint)
        local = mesh.positions[sel] - sk.rest_positions[j]
        want = np.einsum("fab,vb->fva", R[:, j], local) + P[:, j, None]
        np.testing.assert_allclose(posed[:, sel], want, atol=1e-5)


@pytest.fixture(scope="module")
def gaits() -> list[Animation]:
    """A trot and a gallop around the figure eight's 2 m circles (tight turns, lean)."""
    graph = load_path_graph(FIGURE8)
    return [
        walk(graph, speed=2.2, gait="trot", fps=20.0, laps=0.5, ease_arcs=True),
        walk(graph, speed=5.0, fps=20.0, laps=0.5, ease_arcs=True),
    ]


def test_bending_neither_tears_nor_collapses(mesh: DogMesh, gaits: list[Animation]) -> None:
    """At a trot and a gallop through tight turns the skin stretches smoothly: edges keep a
    sane length (a few in the armpits stretch most) and triangles keep their area."""
    rest = mesh.positions.astype(float)
    f = mesh.indices.astype(np.int64)
    e = np.concatenate([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]])
    L0 = np.linalg.norm(rest[e[:, 0]] - rest[e[:, 1]], axis=1)

    def area(x: np.ndarray) -> np.ndarray:
        t = x[..., f, :]
        d1 = t[..., 1, :] - t[..., 0, :]
        d2 = t[..., 2, :] - t[..., 0, :]
        return np.linalg.norm(np.cross(d1, d2), axis=-1)

    a0 = area(rest)
    big = a0 > np.percentile(a0, 5)
    for anim in gaits:
        frames = np.arange(0, anim.n_frames, 3)
        posed = skin_vertices(mesh, anim, frames).astype(float)
        L = np.linalg.norm(posed[:, e[:, 0]] - posed[:, e[:, 1]], axis=2)
        worst = (L / L0).max(axis=0)
        assert np.percentile(worst, 99.9) < 3.5 and worst.max() < 6.0
        # creases fold behind the bending joints, but the skin does not collapse
        assert np.percentile((L / L0).min(axis=0), 1) > 0.25
        shrink = (area(posed)[:, big] / a0[big]).min(axis=0)
        assert np.percentile(shrink, 1) > 0.1


def test_the_tail_hangs_and_wags_behind(gaits: list[Animation]) -> None:
    """In the pelvis frame the tail (base to last joint) hangs below its base in every
    frame, wags from side to side, and never sticks out sideways, even in tight turns
    (a trot round Fig. 2, down to its 1 m arc: with a tail that trailed the path 0.12 s
    a joint behind it swung out 25 degrees and more after the turns)."""
    lap = walk(load_path_graph(FIG2), speed=2.0, gait="trot", fps=20.0, ease_arcs=True)
    for anim in [*gaits, lap]:
        sk = anim.skeleton
        pelvis, t1, t4 = sk.index("pelvis"), sk.index("tail1"), sk.index("tail4")
        R = anim.world_matrices[:, pelvis]
        P = anim.joint_position
        d = np.einsum("fji,fj->fi", R, P[:, t4] - P[:, t1])
        assert np.all(d[:, 2] < -0.05 * sk.size)
        side = np.degrees(np.arctan2(d[:, 1], -d[:, 0]))
        assert np.abs(side).max() < 22.0 and np.ptp(side) > 8.0


def test_skin_normals_are_rotated_rest_normals(mesh: DogMesh, anim: Animation) -> None:
    n = skin_normals(mesh, anim, [3])
    np.testing.assert_allclose(np.linalg.norm(n, axis=-1), 1.0, atol=1e-5)
    sel = mesh.part == mesh.part_names.index("nose")
    R = anim.world_matrices[3, anim.skeleton.index("head")]
    np.testing.assert_allclose(n[0, sel], mesh.normals[sel] @ R.T, atol=1e-5)
