"""Rigs built in Blender, driven by quadwalk, checked by Blender's own evaluation.

The rigs (tests/blender_scripts/build_rig.py): Rigify's wolf meta-rig with
Rigify names, Rigify's horse meta-rig renamed to ``_l``/``_r``, a dachshund
built bone by bone with ``Left``/``Right`` names and the same dachshund with
Blender's default names (``Bone.007``: its chains come from its shape), each
skinned to a metaball mesh with Blender's automatic weights and exported by
Blender's glTF exporter; and the wolf without its right foreleg.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path as FilePath

import numpy as np
import pytest
from scipy.spatial import cKDTree

from blender_tools import (
    RIG_KINDS,
    ROOT,
    BuiltRig,
    Evaluated,
    build_rig,
    evaluate_glb,
    require_bpy,
    session_rig_dir,
)
from gltf_tools import ensure_node_modules, run_node
from quadwalk.animation import Animation, load_animation
from quadwalk.cli import main
from quadwalk.path import build_path, load_path_graph
from quadwalk.rig import find_chains, read_rig


@pytest.fixture(scope="session")
def rigs(tmp_path_factory: pytest.TempPathFactory) -> dict[str, BuiltRig]:
    require_bpy()
    d = session_rig_dir(tmp_path_factory)
    return {k: build_rig(k, d) for k in RIG_KINDS}


@pytest.fixture(scope="session")
def node_modules() -> FilePath:
    return ensure_node_modules()


def test_the_rigs_differ_in_proportions_and_names(rigs: dict[str, BuiltRig]) -> None:
    wolf, horse = rigs["wolf"], rigs["horse"]
    assert {"thigh.L", "shin.L", "foot.L", "toe.L", "front_thigh.R", "spine.004"} <= set(wolf.names)
    assert {"thigh_l", "lower_leg_l", "hind_foot_l", "r_hoof_l", "upper_arm_r", "forearm_r"} <= set(
        horse.names
    )
    assert not any(n.endswith((".L", ".R")) for n in horse.names)
    assert 0.7 < wolf.height < 1.1 and 1.8 < horse.height < 2.3
    # leg length over hip height: the horse stands on longer legs (hoof tip to hip joint)
    wolf_leg = wolf.heads[wolf.names.index("thigh.L")][2]
    horse_leg = horse.heads[horse.names.index("thigh_l")][2]
    assert horse_leg / wolf_leg > 1.7
    dachshund = rigs["dachshund"]
    assert {"LeftUpLeg", "RightToeBase", "LeftForeArm", "RightHand", "Tail2"} <= set(
        dachshund.names
    )
    assert dachshund.height < 0.5 < wolf.height
    # long and low: hip to shoulder over hip height
    hip, shoulder = (dachshund.heads[dachshund.names.index(n)] for n in ("LeftUpLeg", "LeftArm"))
    wolf_hip, wolf_shoulder = (
        wolf.heads[wolf.names.index(n)] for n in ("thigh.L", "front_thigh.L")
    )
    assert abs(hip - shoulder)[1] / hip[2] > 1.5 > abs(wolf_hip - wolf_shoulder)[1] / wolf_hip[2]
    # the same dachshund with Blender's default names, which say nothing
    anonymous = rigs["bones"]
    assert all(n == "Bone" or n.startswith("Bone.") for n in anonymous.names)
    np.testing.assert_allclose(anonymous.heads, dachshund.heads)
    assert "front_thigh.R" not in rigs["wolf-three-legs"].names
    assert "front_thigh.L" in rigs["wolf-three-legs"].names


@pytest.mark.parametrize("kind", ["wolf", "horse", "dachshund", "bones"])
def test_blender_reads_the_exported_rig_back_unchanged(
    rigs: dict[str, BuiltRig], kind: str, tmp_path: FilePath
) -> None:
    rig = rigs[kind]
    ev = evaluate_glb(rig.glb, tmp_path / "rest.npz", 30.0)
    assert ev.names == list(rig.names)
    assert len(ev["actions"]) == 0
    heads = ev["rest_world"][:, :3, 3]
    np.testing.assert_allclose(heads, rig.heads, atol=1e-5)
    # the skin: same vertices (the importer may order them differently), same triangles
    a, b = ev["mesh_rest"], rig.mesh_vertices
    assert len(a) == len(b) > 1000
    assert cKDTree(b).query(a)[0].max() < 1e-5 and cKDTree(a).query(b)[0].max() < 1e-5
    assert int(ev["mesh_faces"].sum()) == rig.mesh_triangles


@pytest.mark.parametrize("kind", RIG_KINDS)
def test_khronos_validator_accepts_the_test_rigs(
    rigs: dict[str, BuiltRig], kind: str, node_modules: FilePath
) -> None:
    report = run_node("validate.mjs", str(rigs[kind].glb))
    assert report["issues"]["numErrors"] == 0, json.dumps(report["issues"]["messages"][:10])
    assert report["info"]["hasSkins"] and report["info"]["animationCount"] == 0


# --- the rigs driven round Fig. 2 (arcs and lines), read back by Blender -------------------

FIG2 = ROOT / "examples" / "fig2.json"
FPS, LAPS = 30.0, 0.3
#: Speed per rig, m/s: each under its own fastest walk (rigs plan for their proportions).
SPEED = {"wolf": 0.6, "horse": 0.5, "dachshund": 0.5, "bones": 0.5}
#: Every how many frames Blender's skinned mesh is read back.
MESH_STEP = 3


@dataclass(frozen=True)
class Driven:
    """A rig walked by ``quadwalk walk --rig`` and its output evaluated in Blender.

    ``feet`` and ``tops`` are the leg chains' last and first bones (LF RF LH RH);
    ``anim`` is the same walk written as .npz. Blender's world is quadwalk's, the
    path graph's own (x, y): no turn by the way the rig faces (the wolf, -Y).
    """

    built: BuiltRig
    glb: FilePath
    ev: Evaluated
    anim: Animation
    feet: tuple[str, ...]
    tops: tuple[str, ...]
    seconds: float


@pytest.fixture(scope="session")
def driven(rigs: dict[str, BuiltRig], tmp_path_factory: pytest.TempPathFactory) -> dict:
    out = {}
    for kind, speed in SPEED.items():
        d = tmp_path_factory.mktemp(f"driven-{kind}")
        rig = rigs[kind]
        t0 = time.perf_counter()
        for suffix in ("glb", "npz"):
            args = ["walk", str(FIG2), "--rig", str(rig.glb), "-o", str(d / f"out.{suffix}")]
            opts = ["--speed", str(speed), "--gait", "walk", "--fps", str(FPS), "--laps", str(LAPS)]
            assert main(args + opts) == 0
        seconds = time.perf_counter() - t0
        qrig = read_rig(rig.glb)
        chains = find_chains(qrig)
        feet = tuple(qrig.names[leg.foot] for leg in chains.legs)
        tops = tuple(qrig.names[leg.top] for leg in chains.legs)
        anim = load_animation(d / "out.npz")
        # the skinned mesh as Blender deforms it, every MESH_STEP-th frame
        ev = evaluate_glb(
            d / "out.glb", d / "ev.npz", FPS, feet, tuple(range(0, anim.n_frames, MESH_STEP))
        )
        out[kind] = Driven(
            built=rig,
            glb=d / "out.glb",
            ev=ev,
            anim=anim,
            feet=feet,
            tops=tops,
            seconds=seconds,
        )
    return out


def _runs(flags: np.ndarray) -> list[slice]:
    """Maximal runs of True in a (F,) bool array."""
    edges = np.flatnonzero(np.diff(np.concatenate([[0], flags.astype(int), [0]])))
    return [slice(a, b) for a, b in zip(edges[::2], edges[1::2], strict=True)]


@pytest.mark.parametrize("kind", list(SPEED))
def test_stance_feet_do_not_slide_in_blenders_evaluation(driven: dict, kind: str) -> None:
    d: Driven = driven[kind]
    F = len(d.ev["frames"])
    assert d.anim.contact.shape == (F, 4) and F == round(d.anim.time[-1] * FPS) + 1
    worst = 0.0
    for k, foot in enumerate(d.feet):
        p = d.ev.head(foot)  # the contact point: the head of the leg's last bone
        # and the tip of that bone, the toe or hoof on the ground, carried by the bone
        tip = d.ev.carried(foot, d.built.tail_of(foot))
        assert tip[:, 2].min() < 0.01 < p[:, 2].min()  # the tip is the lower
        runs = [r for r in _runs(d.anim.contact[:, k]) if r.stop - r.start >= 2]
        assert len(runs) >= 10, f"{kind} {foot}: {len(runs)} stance phases"
        for r in runs:
            for q in (p, tip):
                worst = max(worst, float(np.linalg.norm(q[r] - q[r][0], axis=1).max()))
        # between stances the foot swings: lifted and carried on
        lift = p[~d.anim.contact[:, k], 2].max() - p[d.anim.contact[:, k], 2].max()
        assert lift > 0.05 * d.built.height
    assert worst <= 1e-3, f"{kind}: a stance foot slides {worst * 1e3:.3f} mm"


@pytest.mark.parametrize("kind", list(SPEED))
def test_the_skin_under_each_foot_stays_planted_in_stance(driven: dict, kind: str) -> None:
    d: Driven = driven[kind]
    rest, posed = d.ev["mesh_rest"], d.ev["mesh_posed"]
    frames = d.ev["mesh_frames"]
    assert len(frames) == len(range(0, d.anim.n_frames, MESH_STEP))
    assert posed.shape[1:] == rest.shape
    # the skin walks: every vertex travels (Blender's armature modifier, not the rest mesh)
    assert np.linalg.norm(posed[-1] - posed[0], axis=1).min() > 1.0
    worst = 0.0
    for k, foot in enumerate(d.feet):
        # the five lowest skin vertices around the toe's (hoof's, paw's) tip at rest
        tip = d.built.tail_of(foot)
        near = np.flatnonzero(np.linalg.norm(rest - tip, axis=1) < 0.03 * d.built.height + 0.01)
        sole = near[np.argsort(rest[near, 2])[:5]]
        assert len(sole) == 5 and rest[sole, 2].max() < 0.05 * d.built.height
        checked = 0
        for r in _runs(d.anim.contact[:, k]):
            i = np.flatnonzero((frames >= r.start) & (frames < r.stop))
            if len(i) >= 2:
                P = posed[i][:, sole]
                worst = max(worst, float(np.linalg.norm(P - P[0], axis=-1).max()))
                checked += 1
        assert checked >= 10
    assert worst <= 1e-3, f"{kind}: the skin under a stance foot slides {worst * 1e3:.3f} mm"


@pytest.mark.parametrize("kind", list(SPEED))
def test_blender_puts_the_feet_where_quadwalk_planned_them(driven: dict, kind: str) -> None:
    d: Driven = driven[kind]
    feet = np.stack([d.ev.head(f) for f in d.feet], axis=1)  # Blender's world as it is
    np.testing.assert_allclose(feet, d.anim.foot_position, atol=1e-4)


@pytest.mark.parametrize("kind", list(SPEED))
def test_the_body_follows_the_path_over_arcs_and_lines(driven: dict, kind: str) -> None:
    d: Driven = driven[kind]
    path = build_path(load_path_graph(FIG2))
    # the body: the mean of the four leg roots (shoulders and hips), brought to the
    # ground along its up axis, which the lean of eq. 5 (the .npz's) tilts into the turn
    # in Blender's world as it is: the path's (x, y) there, whichever way the rig faced
    tops = np.stack([d.ev.head(t) for t in d.tops], axis=1)
    body = tops.mean(axis=1)
    s, _ = path.nearest(body[:, :2])
    h = path.evaluate(s).heading
    left = np.stack([-np.sin(h), np.cos(h)], axis=-1)
    ground = body[:, :2] - (body[:, 2] * np.tan(d.anim.lean))[:, None] * left
    s, dist = path.nearest(ground)
    assert dist.max() < 0.05, f"{kind}: the body strays {dist.max():.3f} m from the path"
    assert dist.mean() < 0.015
    # it walked the distance of the clip, over both arcs and lines
    # (a closed path: the walk may start just before its end and go on over s = 0)
    walked = np.ptp(np.unwrap(s, period=path.total_length))
    assert walked == pytest.approx(SPEED[kind] * d.anim.time[-1], rel=0.05)
    labels = {path.labels[i] for i in np.searchsorted(path.s0, s, side="right") - 1}
    assert any(x.startswith("A") for x in labels) and any(x.startswith("L") for x in labels)
    # and it sets off facing along the path (hips to shoulders), not along its rest facing
    fwd = tops[0, :2, :2].mean(axis=0) - tops[0, 2:, :2].mean(axis=0)
    h0 = float(path.evaluate(s[:1]).heading[0])
    off = np.degrees(np.angle(np.exp(1j * (np.arctan2(fwd[1], fwd[0]) - h0))))
    assert abs(off) < 5.0, f"{kind} sets off {off:.1f} degrees off the path's heading"


@pytest.mark.parametrize("kind", list(SPEED))
def test_meshes_and_bone_names_are_unchanged(driven: dict, kind: str, tmp_path: FilePath) -> None:
    d: Driven = driven[kind]
    before = evaluate_glb(d.built.glb, tmp_path / "in.npz", FPS)
    assert d.ev.names == before.names == list(d.built.names)
    np.testing.assert_array_equal(d.ev["parents"], before["parents"])
    np.testing.assert_array_equal(d.ev["mesh_rest"], before["mesh_rest"])
    np.testing.assert_array_equal(d.ev["mesh_faces"], before["mesh_faces"])
    np.testing.assert_allclose(d.ev["rest_world"], before["rest_world"], atol=1e-6)
    assert list(d.ev["actions"]) == ["quadwalk"]


@pytest.mark.parametrize("kind", list(SPEED))
def test_khronos_validator_accepts_the_driven_files(
    driven: dict, kind: str, node_modules: FilePath
) -> None:
    report = run_node("validate.mjs", str(driven[kind].glb))
    assert report["issues"]["numErrors"] == 0, json.dumps(report["issues"]["messages"][:10])
    assert report["info"]["hasSkins"] and report["info"]["animationCount"] == 1


def test_a_rig_without_a_leg_gets_one_line_and_no_file(
    rigs: dict[str, BuiltRig], tmp_path: FilePath
) -> None:
    out = tmp_path / "out.glb"
    r = subprocess.run(
        [
            sys.executable,
            "-m",
            "quadwalk.cli",
            "walk",
            str(FIG2),
            "--rig",
            str(rigs["wolf-three-legs"].glb),
            "-o",
            str(out),
            "--speed",
            "0.6",
            "--fps",
            "30",
        ],
        capture_output=True,
        text=True,
        check=False,
        timeout=120,
        env={**os.environ, "PYTHONPATH": str(ROOT / "src")},
    )
    assert r.returncode == 2, r.stderr
    err = r.stderr.strip()
    assert err.count("\n") == 0 and err.startswith("quadwalk: error:")
    assert "right fore" in err and "RF" in err and "shoulder.R" in err
    assert list(tmp_path.iterdir()) == []
