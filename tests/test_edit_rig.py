"""The editor walks a user's rig: ``POST /api/rig`` uploads a .glb, ``/api/walk`` with
``"rig": id`` answers it back walking; refusals in one line, the guard kept."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from fastapi.testclient import TestClient

from edit_tools import LOCAL, fig2, local_client
from gltf_tools import ensure_node_modules, run_node
from quadwalk.edit.limits import ServerLimits
from quadwalk.edit.server import shutdown_app
from quadwalk.rig import drive, find_chains, read_rig
from rig_fixtures import build_rig, cat_bones
from test_rig import file_fk

GLB_TYPE = {"Content-Type": "model/gltf-binary"}


@pytest.fixture(scope="module")
def cat(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return build_rig(tmp_path_factory.mktemp("edit_rig") / "cat.glb", cat_bones())


@pytest.fixture(scope="module")
def client() -> TestClient:
    return local_client()


@pytest.fixture(scope="module")
def uploaded(client: TestClient, cat: Path) -> dict:
    r = client.post("/api/rig?name=cat.glb", content=cat.read_bytes(), headers=GLB_TYPE)
    assert r.status_code == 200, r.text
    return r.json()


def upload(client: TestClient, data: bytes, name: str = "x.glb", **headers: str):
    h = GLB_TYPE | {k.replace("_", "-"): v for k, v in headers.items()}
    return client.post(f"/api/rig?name={name}", content=data, headers=h)


def walk(client: TestClient, **body: object):
    return client.post("/api/walk", json={"graph": fig2()} | body)


def test_upload_answers_bones_chains_and_the_rigs_limits(uploaded: dict, cat: Path) -> None:
    rig = read_rig(cat)
    assert uploaded["name"] == "cat.glb"
    assert uploaded["bones"] == len(rig) == len(cat_bones())
    assert uploaded["root"] == "pelvis"
    chains = uploaded["chains"]
    assert chains["LH"] == ["L_thigh", "L_shin", "L_metatarsus", "L_hind_paw"]
    assert chains["RF"][-1] == "R_front_paw" and chains["tail"] == ["tail1", "tail2", "tail3"]
    assert abs(uploaded["hip_height"] - 0.24) < 0.02
    fastest = uploaded["limits"]["max_speed"]
    # A cat (hip 0.24 m) walks at most ~1 m/s; it trots faster than it walks.
    assert 0.6 < fastest["walk"] < 1.5 and fastest["trot"] > fastest["walk"]
    turn = uploaded["limits"]["min_turning_radius"]
    assert turn["gait"] == "walk" and 0 < turn["radius"] < 1.0
    assert abs(turn["speed"] - fastest["walk"] / 2) < 1e-3


def test_walk_answers_the_users_file_walking_valid_for_the_validator(
    client: TestClient, uploaded: dict, cat: Path, tmp_path: Path
) -> None:
    r = walk(client, rig=uploaded["rig"], speed=0.45, gait="walk")
    assert r.status_code == 200, r.text
    assert r.headers["content-type"] == "model/gltf-binary"
    info = json.loads(r.headers["X-Quadwalk-Check"])
    assert info["rig"]["name"] == "cat.glb" and info["report"] is None
    assert info["gaits"] == [[0.0, "walk"]] and info["fps"] == 30.0
    out = tmp_path / "cat_walk.glb"
    out.write_bytes(r.content)
    ensure_node_modules()
    report = run_node("validate.mjs", str(out))
    assert report["issues"]["numErrors"] == 0, json.dumps(report["issues"]["messages"][:10])
    assert report["info"]["animationCount"] == 1
    src, got = (json.loads(_json_chunk(p)) for p in (cat, out))
    assert got["nodes"] == src["nodes"] and got["skins"] == src["skins"]  # the user's nodes
    (clip,) = got["animations"]
    assert clip["name"] == "quadwalk"
    # The file alone puts the cat's paws where the rig's own drive puts them.
    rig = read_rig(cat)
    chains = find_chains(rig)
    motion = drive(rig, chains, _fig2_graph(), speed=0.45, gait="walk", fps=30)
    assert info["frames"] == len(motion.time)
    names, P = file_fk(out)
    feet = [names.index(rig.names[leg.foot]) for leg in chains.legs]
    assert np.abs(P[:, feet] - motion.foot_target).max() < 1e-3
    assert np.ptp(P[:, names.index("pelvis"), 0]) > 3.0  # it walks the loop (fig2 is ~8 m)


def test_walk_refuses_what_the_rig_cannot_do_with_its_own_limit(
    client: TestClient, uploaded: dict
) -> None:
    fastest = uploaded["limits"]["max_speed"]["walk"]
    r = walk(client, rig=uploaded["rig"], speed=round(1.3 * fastest, 2), gait="walk")
    assert r.status_code == 400
    msg = r.json()["error"]
    assert "\n" not in msg and "cat.glb (hip height" in msg
    assert f"its fastest walk is {fastest:.3g} m/s" in msg
    assert "quadwalk-edit-" not in msg  # never the server's own copy of the file
    r = walk(client, rig=uploaded["rig"], size=2.0)
    assert r.status_code == 400 and r.json()["field"] == "size"
    r = walk(client, rig="0123456789abcdef")
    assert r.status_code == 404 and "upload it again" in r.json()["error"]
    r = walk(client, rig=7)
    assert r.status_code == 400 and r.json()["field"] == "rig"


def test_not_a_rig_is_400_in_one_line(client: TestClient, cat: Path, tmp_path: Path) -> None:
    r = upload(client, b"this is not a glb at all", "notes.txt")
    assert r.status_code == 400
    body = r.json()
    assert body["error"].startswith("notes.txt: not a binary glTF (.glb) file")
    assert body["field"] == "rig"
    r = upload(client, b"glTF" + b"\x02\x00\x00\x00" + b"\xff" * 40, "broken.glb")
    assert r.status_code == 400
    msg = r.json()["error"]
    assert msg.startswith("broken.glb: not a readable glTF file") and "\n" not in msg
    assert "quadwalk-edit-" not in msg
    r = upload(client, b"", "empty.glb")
    assert r.status_code == 400 and "empty upload" in r.json()["error"]
    # A glTF without a skin: quadwalk.rig's own message.
    import pygltflib

    bare = pygltflib.GLTF2(scenes=[pygltflib.Scene(nodes=[0])], nodes=[pygltflib.Node(name="n")])
    r = upload(client, b"".join(bare.save_to_bytes()), "bare.glb")
    assert r.status_code == 400
    assert r.json()["error"] == "bare.glb: the file has no skin (a rigged, skinned mesh is needed)"


def test_a_missing_leg_is_400_naming_the_leg(client: TestClient, tmp_path: Path) -> None:
    hind = ("L_thigh", "L_shin", "L_metatarsus", "L_hind_paw")
    src = build_rig(tmp_path / "three.glb", [b for b in cat_bones() if b[0] not in hind])
    app = client.app
    before = sorted(p.name for p in (app.state.folder_path / "rigs").glob("*"))
    r = upload(client, src.read_bytes(), "three.glb")
    assert r.status_code == 400
    msg = r.json()["error"]
    assert "\n" not in msg
    assert msg.startswith("three.glb: cannot find the left hind leg (LH); bones seen: pelvis,")
    # Nothing of the refused upload is kept.
    assert sorted(p.name for p in (app.state.folder_path / "rigs").glob("*")) == before


def test_too_big_is_413_before_reading_it(cat: Path) -> None:
    data = cat.read_bytes()
    c = local_client(limits=ServerLimits(max_rig_bytes=len(data) - 1))
    r = upload(c, data)
    assert r.status_code == 413
    assert r.json()["error"] == (
        f"request body too large ({len(data)} bytes; the limit is {len(data) - 1} bytes)"
    )

    def chunks():  # no Content-Length: the stream is counted as it comes
        yield data[:1000]
        yield data[1000:]

    r = c.post("/api/rig", content=chunks(), headers=GLB_TYPE)
    assert r.status_code == 413 and "the limit is" in r.json()["error"]


def test_few_rigs_kept_oldest_evicted_all_removed_at_shutdown(cat: Path) -> None:
    c = local_client(limits=ServerLimits(max_rigs=2))
    ids = []
    for k in range(3):
        r = upload(c, cat.read_bytes(), f"cat{k}.glb")
        assert r.status_code == 200, r.text
        ids.append(r.json()["rig"])
    folder = c.app.state.folder_path / "rigs"
    assert sorted(p.stem for p in folder.glob("*.glb")) == sorted(ids[1:])
    assert walk(c, rig=ids[0]).status_code == 404
    r = walk(c, rig=ids[2], speed=0.4, gait="walk")
    assert r.status_code == 200 and r.content[:4] == b"glTF"
    assert sorted(p.stem for p in folder.glob("*")) == sorted(ids[1:])  # no walk left behind
    # Evicted while its walk was being planned (its file gone under it): 404, not a 500.
    (folder / f"{ids[1]}.glb").unlink()
    r = walk(c, rig=ids[1], speed=0.4, gait="walk")
    assert r.status_code == 404 and "replaced by newer uploads" in r.json()["error"]
    shutdown_app(c.app)
    assert not c.app.state.folder_path.exists()


def test_the_guard_keeps_foreign_pages_from_uploading(client: TestClient, cat: Path) -> None:
    data = cat.read_bytes()
    # What a foreign page can send without a preflight (no-cors): text/plain (or a form),
    # and the browser adds its Origin and Sec-Fetch-Site.
    for ctype in ("text/plain", "multipart/form-data; boundary=x", "application/json"):
        r = client.post("/api/rig", content=data, headers={"Content-Type": ctype})
        assert r.status_code == 415, ctype
        assert "model/gltf-binary or application/octet-stream" in r.json()["error"]
    r = upload(client, data, Origin="http://evil.example")
    assert r.status_code == 403 and "cross-origin" in r.json()["error"]
    r = upload(client, data, Content_Type="text/plain", Origin="http://evil.example")
    assert r.status_code == 403
    r = upload(client, data, Sec_Fetch_Site="cross-site")
    assert r.status_code == 403
    r = upload(client, data, Host="evil.example")
    assert r.status_code == 403 and "Host 'evil.example' is not allowed" in r.json()["error"]
    # The editor's own page may, with either binary type.
    for ctype in ("model/gltf-binary", "application/octet-stream"):
        ok = upload(client, data, Content_Type=ctype, Origin=LOCAL, Sec_Fetch_Site="same-origin")
        assert ok.status_code == 200, ok.text
    # The JSON endpoints still refuse a binary body.
    r = client.post("/api/walk", content=b"{}", headers=GLB_TYPE)
    assert r.status_code == 415 and "application/json" in r.json()["error"]


def test_token_needed_for_upload(cat: Path) -> None:
    from quadwalk.edit.guard import AccessPolicy

    c = local_client(policy=AccessPolicy(token="s3cret"))
    assert upload(c, cat.read_bytes()).status_code == 403
    r = upload(c, cat.read_bytes(), Authorization="token s3cret")
    assert r.status_code == 200 and r.json()["bones"] == len(cat_bones())


def test_openapi_documents_the_upload(client: TestClient) -> None:
    spec = client.get("/openapi.json").json()
    op = spec["paths"]["/api/rig"]["post"]
    assert set(op["requestBody"]["content"]) == {"model/gltf-binary", "application/octet-stream"}
    assert {"200", "400", "403", "413", "415"} <= set(op["responses"])
    assert op["responses"]["200"]["content"]["application/json"]["schema"]["$ref"].endswith(
        "RigInfo"
    )
    walk_body = spec["paths"]["/api/walk"]["post"]["requestBody"]["content"]["application/json"]
    assert walk_body["schema"]["$ref"].endswith("RigWalkRequest")
    assert "rig" in spec["components"]["schemas"]["RigWalkRequest"]["properties"]


def _json_chunk(file: Path) -> bytes:
    data = file.read_bytes()
    n = int.from_bytes(data[12:16], "little")
    return data[20 : 20 + n]


def _fig2_graph():
    from quadwalk.path import path_graph_from_dict

    return path_graph_from_dict(fig2())
