"""The editor's HTTP API through Flask's test client: every endpoint, every error."""

from __future__ import annotations

import json
import struct
import subprocess
import sys

import pytest
from flask.testing import FlaskClient

from quadwalk.cli import build_parser, example_file, path_segments_json
from quadwalk.edit.server import (
    DEFAULT_HOST,
    MAX_BODY,
    STATIC,
    create_app,
    load_initial,
    make_server,
    server_url,
)
from quadwalk.errors import InputError
from quadwalk.path import build_path, path_graph_from_dict


def fig2() -> dict:
    return json.loads(example_file("fig2").read_text())


@pytest.fixture(scope="module")
def client() -> FlaskClient:
    return create_app().test_client()


def tight_fig2() -> dict:
    doc = fig2()
    doc["circles"][0]["radius"] = 0.2
    return doc


def far_apart() -> dict:
    circles = [{"center": [0, 0], "radius": 1}, {"center": [1e6, 0], "radius": 1}]
    return {"circles": circles, "tangents": ["external"]}


def error_of(resp, status: int = 400) -> str:
    assert resp.status_code == status, (resp.status_code, resp.data[:300])
    assert resp.mimetype == "application/json"
    msg = resp.get_json()["error"]
    assert isinstance(msg, str) and "\n" not in msg and "Traceback" not in msg
    return msg


# ------------------------------------------------------------------ static page


def test_index_and_static_files(client: FlaskClient) -> None:
    r = client.get("/")
    assert r.status_code == 200 and b'<script type="module" src="/static/app.js">' in r.data
    for name in ("app.js", "style.css", "three/three.module.js", "three/three.core.js",
                 "three/addons/loaders/GLTFLoader.js", "three/addons/controls/OrbitControls.js",
                 "three/addons/utils/BufferGeometryUtils.js",
                 "three/addons/utils/SkeletonUtils.js"):  # fmt: skip
        r = client.get(f"/static/{name}")
        assert r.status_code == 200 and len(r.data) > 1000, name
    assert (STATIC / "three" / "LICENSE").read_text().startswith("The MIT License")
    assert client.get("/static/nope.js").status_code == 404
    assert client.get("/static/../server.py").status_code == 404


def test_vendored_three_imports_resolve() -> None:
    """Every relative import of the vendored modules is shipped (the page works offline)."""
    import re

    for js in (STATIC / "three").rglob("*.js"):
        for spec in re.findall(r"^import[^;]*?from '([^']+)'", js.read_text(), re.M | re.S):
            if spec != "three":
                assert (js.parent / spec).resolve().exists(), (js, spec)


# ------------------------------------------------------------------ examples


def test_examples_list_and_each_example(client: FlaskClient) -> None:
    r = client.get("/api/examples").get_json()
    names = [e["name"] for e in r["examples"]]
    assert names == ["fig2", "figure8", "open"] and r["initial"] == "fig2"
    for n in names:
        doc = client.get(f"/api/example/{n}").get_json()
        assert doc == json.loads(example_file(n).read_text())
    assert "no example named 'nope'" in error_of(client.get("/api/example/nope"), 404)


def test_initial_is_fig2_or_the_file(client: FlaskClient, tmp_path) -> None:
    assert client.get("/api/initial").get_json() == fig2()
    f = tmp_path / "mine.json"
    doc = json.loads(example_file("open").read_text())
    f.write_text(json.dumps(doc))
    c = create_app(load_initial(f)).test_client()
    assert c.get("/api/initial").get_json() == doc
    assert c.get("/api/examples").get_json()["initial"] is None


def test_invalid_initial_file_is_an_input_error(tmp_path) -> None:
    f = tmp_path / "bad.json"
    f.write_text('{"circles": [{"center": [0, 0], "radius": -1}, {"center": [5, 0], "radius": 1}]}')
    with pytest.raises(InputError, match="C1: radius must be > 0"):
        load_initial(f)
    with pytest.raises(InputError):
        load_initial(tmp_path / "missing.json")


# ------------------------------------------------------------------ /api/path


def test_path_matches_the_cli_json(client: FlaskClient) -> None:
    r = client.post("/api/path", json=fig2())
    assert r.status_code == 200
    got = r.get_json()
    path = build_path(path_graph_from_dict(fig2()))
    assert got["length"] == pytest.approx(path.total_length)
    assert got["closed"] is True
    assert got["segments"] == json.loads(json.dumps(path_segments_json(path)))
    assert [s["label"] for s in got["segments"]][:4] == ["A1", "L2", "A3", "L4"]
    assert len(got["candidate_tangents"]) == 4 * 8  # every pair has all four tangents
    assert got["senses"][:3] == ["cw", "ccw", "cw"]


@pytest.mark.parametrize(
    ("edit", "message"),
    [
        (lambda d: d["circles"][2].update(radius=-1), "C3: radius must be > 0, got -1"),
        (lambda d: d["circles"][1].update(center=[2.5, 6.0]), "C2 and C3 overlap"),
        (lambda d: d["tangents"].__setitem__(0, "external"), "odd number"),
        (lambda d: d.update(colour="red"), "unknown field 'colour'"),
        (lambda d: d["circles"].__setitem__(slice(1, None), []), "at least two circles"),
        (lambda d: d.update(closed="yes"), "'closed' must be true or false"),
    ],
)
def test_path_errors_are_400_with_the_library_message(
    client: FlaskClient, edit, message: str
) -> None:
    doc = fig2()
    edit(doc)
    assert message in error_of(client.post("/api/path", json=doc))


@pytest.mark.parametrize(
    ("body", "message"),
    [
        ("", "empty request body"),
        ("{", "invalid JSON: Expecting property name"),
        ("[1, 2]", "must be a JSON object"),
        ("null", "must be a JSON object"),
        (b"\xff\xfe", "not UTF-8"),
    ],
)
def test_malformed_bodies(client: FlaskClient, body, message: str) -> None:
    for url in ("/api/path", "/api/save", "/api/walk", "/api/check"):
        msg = error_of(client.post(url, data=body, content_type="application/json"))
        assert message in msg or (url in ("/api/walk", "/api/check") and "JSON object" in msg)


def test_too_many_circles(client: FlaskClient) -> None:
    doc = {"circles": [{"center": [3.0 * i, 0.0], "radius": 1.0} for i in range(201)],
           "tangents": ["external"] * 200}  # fmt: skip
    assert "too many circles: 201" in error_of(client.post("/api/path", json=doc))


def test_body_size_limit() -> None:
    c = create_app(max_body=2000).test_client()
    assert c.post("/api/path", json=fig2()).status_code == 200  # fig2 fits
    big = fig2() | {"name": "x" * 5000}
    msg = error_of(c.post("/api/path", json=big), 413)
    assert "too large" in msg and "2000 bytes" in msg
    assert MAX_BODY >= 100_000  # the default takes a graph of hundreds of circles


def test_wrong_method_is_json(client: FlaskClient) -> None:
    assert "405" in error_of(client.get("/api/path"), 405)
    assert "404" in error_of(client.get("/api/nothing"), 404)


# ------------------------------------------------------------------ /api/walk, /api/check


def parse_glb(data: bytes) -> dict:
    magic, version, length = struct.unpack_from("<4sII", data)
    assert magic == b"glTF" and version == 2 and length == len(data)
    n, kind = struct.unpack_from("<I4s", data, 12)
    assert kind == b"JSON"
    return json.loads(data[20 : 20 + n])


def test_walk_returns_a_glb_of_one_lap_and_the_metrics(client: FlaskClient) -> None:
    r = client.post("/api/walk", json={"graph": fig2(), "speed": 1.0, "gait": "walk", "size": 1})
    assert r.status_code == 200 and r.mimetype == "model/gltf-binary"
    doc = parse_glb(r.data)
    assert len(doc["animations"]) == 1 and doc["skins"]
    check = json.loads(r.headers["X-Quadwalk-Check"])
    length = build_path(path_graph_from_dict(fig2())).total_length
    assert check["length"] == pytest.approx(length)
    assert check["duration"] == pytest.approx(length / 1.0, rel=0.05)  # one lap at 1 m/s
    assert check["fps"] == 30 and check["gait"] == "walk"
    assert check["report"]["ok"] is True
    assert {m["name"] for m in check["report"]["metrics"]} >= {"foot slide", "foot-target error"}
    c2 = client.post("/api/check", json={"graph": fig2()})
    assert c2.status_code == 200 and c2.get_json() == check


def test_walk_other_gaits_and_sizes(client: FlaskClient) -> None:
    doc = json.loads(example_file("open").read_text())
    r = client.post("/api/check", json={"graph": doc, "speed": 2.0, "gait": "trot", "size": 1.2})
    assert r.status_code == 200
    got = r.get_json()
    assert got["gait"] == "trot" and got["size"] == 1.2 and got["report"]["ok"]


@pytest.mark.parametrize(
    ("req", "message"),
    [
        ({"graph": fig2(), "speed": 3.0}, "too fast for a walk"),
        ({"graph": tight_fig2()}, "minimum turning radius"),
        ({"graph": fig2(), "gait": "gallop"}, "'gait' must be one of walk, trot, pace"),
        ({"graph": fig2(), "speed": "fast"}, "'speed' must be a number"),
        ({"graph": fig2(), "speed": 0}, "'speed' must be between"),
        ({"graph": fig2(), "size": 50}, "'size' must be between"),
        ({"graph": fig2(), "size": True}, "'size' must be a number"),
        ({"graph": fig2(), "laps": 3}, "unknown field 'laps'"),
        ({"speed": 1}, "missing field 'graph'"),
        ({"graph": {"circles": []}}, "at least two circles"),
        ({"graph": fig2() | {"tangents": ["internal"] * 7 + ["external"]}}, "odd number"),
        ({"graph": far_apart()}, "the editor walks at most 10 min"),
    ],
)
def test_walk_errors(client: FlaskClient, req: dict, message: str) -> None:
    for url in ("/api/walk", "/api/check"):
        assert message in error_of(client.post(url, json=req))


# ------------------------------------------------------------------ /api/save


def test_save_is_a_download_of_the_validated_graph(client: FlaskClient) -> None:
    r = client.post("/api/save", json=fig2())
    assert r.status_code == 200 and r.mimetype == "application/json"
    assert r.headers["Content-Disposition"].startswith("attachment;")
    doc = json.loads(r.data)
    assert doc["name"] == fig2()["name"]
    again = path_graph_from_dict(doc)
    assert again == path_graph_from_dict(fig2())
    bad = fig2()
    bad["circles"][2]["radius"] = 0
    assert "C3: radius must be > 0" in error_of(client.post("/api/save", json=bad))


# ------------------------------------------------------------------ serving


def test_default_bind_host_is_localhost() -> None:
    assert DEFAULT_HOST == "127.0.0.1"
    args = build_parser().parse_args(["edit"])
    assert args.host == "127.0.0.1" and args.port == 8765 and args.file is None
    srv = make_server(port=0)
    try:
        assert srv.host == "127.0.0.1" and server_url(srv) == f"http://127.0.0.1:{srv.port}/"
    finally:
        srv.server_close()


def test_port_in_use_is_a_one_line_error() -> None:
    srv = make_server(port=0)
    try:
        with pytest.raises(InputError, match=r"cannot listen on 127.0.0.1:\d+: .* \(try --port\)"):
            make_server(port=srv.port)
    finally:
        srv.server_close()


def test_cli_edit_bad_file_exits_2(tmp_path) -> None:
    r = subprocess.run(
        [sys.executable, "-m", "quadwalk.cli", "edit", str(tmp_path / "missing.json")],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert r.returncode == 2 and r.stderr.startswith("quadwalk: error: ") and r.stdout == ""


def test_cli_edit_prints_the_url_and_serves() -> None:
    import urllib.request

    p = subprocess.Popen(
        [sys.executable, "-m", "quadwalk.cli", "edit", "--port", "0"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        line = p.stdout.readline()
        assert line.startswith("quadwalk editor on http://127.0.0.1:"), line
        url = line.split()[3]
        with urllib.request.urlopen(url + "api/examples", timeout=30) as resp:
            assert json.load(resp)["initial"] == "fig2"
    finally:
        p.terminate()
        p.wait(timeout=30)
