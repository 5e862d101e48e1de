"""The procedural dog mesh and its linear blend skinning."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from anim_fixtures import synthetic_animation
from quadwalk.animation import Animation
from quadwalk.body.skeleton import LEGS, dog_skeleton
from quadwalk.export.mesh import DogMesh, dog_mesh, skin_normals, skin_vertices


@pytest.fixture(scope="module")
def mesh() -> DogMesh:
    return dog_mesh(dog_skeleton())


@pytest.fixture(scope="module")
def anim() -> Animation:
    return synthetic_animation(60)


def test_contract_shapes_and_dtypes(mesh: DogMesh) -> None:
    V = mesh.n_vertices
    assert 10_000 <= mesh.n_triangles <= 30_000
    for name, shape, dtype in [
        ("positions", (V, 3), np.float32),
        ("normals", (V, 3), np.float32),
        ("colors", (V, 3), np.float32),
        ("joints", (V, 4), np.uint16),
        ("weights", (V, 4), np.float32),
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


def test_every_part_closed_and_outward(mesh: DogMesh) -> None:
    tri_part = mesh.part[mesh.indices[:, 0]]
    for i, name in enumerate(mesh.part_names):
        f = mesh.indices[tri_part == i].astype(np.int64)
        assert np.all(mesh.part[f] == i)
        # watertight: every directed edge appears once, its reverse once
        e = np.concatenate([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]])
        fwd = {tuple(x) for x in e.tolist()}
        assert len(fwd) == len(e), name
        assert all((b, a) in fwd for a, b in fwd), name
        p = mesh.positions.astype(float)[f]
        vol = np.einsum("ij,ij->i", p[:, 0], np.cross(p[:, 1], p[:, 2])).sum() / 6
        assert vol > 0, name
        v = np.unique(f)
        c = mesh.positions[v].mean(axis=0)
        out = np.einsum("ij,ij->i", mesh.normals[v], mesh.positions[v] - c)
        assert np.mean(out > 0) > 0.9, name


def test_looks_like_a_dog(mesh: DogMesh) -> None:
    """Coarse anatomy: chest deeper than the belly, head forward and up, tail behind."""
    sk = dog_skeleton()
    p = mesh.positions
    trunk = p[mesh.part == mesh.part_names.index("trunk")]

    def bottom(x: float) -> float:
        sel = np.abs(trunk[:, 0] - x) < 0.02
        return float(trunk[sel, 2].min())

    assert bottom(0.2) < bottom(-0.1) - 0.05  # tucked-up belly behind a deep chest
    head = p[mesh.part == mesh.part_names.index("head")]
    assert head[:, 0].max() > trunk[:, 0].max() + 0.2
    assert head[:, 2].max() > trunk[:, 2].max() + 0.1
    tail = p[mesh.part == mesh.part_names.index("tail")]
    assert tail[:, 0].min() < trunk[:, 0].min() - 0.2
    nose = mesh.colors[mesh.part == mesh.part_names.index("nose")].mean(axis=0)
    coat = mesh.colors[mesh.part == mesh.part_names.index("trunk")].mean(axis=0)
    paw = mesh.colors[mesh.part == mesh.part_names.index("LF_paw")].mean(axis=0)
    assert nose.sum() < paw.sum() < coat.sum()
    for leg in LEGS:
        j = sk.index(f"{leg}_paw")
        sel = mesh.part == mesh.part_names.index(f"{leg}_paw")
        # the sole sits at the paw joint's height, the paw rides on the paw joint alone
        assert abs(p[sel, 2].min() - sk.rest_positions[j, 2]) < 1e-3
        assert np.all(mesh.joints[sel, 0] == j) and np.all(mesh.weights[sel, 0] == 1)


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
    for name, joint in [("nose", "head"), ("LH_paw", "LH_paw"), ("RF_paw", "RF_paw")]:
        sel = mesh.part == mesh.part_names.index(name)
        j = sk.index(joint)
        local = mesh.positions[sel] - sk.rest_positions[j]
        want = np.einsum("fab,vb->fva", R[:, j], local) + P[:, j, None]
        np.testing.assert_allclose(posed[:, sel], want, atol=1e-5)


def test_bending_neither_tears_nor_collapses(mesh: DogMesh, anim: Animation) -> None:
    """Edges keep a sane length and triangles keep their area under the fixture's motion."""
    frames = np.arange(0, anim.n_frames, 5)
    posed = skin_vertices(mesh, anim, frames).astype(float)
    rest = mesh.positions.astype(float)
    f = mesh.indices.astype(np.int64)
    e = np.concatenate([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]])
    L0 = np.linalg.norm(rest[e[:, 0]] - rest[e[:, 1]], axis=1)
    L = np.linalg.norm(posed[:, e[:, 0]] - posed[:, e[:, 1]], axis=2)
    ratio = L / np.maximum(L0, 1e-9)
    assert ratio.max() < 2.5 and ratio.min() > 0.2

    def area(x: np.ndarray) -> np.ndarray:
        t = x[..., f, :]
        d1 = t[..., 1, :] - t[..., 0, :]
        d2 = t[..., 2, :] - t[..., 0, :]
        return np.linalg.norm(np.cross(d1, d2), axis=-1)

    a0 = area(rest)
    big = a0 > np.percentile(a0, 5)
    assert (area(posed)[:, big] / a0[big]).min() > 0.2


def test_skin_normals_are_rotated_rest_normals(mesh: DogMesh, anim: Animation) -> None:
    n = skin_normals(mesh, anim, [3])
    np.testing.assert_allclose(np.linalg.norm(n, axis=-1), 1.0, atol=1e-5)
    sel = mesh.part == mesh.part_names.index("nose")
    R = anim.world_matrices[3, anim.skeleton.index("head")]
    np.testing.assert_allclose(n[0, sel], mesh.normals[sel] @ R.T, atol=1e-5)
