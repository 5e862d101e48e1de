"""The editor's HTTP API through FastAPI's test client: every endpoint, every error."""

from __future__ import annotations

import json
import math
import socket
import struct
import subprocess
import sys
import time
from pathlib import Path as FilePath

import numpy as np
import pytest
from fastapi.testclient import TestClient
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from edit_tools import LOCAL, fig2, local_client, short_open
from quadwalk.cli import build_parser, example_file, path_segments_json
from quadwalk.edit.server import (
    DEFAULT_HOST,
    MAX_BODY,
    STATIC,
    GraphDoc,
    RenderRequest,
    WalkRequest,
    create_app,
    error_body,
    load_initial,
    make_server,
)
from quadwalk.errors import InputError
from quadwalk.path import build_path, path_graph_from_dict


@pytest.fixture(scope="module")
def client() -> TestClient:
    return local_client()


def tight_fig2() -> dict:
    doc = fig2()
    doc["circles"][0]["radius"] = 0.2
    return doc


def far_apart() -> dict:
    circles = [{"center": [0, 0], "radius": 1}, {"center": [1e6, 0], "radius": 1}]
    return {"circles": circles, "tangents": ["external"]}


def error_of(resp, status: int = 400) -> str:
    assert resp.status_code == status, (resp.status_code, resp.content[:300])
    assert resp.headers["content-type"] == "application/json"
    body = resp.json()
    assert set(body) == {"error", "field", "circles", "tangents", "segments", "obstacles"}
    msg = body["error"]
    assert isinstance(msg, str) and "\n" not in msg and "Traceback" not in msg
    return msg


# ------------------------------------------------------------------ static page


def test_index_and_static_files(client: TestClient) -> None:
    r = client.get("/")
    assert r.status_code == 200 and b'<script type="module" src="/static/app.js">' in r.content
    for name in ("app.js", "style.css", "three/three.module.js", "three/three.core.js",
                 "three/addons/loaders/GLTFLoader.js", "three/addons/controls/OrbitControls.js",
                 "three/addons/utils/BufferGeometryUtils.js",
                 "three/addons/utils/SkeletonUtils.js"):  # fmt: skip
        r = client.get(f"/static/{name}")
        assert r.status_code == 200 and len(r.content) > 1000, name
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


def test_examples_list_and_each_example(client: TestClient) -> None:
    r = client.get("/api/examples").json()
    names = [e["name"] for e in r["examples"]]
    assert names == ["fig2", "figure8", "open"] and r["initial"] == "fig2"
    for n in names:
        doc = client.get(f"/api/example/{n}").json()
        assert doc == json.loads(example_file(n).read_text())
    assert "no example named 'nope'" in error_of(client.get("/api/example/nope"), 404)


def test_initial_is_fig2_or_the_file(client: TestClient, tmp_path) -> None:
    assert client.get("/api/initial").json() == fig2()
    f = tmp_path / "mine.json"
    doc = json.loads(example_file("open").read_text())
    f.write_text(json.dumps(doc))
    c = TestClient(create_app(load_initial(f)), base_url=LOCAL)
    assert c.get("/api/initial").json() == doc
    assert c.get("/api/examples").json()["initial"] is None


def test_invalid_initial_file_is_an_input_error(tmp_path) -> None:
    f = tmp_path / "bad.json"
    f.write_text('{"circles": [{"center": [0, 0], "radius": -1}, {"center": [5, 0], "radius": 1}]}')
    with pytest.raises(InputError, match="C1: radius must be > 0"):
        load_initial(f)
    with pytest.raises(InputError):
        load_initial(tmp_path / "missing.json")


# ------------------------------------------------------------------ /api/path


def test_path_matches_the_cli_json(client: TestClient) -> None:
    r = client.post("/api/path", json=fig2())
    assert r.status_code == 200
    got = r.json()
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
    client: TestClient, edit, message: str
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
def test_malformed_bodies(client: TestClient, body, message: str) -> None:
    for url in ("/api/path", "/api/save", "/api/walk", "/api/check"):
        raw = body.encode() if isinstance(body, str) else body
        msg = error_of(client.post(url, content=raw, headers={"content-type": "application/json"}))
        assert message in msg or (url in ("/api/walk", "/api/check") and "JSON object" in msg)


def test_too_many_circles(client: TestClient) -> None:
    doc = {"circles": [{"center": [3.0 * i, 0.0], "radius": 1.0} for i in range(201)],
           "tangents": ["external"] * 200}  # fmt: skip
    assert "too many circles: 201" in error_of(client.post("/api/path", json=doc))


def test_body_size_limit() -> None:
    c = TestClient(create_app(max_body=2000), base_url=LOCAL)
    assert c.post("/api/path", json=fig2()).status_code == 200  # fig2 fits
    big = fig2() | {"name": "x" * 5000}
    msg = error_of(c.post("/api/path", json=big), 413)
    assert "too large" in msg and "2000 bytes" in msg
    assert MAX_BODY >= 100_000  # the default takes a graph of hundreds of circles


def test_wrong_method_is_json(client: TestClient) -> None:
    assert "405" in error_of(client.get("/api/path"), 405)
    assert "404" in error_of(client.get("/api/nothing"), 404)


# ------------------------------------------------------------------ /api/walk, /api/check


def parse_glb(data: bytes) -> dict:
    magic, version, length = struct.unpack_from("<4sII", data)
    assert magic == b"glTF" and version == 2 and length == len(data)
    n, kind = struct.unpack_from("<I4s", data, 12)
    assert kind == b"JSON"
    return json.loads(data[20 : 20 + n])


def test_walk_returns_a_glb_of_one_lap_and_the_metrics(client: TestClient) -> None:
    r = client.post("/api/walk", json={"graph": fig2(), "speed": 1.0, "gait": "walk", "size": 1})
    assert r.status_code == 200 and r.headers["content-type"] == "model/gltf-binary"
    doc = parse_glb(r.content)
    assert len(doc["animations"]) == 1 and doc["skins"]
    check = json.loads(r.headers["X-Quadwalk-Check"])
    length = build_path(path_graph_from_dict(fig2())).total_length
    assert check["length"] == pytest.approx(length)
    assert check["duration"] == pytest.approx(length / 1.0, rel=0.05)  # one lap at 1 m/s
    assert check["fps"] == 30 and check["gait"] == "walk"
    assert check["report"]["ok"] is True
    assert {m["name"] for m in check["report"]["metrics"]} >= {"foot slide", "foot-target error"}
    c2 = client.post("/api/check", json={"graph": fig2(), "gait": "walk"})
    assert c2.status_code == 200 and c2.json() == check
    auto = client.post("/api/check", json={"graph": fig2()}).json()  # the default: auto
    assert auto["gait"] == "auto" and auto["gaits"] == [[0.0, "walk"]]  # 1 m/s is a walk


def test_walk_other_gaits_and_sizes(client: TestClient) -> None:
    doc = json.loads(example_file("open").read_text())
    r = client.post("/api/check", json={"graph": doc, "speed": 2.0, "gait": "trot", "size": 1.2})
    assert r.status_code == 200
    got = r.json()
    assert got["gait"] == "trot" and got["size"] == 1.2 and got["report"]["ok"]


@pytest.mark.parametrize(
    ("req", "message"),
    [
        ({"graph": fig2(), "speed": 3.0, "gait": "walk"}, "too fast for a walk"),
        ({"graph": tight_fig2()}, "minimum turning radius"),
        ({"graph": fig2(), "gait": "amble"}, "'gait' must be one of auto, walk, trot, pace"),
        ({"graph": fig2(), "gait": "gallop"}, "too slow for a gallop"),
        ({"graph": fig2(), "speed": [[0, 1], [5]]}, "speed[1] must be [s, V]"),
        ({"graph": fig2(), "speed": [[0, 1], [0, 2]]}, "speed[1]: knot positions must increase"),
        ({"graph": fig2(), "speed": [[0, 1]]}, "needs 2 to 50 knots"),
        ({"graph": fig2(), "speed": "fast"}, "'speed' must be a number"),
        ({"graph": fig2(), "speed": 0}, "'speed' must be between"),
        ({"graph": fig2(), "size": 50}, "'size' must be between"),
        ({"graph": fig2(), "size": True}, "'size' must be a number"),
        ({"graph": fig2(), "laps": 0}, "'laps' must be between"),
        ({"graph": fig2(), "width": 640}, "unknown field 'width'"),
        ({"speed": 1}, "missing field 'graph'"),
        ({"graph": {"circles": []}}, "at least two circles"),
        ({"graph": fig2() | {"tangents": ["internal"] * 7 + ["external"]}}, "odd number"),
        ({"graph": far_apart()}, "the editor walks at most 10 min"),
    ],
)
def test_walk_errors(client: TestClient, req: dict, message: str) -> None:
    for url in ("/api/walk", "/api/check"):
        assert message in error_of(client.post(url, json=req))


# ------------------------------------------------------------------ /api/save


def test_save_is_a_download_of_the_validated_graph(client: TestClient) -> None:
    r = client.post("/api/save", json=fig2())
    assert r.status_code == 200 and r.headers["content-type"] == "application/json"
    assert r.headers["Content-Disposition"].startswith("attachment;")
    doc = json.loads(r.content)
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
    assert args.host == "127.0.0.1" and args.port == 8000 and args.file is None
    srv = make_server(port=0)
    try:
        assert srv.host == "127.0.0.1" and srv.url == f"http://127.0.0.1:{srv.port}/"
    finally:
        srv.socket.close()


def test_every_interface_shows_a_loopback_url() -> None:
    srv = make_server(host="0.0.0.0", port=0)
    try:
        assert srv.everywhere and srv.url == f"http://127.0.0.1:{srv.port}/"
    finally:
        srv.socket.close()


def test_port_in_use_is_a_one_line_error() -> None:
    srv = make_server(port=0)
    try:
        with pytest.raises(InputError, match=r"cannot listen on 127.0.0.1:\d+: .* \(try --port\)"):
            make_server(port=srv.port)
    finally:
        srv.socket.close()


def raw_get(url: str, target: str) -> bytes:
    """GET ``target`` exactly as written (an HTTP client would normalise the dots away)."""
    host, port = url.split("//")[1].rstrip("/").split(":")
    with socket.create_connection((host, int(port)), timeout=30) as s:
        s.sendall(f"GET {target} HTTP/1.1\r\nHost: {host}\r\nConnection: close\r\n\r\n".encode())
        data = b""
        while chunk := s.recv(65536):
            data += chunk
    return data


def test_live_server_serves_nothing_outside_its_static_folder() -> None:
    with make_server(port=0) as srv:
        assert raw_get(srv.url, "/static/app.js").startswith(b"HTTP/1.1 200")
        for target in ("/static/../server.py", "/static/%2e%2e/server.py",
                       "/static/..%2fserver.py", "/static/three/../../server.py",
                       "/static//etc/passwd", "/static/%2fetc%2fpasswd",
                       "/../../etc/passwd"):  # fmt: skip
            reply = raw_get(srv.url, target)
            status = reply.split(b"\r\n", 1)[0]
            assert status.startswith((b"HTTP/1.1 404", b"HTTP/1.1 400")), (target, status)
            assert b"import" not in reply and b"root:" not in reply, target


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
        url = line.split()[3]  # http://127.0.0.1:PORT/?token=...
        base, token = url.split("?token=")
        req = urllib.request.Request(
            base + "api/examples", headers={"Authorization": f"token {token}"}
        )
        with urllib.request.urlopen(req, timeout=30) as resp:
            assert json.load(resp)["initial"] == "fig2"
    finally:
        p.terminate()
        p.wait(timeout=30)


# ------------------------------------------------------------------ field-level errors


@pytest.mark.parametrize(
    ("edit", "field", "circles", "tangents"),
    [
        (lambda d: d["circles"][2].update(radius=-1), "circles[2].radius", [3], []),
        (lambda d: d["circles"][4].update(center=[1, "a"]), "circles[4].center", [5], []),
        (lambda d: d["circles"][1].update(center=[2.5, 6.0]), None, [2, 3], [1]),
        (lambda d: d["circles"][2].update(center=[9.5, 2.0]), None, [3, 4], [2]),
        (lambda d: d["circles"][7].update(center=[-8.0, 5.0]), None, [1, 8], [7]),
        (lambda d: d["tangents"].__setitem__(3, "other"), "tangents[3]", [], [3]),
        (lambda d: d.update(closed="yes"), "closed", [], []),
        (lambda d: d.update(colour="red"), "colour", [], []),
        (lambda d: d["tangents"].__setitem__(0, "external"), "tangents", [], []),  # parity
    ],
)
def test_errors_name_the_field_circles_and_tangents(
    client: TestClient, edit, field: str | None, circles: list[int], tangents: list[int]
) -> None:
    doc = fig2()
    edit(doc)
    body = client.post("/api/path", json=doc).json()
    assert (body["field"], body["circles"], body["tangents"]) == (field, circles, tangents), body


def test_a_walk_error_names_the_arc_and_its_circle(client: TestClient) -> None:
    r = client.post("/api/walk", json={"graph": tight_fig2()})
    assert "minimum turning radius" in error_of(r)
    body = r.json()
    assert body["segments"] == ["A1"] and body["circles"] == [1]


def test_error_body_of_line_labels() -> None:
    # From the error's data (the segment and its tangent), not from its text.
    path = build_path(path_graph_from_dict(fig2()))
    j = path.labels.index("L14")
    e = InputError("speed 1.6 m/s on L14 is too fast for a walk of this dog", objects=path.refs(j))
    b = error_body(e)
    assert b["segments"] == ["L14"] and b["tangents"] == [6] and b["circles"] == []
    assert error_body(str(e))["segments"] == []  # plain text names nothing


# ------------------------------------------------------------------ laps, BVH


def test_laps_lengthen_the_walk_of_a_closed_graph_only(client: TestClient) -> None:
    one = client.post("/api/check", json={"graph": fig2(), "laps": 1}).json()
    two = client.post("/api/check", json={"graph": fig2(), "laps": 2}).json()
    assert two["laps"] == 2 and two["duration"] == pytest.approx(2 * one["duration"], rel=0.01)
    assert two["report"]["ok"]
    a = client.post("/api/check", json={"graph": short_open()}).json()
    b = client.post("/api/check", json={"graph": short_open(), "laps": 3}).json()
    assert b["laps"] == 1 and b["frames"] == a["frames"]  # an open path is walked once
    bad = client.post("/api/check", json={"graph": short_open(), "laps": "abc"})
    assert "'laps' must be a number" in error_of(bad)


def test_bvh_is_the_walk_as_a_download(client: TestClient) -> None:
    import bvhio

    r = client.post("/api/bvh", json={"graph": short_open(), "gait": "trot", "speed": 1.5})
    assert r.status_code == 200 and r.headers["content-type"].startswith("text/plain")
    assert r.headers["content-disposition"] == 'attachment; filename="walk.bvh"'
    text = r.text
    assert text.startswith("HIERARCHY\nROOT root")
    frames = int(text.split("Frames:")[1].split()[0])
    check = client.post("/api/check", json={"graph": short_open(), "gait": "trot", "speed": 1.5})
    assert frames == check.json()["frames"]
    tmp = client.app.state.folder_path / "read-back.bvh"
    tmp.write_text(text)
    try:
        root = bvhio.readAsHierarchy(str(tmp))
        assert len(root.layout()) == 31  # every joint of the skeleton
    finally:
        tmp.unlink()


# ------------------------------------------------------------------ render jobs


def wait_for(client: TestClient, url: str, timeout: float = 120) -> dict:
    deadline = time.monotonic() + timeout
    seen = []
    while time.monotonic() < deadline:
        info = client.get(url).json()
        seen.append((info["state"], info["done"]))
        if info["state"] in ("done", "failed"):
            info["seen"] = seen
            return info
        time.sleep(0.05)
    raise AssertionError(f"render did not finish: {seen[-3:]}")


def test_render_makes_an_mp4_in_the_servers_own_folder() -> None:
    with TestClient(create_app(), base_url=LOCAL, raise_server_exceptions=False) as c:
        folder = c.app.state.folder_path
        req = {"graph": short_open(), "width": 160, "height": 96, "camera": "chase"}
        r = c.post("/api/render", json=req)
        assert r.status_code == 202, r.content
        job = r.json()
        assert job["state"] in ("queued", "running") and job["url"] is None
        frames = c.post("/api/check", json={"graph": short_open()}).json()["frames"]
        assert job["total"] == frames  # the editor renders at the walk's own 30 fps
        done = wait_for(c, job["status_url"])
        assert done["state"] == "done" and done["done"] == done["total"] == frames, done
        dones = [d for _, d in done["seen"]]
        assert dones == sorted(dones)  # progress only goes forward
        v = c.get(done["url"])
        assert v.status_code == 200 and v.headers["content-type"] == "video/mp4"
        assert v.headers["content-disposition"] == 'attachment; filename="walk.mp4"'
        assert v.content[4:8] == b"ftyp" and len(v.content) > 5000
        assert list(folder.iterdir()) == []  # fetched once, then deleted: nothing else anywhere
        gone = c.get(done["url"])
        assert gone.status_code == 410 and "render it again" in gone.json()["error"]
        assert c.get(job["status_url"]).json()["state"] == "expired"
    assert not folder.exists()  # the server cleans its folder when it stops


@pytest.mark.parametrize(
    ("req", "message"),
    [
        ({"width": 161}, "even 'width' and 'height'"),
        ({"width": 32}, "'width' must be between 64 and 1920"),
        ({"height": 100.5}, "whole numbers of pixels"),
        ({"camera": "drone"}, "'camera' must be one of follow, chase, side, front, top, fixed"),
        ({"graph": fig2(), "laps": 6}, "renders at most 300 s"),
        ({"fps": 60}, "unknown field 'fps'"),
    ],
)
def test_render_errors(client: TestClient, req: dict, message: str) -> None:
    assert message in error_of(client.post("/api/render", json={"graph": short_open()} | req))


def test_unknown_render_job_is_404(client: TestClient) -> None:
    assert "no render job 'nope'" in error_of(client.get("/api/render/nope"), 404)
    assert "no render job 'nope'" in error_of(client.get("/api/render/nope/video"), 404)


# ------------------------------------------------------------------ OpenAPI


def test_openapi_documents_every_endpoint_and_its_body(client: TestClient) -> None:
    spec = client.get("/openapi.json").json()
    paths = spec["paths"]
    for url, model in (("/api/path", "GraphDoc"), ("/api/save", "GraphDoc"),
                       ("/api/walk", "RigWalkRequest"), ("/api/check", "WalkRequest"),
                       ("/api/bvh", "WalkRequest"), ("/api/render", "RenderRequest"),
                       ("/api/route", "RouteRequest")):  # fmt: skip
        body = paths[url]["post"]["requestBody"]["content"]["application/json"]["schema"]
        assert body == {"$ref": f"#/components/schemas/{model}"}, url
        assert "400" in paths[url]["post"]["responses"], url
    for url in ("/api/examples", "/api/initial", "/api/example/{name}", "/api/render/{job_id}",
                "/api/render/{job_id}/video"):  # fmt: skip
        assert "get" in paths[url]
    schemas = spec["components"]["schemas"]
    for name in ("GraphDoc", "CircleDoc", "WalkRequest", "RenderRequest", "RouteRequest",
                 "ApiError"):  # fmt: skip
        assert name in schemas
    refs = {v for v in _values(spec) if isinstance(v, str) and v.startswith("#/")}
    for ref in refs:  # every reference resolves inside the document
        node = spec
        for part in ref[2:].split("/"):
            node = node[part]
    docs = client.get("/docs")
    assert docs.status_code == 200 and "/openapi.json" in docs.text
    # Swagger UI is served from the package, not a CDN: the docs work offline.
    assert "http" not in docs.text.replace("http-equiv", "")
    for name in ("swagger-ui-bundle.js", "swagger-ui.css"):
        assert client.get(f"/static/swagger/{name}").status_code == 200


def _values(node):
    if isinstance(node, dict):
        for v in node.values():
            yield v
            yield from _values(v)
    elif isinstance(node, list):
        for v in node:
            yield from _values(v)


def test_the_documented_schema_matches_what_the_library_reads() -> None:
    from quadwalk.path import io

    assert set(GraphDoc.model_fields) == io._KEYS
    assert set(GraphDoc.model_fields["circles"].annotation.__args__[0].model_fields) == (
        io._CIRCLE_KEYS
    )
    for name in ("fig2", "figure8", "open"):
        GraphDoc.model_validate(json.loads(example_file(name).read_text()))
    WalkRequest.model_validate({"graph": fig2(), "speed": 1.2, "gait": "trot", "laps": 2})
    RenderRequest.model_validate({"graph": fig2(), "width": 640, "height": 360})


# ------------------------------------------------------------------ no 500s, whatever comes

json_values = st.recursive(
    st.none() | st.booleans() | st.integers(-10**6, 10**6)
    | st.floats(allow_nan=False, allow_infinity=False) | st.text(max_size=8),
    lambda kids: st.lists(kids, max_size=4)
    | st.dictionaries(st.text(max_size=8), kids, max_size=4),
    max_leaves=12,
)  # fmt: skip
numbers = st.one_of(st.floats(-20, 20), st.integers(-3, 3), st.sampled_from([0, -1, 1e300]))
circle = st.fixed_dictionaries(
    {"center": st.one_of(st.lists(numbers, min_size=2, max_size=2), json_values),
     "radius": st.one_of(st.floats(0.05, 4), numbers, json_values)},
    optional={"sense": st.sampled_from(["cw", "ccw", "x", 1])},
)  # fmt: skip
graph_doc = st.fixed_dictionaries(
    {"circles": st.lists(circle, min_size=0, max_size=5)},
    optional={
        "tangents": st.lists(st.sampled_from(["internal", "external", "other", 3]), max_size=6),
        "closed": st.one_of(st.booleans(), json_values),
        "first_sense": st.sampled_from(["cw", "ccw", "up"]),
        "start_angle": numbers,
        "name": json_values,
        "extra": json_values,
    },
)
walk_req = st.fixed_dictionaries(
    {"graph": st.one_of(graph_doc, json_values)},
    optional={"speed": st.one_of(st.floats(0.05, 3), json_values), "gait": st.sampled_from(
        ["walk", "trot", "pace", "gallop", 1]), "size": st.one_of(st.floats(0.3, 2), json_values),
        "laps": st.one_of(st.floats(0.1, 2), json_values)},
)  # fmt: skip


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(body=st.one_of(graph_doc, json_values, st.binary(max_size=40)))
def test_no_500_from_any_path_body(client: TestClient, body) -> None:
    raw = body if isinstance(body, bytes) else json.dumps(body).encode()
    for url in ("/api/path", "/api/save"):
        r = client.post(url, content=raw, headers={"content-type": "application/json"})
        assert r.status_code in (200, 400), (url, raw, r.content[:300])
        if r.status_code == 400:
            error_of(r)


@st.composite
def plausible_walk(draw) -> dict:
    """Graphs that mostly exist, walked by dogs that mostly can: the 200s and the reach errors."""
    n = draw(st.integers(2, 4))
    xs = [
        sum(draw(st.lists(st.floats(2.0, 6.0), min_size=n, max_size=n))[: i + 1]) for i in range(n)
    ]
    circles = [{"center": [x, draw(st.floats(-2, 2))], "radius": draw(st.floats(0.2, 1.6))}
               for x in xs]  # fmt: skip
    closed = draw(st.booleans())
    kinds = st.sampled_from(["external", "internal"])
    tangents = draw(
        st.lists(kinds, min_size=n if closed else n - 1, max_size=n if closed else n - 1)
    )
    return {
        "graph": {"circles": circles, "tangents": tangents, "closed": closed},
        "speed": draw(st.floats(0.2, 3.0)),
        "gait": draw(st.sampled_from(["walk", "trot", "pace"])),
        "size": draw(st.floats(0.4, 2.0)),
        "laps": draw(st.floats(0.2, 1.5)),
    }


@settings(max_examples=80, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(body=st.one_of(walk_req, plausible_walk()))
def test_no_500_from_any_walk_body(client: TestClient, body) -> None:
    r = client.post("/api/check", json=body)
    assert r.status_code in (200, 400), (body, r.content[:300])
    if r.status_code == 400:
        error_of(r)
    else:
        assert r.json()["report"]["ok"] in (True, False)


def test_vendored_three_is_npm_three_unchanged() -> None:
    """static/three holds npm's three.js files byte for byte (tests/js installs the package)."""
    npm = FilePath(__file__).parent / "js" / "node_modules" / "three"
    assert npm.is_dir(), "run `npm ci` in tests/js (tests/system-deps.sh does)"
    version = json.loads((npm / "package.json").read_text())["version"]
    readme = (STATIC / "three" / "README").read_text()
    assert f'"three" {version}' in readme, (version, readme.splitlines()[0])
    pairs = {"three.module.js": "build/three.module.js", "three.core.js": "build/three.core.js"}
    for js in (STATIC / "three" / "addons").rglob("*.js"):
        rel = js.relative_to(STATIC / "three" / "addons")
        pairs[f"addons/{rel}"] = f"examples/jsm/{rel}"
    assert len(pairs) == 6
    for ours, theirs in pairs.items():
        assert (STATIC / "three" / ours).read_bytes() == (npm / theirs).read_bytes(), ours


# ------------------------------------------------------------------ /api/route


def test_route_through_points_is_a_path_graph_the_dog_walks(client: TestClient) -> None:
    from quadwalk.route.plan import plan_route

    pts = [[0.0, 0.0], [5.0, 2.0], [10.0, 0.0]]
    r = client.post("/api/route", json={"points": pts, "min_radius": 1.0})
    assert r.status_code == 200, r.content
    got = r.json()
    assert got["mode"] == "waypoints"
    assert got["path"] == client.post("/api/path", json=got["graph"]).json()  # segments to draw
    # the same route as the library's, headings towards the next point by default
    plan = plan_route((0, 0, math.atan2(2, 5)), (10, 0, math.atan2(-2, 5)), 1.0, via=[pts[1]])
    assert got["length"] == pytest.approx(plan.length, rel=1e-9)
    path = build_path(path_graph_from_dict(got["graph"]))
    assert path.total_length == pytest.approx(got["length"], rel=1e-9)
    ends = path.evaluate(np.array([0.0, path.total_length])).position
    assert ends == pytest.approx(np.array([pts[0], pts[-1]]), abs=1e-9)
    assert path.nearest([pts[1]])[1][0] == pytest.approx(0.0, abs=1e-6)  # through the waypoint
    walked = client.post("/api/check", json={"graph": got["graph"]})
    assert walked.status_code == 200 and walked.json()["report"]["ok"]


def test_route_modes_and_headings(client: TestClient) -> None:
    r = client.post("/api/route", json={"points": [[0, 0], [6, 0]], "start_heading": 90,
                                        "goal_heading": -90})  # fmt: skip
    got = r.json()
    assert got["mode"] == "dubins" and got["detail"].startswith("Dubins RSR")
    assert got["length"] == pytest.approx(math.pi + 4.0)  # two quarter turns of r = 1 and 4 m
    c = client.post("/api/route", json={"points": [[0, 0], [4, 0], [4, 4]], "corners": True,
                                        "min_radius": 0.5}).json()  # fmt: skip
    assert c["mode"] == "corners" and c["length"] == pytest.approx(8 - 2 * 0.5 + math.pi * 0.25)


TWO = [[0, 0], [1, 0]]


@pytest.mark.parametrize(
    ("body", "message", "field"),
    [
        ({"points": [[0, 0]]}, "'points' must be a list of 2 to 50 points", "points"),
        ({"points": [[0, 0], [1, "a"]]}, "points[1] must be [x, y]", "points[1]"),
        ({"points": [[0, 0], [0, 0]]}, "points[1] repeats points[0]", "points[1]"),
        ({"points": TWO, "min_radius": 0}, "'min_radius' must be between", "min_radius"),
        ({"points": TWO, "corners": "yes"}, "'corners' must be true or false", "corners"),
        ({"points": TWO, "start_heading": "n"}, "'start_heading' must be a number",
         "start_heading"),
        ({"pts": []}, "unknown field 'pts'", "pts"),
        ([1, 2], "expected a JSON object", None),
    ],
)  # fmt: skip
def test_route_errors_name_the_field(client: TestClient, body, message: str, field) -> None:
    r = client.post("/api/route", json=body)
    assert message in error_of(r)
    assert r.json()["field"] == field


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    body=st.one_of(
        st.fixed_dictionaries(
            {"points": st.lists(st.lists(st.floats(-30, 30), min_size=2, max_size=2), min_size=2,
                                max_size=6)},
            optional={"min_radius": st.floats(0.1, 5), "corners": st.booleans(),
                      "start_heading": st.floats(-360, 360), "goal_heading": st.floats(-360, 360),
                      "obstacles": st.lists(st.fixed_dictionaries(
                          {"center": st.lists(st.floats(-30, 30), min_size=2, max_size=2),
                           "radius": st.floats(0.1, 4)}), max_size=4) | json_values,
                      "margin": st.floats(0, 1) | json_values},
        ),
        json_values,
    )
)  # fmt: skip
def test_no_500_from_any_route_body(client: TestClient, body) -> None:
    r = client.post("/api/route", json=body)
    # json=None sends no body and no content type: 415, as any non-JSON body
    ok = (200, 400, 422) if body is not None else (415,)
    assert r.status_code in ok, (body, r.content[:300])
    if r.status_code == 200:  # whatever comes back is a valid graph
        path_graph_from_dict(r.json()["graph"])
    else:
        error_of(r, r.status_code)


def test_route_corner_errors_name_the_point_in_the_apis_words(client: TestClient) -> None:
    r = client.post("/api/route", json={"points": [[0, 0], [0.5, 0], [0.5, 3]], "corners": True,
                                        "min_radius": 2.0})  # fmt: skip
    msg = error_of(r)
    assert "points[1]" in msg and "via" not in msg and "--" not in msg
    assert r.json()["field"] == "points[1]"
    r = client.post("/api/route", json={"points": [[0, 0], [4, 0], [4, 0.3], [8, 0.3]],
                                        "corners": True, "min_radius": 1.0})  # fmt: skip
    msg = error_of(r)
    assert "points[1] and points[2]" in msg and "lower min_radius" in msg, msg


def test_route_around_obstacles_through_points(client: TestClient) -> None:
    from quadwalk.route import obstacles_from_json
    from quadwalk.route.obstacles import inflate

    obstacles = [
        {"center": [3.0, 0.2], "radius": 0.8},
        {"polygon": [[8.0, 1.0], [10.0, 1.0], [10.0, 3.0], [8.0, 2.5]]},
    ]
    body = {"points": [[0, 0], [5, 0.9], [12, 1]], "min_radius": 0.8, "obstacles": obstacles,
            "margin": 0.2}  # fmt: skip
    r = client.post("/api/route", json=body)
    assert r.status_code == 200, r.content
    got = r.json()
    assert got["mode"] == "obstacles" and "through 1 waypoint (" in got["detail"]
    path = build_path(path_graph_from_dict(got["graph"]))
    assert path.nearest([[5, 0.9]])[1][0] < 1e-7
    centers, radii, _ = inflate(obstacles_from_json(obstacles), 0.2, 0.8)
    p = path.evaluate(np.linspace(0, path.total_length, 20000)).position
    assert (np.linalg.norm(p[:, None] - centers[None], axis=-1) - radii).min() > -1e-9
    assert client.post("/api/check", json={"graph": got["graph"]}).json()["report"]["ok"]


@pytest.mark.parametrize(
    ("extra", "message", "field", "named"),
    [
        ({"obstacles": [{"center": [5, 0.9], "radius": 0.5}]},
         "points[1] (5, 0.9) is inside obstacle 1", "points[1]", [1]),
        ({"obstacles": [{"center": [12, 1], "radius": 0.5}]},
         "points[2] (12, 1) is inside obstacle 1", "points[2]", [1]),
        ({"obstacles": [{"center": [1, 1], "radius": -1}]},
         "obstacle 1: radius must be > 0", "obstacles[0]", [1]),
        ({"obstacles": [{"center": [1, 1], "radius": 1}], "corners": True},
         "obstacles cannot be combined with corners", "obstacles", []),
        ({"obstacles": [{"center": [1, 1], "radius": 1}] * 201}, "too many obstacles", None, []),
        ({"margin": -1}, "'margin' must be between 0 and 10", "margin", []),
    ],
)  # fmt: skip
def test_route_obstacle_errors(client: TestClient, extra, message, field, named) -> None:
    body = {"points": [[0, 0], [5, 0.9], [12, 1]], "min_radius": 0.8} | extra
    r = client.post("/api/route", json=body)
    msg = error_of(r)
    assert message in msg and "--" not in msg, msg
    assert r.json()["field"] == field and r.json()["obstacles"] == named


def test_stopping_the_server_ends_a_running_render_at_once() -> None:
    with TestClient(create_app(), base_url=LOCAL, raise_server_exceptions=False) as c:
        folder = c.app.state.folder_path
        jobs = c.app.state.jobs
        r = c.post("/api/render", json={"graph": fig2(), "width": 320, "height": 180})
        assert r.status_code == 202
        job = r.json()
        deadline = time.monotonic() + 60
        while c.get(job["status_url"]).json()["done"] < 3:  # under way
            assert time.monotonic() < deadline
            time.sleep(0.05)
        t0 = time.monotonic()
    stopped = time.monotonic() - t0  # a full lap would take ~1 min more
    assert stopped < 5, stopped
    info = jobs.get(job["id"])
    assert info.state == "failed" and "the server stopped" in info.error
    assert info.done < info.total and not folder.exists()
