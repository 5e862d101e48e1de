"""The editor as an attacker and a careless user meet it: foreign hosts and pages, tokens,
floods of renders, huge numbers, fuzzed bodies, and stopping it mid-work (issue 12)."""

from __future__ import annotations

import contextlib
import http.client
import json
import os
import re
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path as FilePath

import pytest
from fastapi.testclient import TestClient
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from edit_tools import LOCAL, fig2, local_client, short_open
from quadwalk.edit.guard import AccessPolicy, cookie_name, host_name
from quadwalk.edit.limits import ServerLimits
from quadwalk.edit.server import EditorServer, create_app, shutdown_app

HUGE = 10**400  # json.dumps writes all 401 digits; Python parses it back as an int


@pytest.fixture(scope="module")
def client() -> TestClient:
    return local_client()


def post(c: TestClient, url: str, body: object, **headers: str):
    data = body if isinstance(body, bytes | str) else json.dumps(body)
    h = {"Content-Type": "application/json"} | {k.replace("_", "-"): v for k, v in headers.items()}
    return c.post(url, content=data, headers=h)


# ------------------------------------------------------------------ 1. Host, Origin, token


@pytest.mark.parametrize(
    "host", ["evil.example:8000", "attacker.com", "localhost.evil.example", "127.0.0.1.nip.io"]
)
def test_foreign_host_is_refused_before_anything_runs(client: TestClient, host: str) -> None:
    for r in (client.get("/api/initial", headers={"Host": host}),
              client.get("/", headers={"Host": host}),
              post(client, "/api/path", fig2(), Host=host)):  # fmt: skip
        assert r.status_code == 403, (host, r.status_code)
        assert "is not allowed" in r.json()["error"] and "circles" not in r.text.split('"error"')[0]
        assert "--allow-host" in r.json()["error"]


@pytest.mark.parametrize("host", ["127.0.0.1:8000", "localhost:8000", "[::1]:8000", "LOCALHOST"])
def test_loopback_names_are_answered(client: TestClient, host: str) -> None:
    assert client.get("/api/initial", headers={"Host": host}).status_code == 200


def test_policy_for_listen_host_and_allow_host() -> None:
    assert host_name("[::1]:8000") == "::1" and host_name("Example.COM:80") == "example.com"
    p = AccessPolicy.for_listen("192.168.1.5", ["studio.lan"])
    assert p.host_allowed("192.168.1.5:8000") and p.host_allowed("studio.lan:8000")
    assert not p.host_allowed("10.0.0.1:8000") and not p.host_allowed("evil.example")
    everywhere = AccessPolicy.for_listen("0.0.0.0")
    # Every interface: IP literals are how other machines reach it; names can be rebound.
    assert everywhere.host_allowed("10.1.2.3:8000") and everywhere.host_allowed("[fe80::1]:80")
    assert not everywhere.host_allowed("evil.example:8000")
    assert AccessPolicy.for_listen("127.0.0.1", ["*"]).host_allowed("anything.example")
    assert not AccessPolicy().host_allowed(None)


@pytest.mark.parametrize(
    "url", ["/api/path", "/api/walk", "/api/check", "/api/bvh", "/api/render", "/api/route",
            "/api/save"],
)  # fmt: skip
def test_cross_origin_simple_posts_are_refused(client: TestClient, url: str) -> None:
    body = (
        {"graph": short_open()}
        if url not in ("/api/path", "/api/save", "/api/route")
        else ({"points": [[0, 0], [4, 1]]} if url == "/api/route" else short_open())
    )
    # What a foreign page can send without a preflight: text/plain, its own Origin.
    r = post(client, url, body, Origin="http://evil.example")
    assert r.status_code == 403 and "cross-origin" in r.json()["error"], url
    r = post(client, url, body, Content_Type="text/plain")
    assert r.status_code == 415 and "application/json" in r.json()["error"], url
    r = post(client, url, body, Sec_Fetch_Site="cross-site")
    assert r.status_code == 403, url
    r = post(client, url, body, Origin="null")
    assert r.status_code == 403, url
    # The editor's own page: same origin.
    ok = post(client, url, body, Origin="http://127.0.0.1", Sec_Fetch_Site="same-origin")
    assert ok.status_code in (200, 202), (url, ok.status_code, ok.text[:200])


def test_token_is_required_then_kept_in_a_cookie() -> None:
    token = "s3cret-token"
    c = TestClient(create_app(policy=AccessPolicy(token=token)), base_url=LOCAL)
    assert c.get("/api/initial").status_code == 403
    assert "token" in c.get("/").json()["error"]
    assert c.get("/static/app.js").status_code == 200  # the page's code is not a secret
    # A wrong token on a public file is answered, but never with the real one in a cookie.
    guess = c.get("/static/app.js?token=guess")
    assert guess.status_code == 200 and token not in str(guess.headers)
    assert c.get("/api/initial").status_code == 403
    assert c.get("/api/initial", headers={"Authorization": f"token {token}"}).status_code == 200
    assert c.get("/api/initial", headers={"Authorization": "token wrong"}).status_code == 403
    assert post(c, "/api/path", fig2(), Authorization=f"Bearer {token}").status_code == 200
    page = c.get(f"/?token={token}")
    assert page.status_code == 200 and b"app.js" in page.content
    cookie = page.headers["set-cookie"]
    assert "HttpOnly" in cookie and "SameSite=Strict" in cookie
    # The test client keeps the cookie, as the browser does: the page's requests carry it.
    assert c.cookies.get(cookie_name(None)) == token or token in cookie
    assert c.get("/api/initial").status_code == 200
    assert post(c, "/api/path", fig2()).status_code == 200


def test_cli_prints_a_url_with_a_token(tmp_path: FilePath) -> None:
    with running_editor(tmp_path, token=True) as (_proc, url):
        assert re.search(r"\?token=[\w-]{20,}", url), url
        host, port = url.split("//")[1].split("/")[0].split(":")
        status, _ = http_request(host, int(port), "GET", "/api/initial")
        assert status == 403
        path = "/" + url.split("/", 3)[3]
        status, _ = http_request(host, int(port), "GET", path)
        assert status == 200


# ------------------------------------------------------------------ 2. render flood


def rss_mb() -> float:
    for line in FilePath("/proc/self/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1]) / 1024
    raise AssertionError("no VmRSS")


def test_a_flood_of_renders_is_answered_429_with_memory_bounded() -> None:
    limits = ServerLimits(max_queued_renders=2)
    with TestClient(create_app(limits=limits), base_url=LOCAL) as c:
        body = {"graph": fig2(), "width": 1920, "height": 1080, "laps": 4}
        before = rss_mb()
        codes, retry = [], []
        for _ in range(40):
            r = post(c, "/api/render", body)
            codes.append(r.status_code)
            if r.status_code == 429:
                retry.append(int(r.headers["Retry-After"]))
                assert "already waiting (at most 2)" in r.json()["error"]
        grown = rss_mb() - before
        assert codes.count(202) <= 3 and codes.count(429) >= 37, codes  # 1 running + 2 queued
        assert all(1 <= s <= 3600 for s in retry) and max(retry) > 10  # minutes of 1080p
        assert grown < 300, f"RSS grew {grown:.0f} MB"
    # Stopping drops the queue and cancels the running one.
    jobs = c.app.state.jobs
    assert all(j.state == "failed" for j in jobs.jobs.values())


def test_render_stays_within_the_disk_budget() -> None:
    limits = ServerLimits(max_render_disk=20_000)  # 20 kB: a few frames of video
    with TestClient(create_app(limits=limits), base_url=LOCAL) as c:
        r = post(c, "/api/render", {"graph": fig2(), "width": 640, "height": 360})
        assert r.status_code == 202
        info = wait_done(c, r.json()["status_url"])
        assert info["state"] == "failed" and "disk budget of 0 MB" in info["error"], info
        assert c.app.state.jobs.disk_used() == 0  # the partial video is gone


def test_finished_videos_expire() -> None:
    limits = ServerLimits(render_keep_seconds=0.3)
    with TestClient(create_app(limits=limits), base_url=LOCAL) as c:
        r = post(c, "/api/render", {"graph": short_open(), "width": 96, "height": 64})
        info = wait_done(c, r.json()["status_url"])
        assert info["state"] == "done"
        deadline = time.monotonic() + 10
        while c.get(info["status_url"]).json()["state"] != "expired":
            assert time.monotonic() < deadline, "the video was never deleted"
            time.sleep(0.05)
        assert list(c.app.state.folder_path.iterdir()) == []
        assert c.get(info["url"]).status_code == 410


def wait_done(c: TestClient, url: str, timeout: float = 120) -> dict:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        info = c.get(url).json()
        if info["state"] in ("done", "failed"):
            return info
        time.sleep(0.05)
    raise AssertionError("render did not finish")


# ------------------------------------------------------------------ 5. no 5xx


@pytest.mark.parametrize(
    ("url", "body", "field"),
    [
        ("/api/walk", {"graph": short_open(), "laps": HUGE}, "laps"),
        ("/api/walk", {"graph": short_open(), "speed": HUGE}, "speed"),
        ("/api/check", {"graph": short_open(), "size": -HUGE}, "size"),
        ("/api/render", {"graph": short_open(), "width": HUGE}, "width"),
        ("/api/render", {"graph": short_open(), "height": HUGE},
         "height"),
        ("/api/route", {"points": [[HUGE, 0], [4, 1]]}, "points[0]"),
        ("/api/route", {"points": [[0, 0], [4, 1]], "start_heading": HUGE}, "start_heading"),
        ("/api/route", {"points": [[0, 0], [4, 1]], "margin": HUGE}, "margin"),
        ("/api/route", {"points": [[0, 0], [4, 1]], "min_radius": HUGE}, "min_radius"),
        ("/api/path", {"circles": [{"center": [0, 0], "radius": HUGE},
                                   {"center": [3, 0], "radius": 1}]}, "circles[0].radius"),
    ],
)  # fmt: skip
def test_huge_numbers_are_400_naming_the_field(
    client: TestClient, url: str, body: dict, field: str
) -> None:
    r = post(client, url, body)
    assert r.status_code == 400, (r.status_code, r.text[:300])
    assert r.json()["field"] == field, r.json()
    assert len(r.json()["error"]) < 200  # the 401 digits are not echoed back


def test_huge_obstacle_radius_is_a_4xx(client: TestClient) -> None:
    body = {"points": [[0, 0], [8, 0]], "obstacles": [{"center": [4, 0], "radius": HUGE}]}
    r = post(client, "/api/route", body)
    assert 400 <= r.status_code < 500 and "obstacle 1" in r.json()["error"], r.text[:300]


@pytest.mark.parametrize(
    "url", ["/api/path", "/api/walk", "/api/check", "/api/bvh", "/api/render", "/api/route",
            "/api/save"],
)  # fmt: skip
def test_integers_beyond_python_conversion_are_400(client: TestClient, url: str) -> None:
    r = post(client, url, '{"laps": 1' + "0" * 5000 + "}")
    assert r.status_code == 400 and "too many digits" in r.json()["error"]


def _mutations() -> st.SearchStrategy:
    """Valid bodies of each endpoint with one value replaced by something hostile."""
    hostile = st.one_of(
        st.integers(min_value=-(10**500), max_value=10**500),
        st.floats(allow_nan=False, allow_infinity=False),
        st.text(max_size=5), st.booleans(), st.none(),
        st.lists(st.integers(), max_size=3), st.dictionaries(st.text(max_size=3), st.integers(),
                                                             max_size=2),
    )  # fmt: skip
    walk = {"graph": short_open(), "speed": 1.0, "gait": "walk", "size": 1.0, "laps": 1.0}
    render = walk | {"width": 96, "height": 64, "camera": "top"}
    route = {"points": [[0, 0], [5, 1], [9, 0]], "min_radius": 1.0, "start_heading": 0.0,
             "goal_heading": 10.0, "margin": 0.2, "corners": False,
             "obstacles": [{"center": [5, -2], "radius": 0.5},
                           {"polygon": [[2, 2], [3, 2], [3, 3]]}]}  # fmt: skip
    graph = short_open() | {"start_angle": 10.0, "end_angle": 20.0, "first_sense": "cw"}
    cases = [("/api/walk", walk), ("/api/check", walk), ("/api/bvh", walk),
             ("/api/render", render), ("/api/route", route), ("/api/path", graph),
             ("/api/save", graph)]  # fmt: skip

    def paths(doc: object, prefix: tuple = ()) -> list[tuple]:
        out = [prefix]
        if isinstance(doc, dict):
            for k, v in doc.items():
                out += paths(v, (*prefix, k))
        elif isinstance(doc, list):
            for i, v in enumerate(doc):
                out += paths(v, (*prefix, i))
        return out

    @st.composite
    def one(draw: st.DrawFn) -> tuple[str, object]:
        url, base = draw(st.sampled_from(cases))
        doc = json.loads(json.dumps(base))
        where = draw(st.sampled_from(paths(doc)[1:]))
        value = draw(hostile)
        node = doc
        for k in where[:-1]:
            node = node[k]
        node[where[-1]] = value
        return url, doc

    return one()


@pytest.fixture(scope="module")
def fuzz_client():
    """An app whose queue takes every valid render the fuzz sends; stopped afterwards so
    that no queued render runs on behind the rest of the suite."""
    c = local_client(limits=ServerLimits(max_queued_renders=1000))
    yield c
    shutdown_app(c.app)


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(case=_mutations())
def test_fuzzed_bodies_never_get_a_5xx(fuzz_client: TestClient, case: tuple[str, object]) -> None:
    url, doc = case
    r = post(fuzz_client, url, doc)
    assert r.status_code < 500, (url, doc, r.status_code, r.text[:300])
    if r.status_code >= 400:
        assert r.json()["error"], r.text


def test_a_bug_is_a_json_500_and_the_connection_stays_usable() -> None:
    import socket

    app = create_app()

    @app.get("/api/boom")
    async def boom() -> None:
        raise RuntimeError("planted bug")

    sock = socket.create_server(("127.0.0.1", 0))
    with EditorServer(app, sock) as srv:
        conn = http.client.HTTPConnection("127.0.0.1", srv.port, timeout=30)
        for _ in range(3):  # the same keep-alive connection, again and again
            conn.request("GET", "/api/boom")
            r = conn.getresponse()
            body = json.loads(r.read())
            assert r.status == 500 and "planted bug" in body["error"]
            conn.request("POST", "/api/path", json.dumps(fig2()),
                         {"Content-Type": "application/json"})  # fmt: skip
            r = conn.getresponse()
            assert r.status == 200 and json.loads(r.read())["segments"]
            conn.request("POST", "/api/walk", '{"graph": 1' + "0" * 400 + "}",
                         {"Content-Type": "application/json"})  # fmt: skip
            r = conn.getresponse()
            assert r.status == 400 and r.read()
        conn.close()


# ------------------------------------------------------------------ 4. stopping


def http_request(
    host: str, port: int, method: str, path: str, body: object = None, timeout: float = 30
) -> tuple[int, bytes]:
    conn = http.client.HTTPConnection(host, port, timeout=timeout)
    data = None if body is None else json.dumps(body)
    conn.request(method, path, data, {"Content-Type": "application/json"} if data else {})
    r = conn.getresponse()
    out = r.status, r.read()
    conn.close()
    return out


class running_editor:  # noqa: N801  (a context manager used like a function)
    """``quadwalk edit --port 0`` in a subprocess with its own TMPDIR; yields (proc, url)."""

    def __init__(self, tmp: FilePath, token: bool = False) -> None:
        self.tmp = tmp
        self.token = token

    def __enter__(self) -> tuple[subprocess.Popen, str]:
        (self.tmp / "t").mkdir(exist_ok=True)
        env = os.environ | {"TMPDIR": str(self.tmp / "t")}
        args = [sys.executable, "-m", "quadwalk.cli", "edit", "--port", "0"]
        self.proc = subprocess.Popen(
            args + ([] if self.token else ["--no-token"]), env=env, text=True,
            stdout=subprocess.PIPE, stderr=subprocess.PIPE,
        )  # fmt: skip
        line = self.proc.stdout.readline()
        m = re.search(r"(http://\S+)", line)
        assert m, (line, self.proc.stderr.read() if self.proc.poll() is not None else "")
        return self.proc, m[1]

    def __exit__(self, *exc: object) -> None:
        if self.proc.poll() is None:
            self.proc.kill()
        self.proc.wait(10)


def _hard_route() -> dict:
    """The heaviest route the server accepts: many polygons between start and goal."""
    obstacles = []
    for i in range(12):
        for j in range(12):
            x, y = 3 + 3 * i, -18 + 3 * j
            obstacles.append({"polygon": [[x, y], [x + 1.2, y + 0.1], [x + 0.5, y + 1.1]]})
    return {"points": [[0, 0], [40, 1]], "min_radius": 0.5, "obstacles": obstacles}


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
@pytest.mark.parametrize("work", ["render", "route"])
def test_the_server_ends_within_2s_of_a_signal_and_leaves_nothing(
    tmp_path: FilePath, sig: int, work: str
) -> None:
    with running_editor(tmp_path) as (proc, url):
        host, port = url.split("//")[1].split("/")[0].split(":")
        port = int(port)
        if work == "render":
            body = {"graph": fig2(), "width": 1280, "height": 720, "laps": 2}
            status, job = http_request(host, port, "POST", "/api/render", body, timeout=120)
            assert status == 202, job
            status_url = json.loads(job)["status_url"]
            deadline = time.monotonic() + 120
            while json.loads(http_request(host, port, "GET", status_url)[1])["done"] < 3:
                assert time.monotonic() < deadline, "the render never got under way"
                time.sleep(0.05)
            assert list((tmp_path / "t").glob("quadwalk-edit-*/.*.mp4")), "no partial video"
        else:
            answered = threading.Event()

            def route() -> None:
                with contextlib.suppress(OSError, http.client.HTTPException):
                    http_request(host, port, "POST", "/api/route", _hard_route(), timeout=60)
                    answered.set()

            threading.Thread(target=route, daemon=True).start()
            time.sleep(0.3)  # the route is being planned (it takes about a second)
            assert not answered.is_set(), "the route was done before the signal"
        t0 = time.monotonic()
        proc.send_signal(sig)
        proc.wait(10)
        took = time.monotonic() - t0
    assert took < 2.0, f"{signal.Signals(sig).name} took {took:.2f} s"
    assert proc.returncode == 0, proc.stderr.read()
    assert list((tmp_path / "t").iterdir()) == [], list((tmp_path / "t").rglob("*"))
