"""Rigs built in Blender, driven by quadwalk, checked by Blender's own evaluation.

The rigs (tests/blender_scripts/build_rig.py): Rigify's wolf meta-rig with
Rigify names, Rigify's horse meta-rig renamed to ``_l``/``_r`` and a
dachshund built bone by bone with ``Left``/``Right`` names, each skinned to a
metaball mesh with Blender's automatic weights and exported by Blender's glTF
exporter; and the wolf without its right foreleg.
"""

from __future__ import annotations

import json
from pathlib import Path as FilePath

import numpy as np
import pytest
from scipy.spatial import cKDTree

from blender_tools import RIG_KINDS, BuiltRig, build_rig, evaluate_glb, require_bpy
from gltf_tools import ensure_node_modules, run_node


@pytest.fixture(scope="session")
def rigs(tmp_path_factory: pytest.TempPathFactory) -> dict[str, BuiltRig]:
    require_bpy()
    d = tmp_path_factory.mktemp("rigs")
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
    assert "front_thigh.R" not in rigs["wolf-three-legs"].names
    assert "front_thigh.L" in rigs["wolf-three-legs"].names


@pytest.mark.parametrize("kind", ["wolf", "horse", "dachshund"])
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
