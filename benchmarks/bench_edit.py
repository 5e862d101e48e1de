"""Editor benchmark: ``python benchmarks/bench_edit.py``.

Edit-to-preview latency on the server side for the Fig. 2 loop, one lap: after
an edit the page asks ``POST /api/path`` (draw the path) and ``POST /api/walk``
(the dog, a GLB). Target: the two together under 100 ms. Measured three ways:
in process through the ASGI app (FastAPI's test client: parsing, validation,
walk, metrics, GLB, no network), over loopback HTTP to the real uvicorn server,
and split into its stages. Each edit moves one circle a little, so nothing is
answered from a cache but the dog's mesh (built once per dog size).
"""

from __future__ import annotations

import http.client
import json
import statistics
import time
from collections.abc import Callable

from fastapi.testclient import TestClient

from quadwalk.cli import example_file
from quadwalk.edit.server import create_app, make_server, summary, walk_spec
from quadwalk.export.gltf import gltf_document
from quadwalk.export.mesh import dog_mesh

#: The test client's base URL: the editor answers only loopback host names.
LOCAL = "http://127.0.0.1"

N = 30


def edits(n: int) -> list[dict]:
    """``n`` graph documents: Fig. 2 with C3 nudged by a millimetre more each time."""
    out = []
    for i in range(n):
        doc = json.loads(example_file("fig2").read_text())
        doc["circles"][2]["center"][0] += 0.001 * (i + 1)
        out.append(doc)
    return out


def report(name: str, ms: list[float], target: float | None = None) -> None:
    ms = sorted(ms)
    p90 = ms[int(0.9 * (len(ms) - 1))]
    goal = f"  (target < {target:.0f} ms)" if target else ""
    print(
        f"{name:<34} median {statistics.median(ms):6.1f} ms  p90 {p90:6.1f}  min {ms[0]:6.1f}{goal}"
    )


def timed(fn: Callable[[], object]) -> float:
    t0 = time.perf_counter()
    fn()
    return 1e3 * (time.perf_counter() - t0)


def main() -> None:
    docs = edits(N + 1)
    client = TestClient(create_app(), base_url=LOCAL)
    client.post("/api/walk", json={"graph": docs[-1]})  # imports, the mesh, first-call costs

    path_ms, walk_ms, both_ms = [], [], []
    for doc in docs[:N]:
        a = timed(lambda d=doc: client.post("/api/path", json=d).raise_for_status())
        b = timed(lambda d=doc: client.post("/api/walk", json={"graph": d}).raise_for_status())
        path_ms.append(a)
        walk_ms.append(b)
        both_ms.append(a + b)
    print(f"Fig. 2, one lap at 1 m/s, 30 fps; {N} edits")
    report("in process: POST /api/path", path_ms)
    report("in process: POST /api/walk (GLB)", walk_ms)
    report("in process: edit-to-preview", both_ms, 100)

    with make_server(port=0) as srv:
        conn = http.client.HTTPConnection(srv.host, srv.port, timeout=60)

        def post(url: str, body: dict) -> bytes:
            conn.request("POST", url, json.dumps(body), {"Content-Type": "application/json"})
            resp = conn.getresponse()
            data = resp.read()
            assert resp.status == 200, data[:200]
            return data

        post("/api/walk", {"graph": docs[-1]})
        http_ms, size = [], 0
        for doc in docs[:N]:
            t0 = time.perf_counter()
            post("/api/path", doc)
            size = len(post("/api/walk", {"graph": doc}))
            http_ms.append(1e3 * (time.perf_counter() - t0))
        conn.close()
    report("loopback HTTP: edit-to-preview", http_ms, 100)
    print(f"GLB of one lap: {size / 1e6:.2f} MB")

    # Where the time goes, stage by stage.
    from quadwalk.animate import walk

    stages: dict[str, list[float]] = {"validate + build path": [], "walk": [], "metrics": [],
                                      "GLB (mesh cached)": []}  # fmt: skip
    spec = walk_spec({"graph": docs[0]})
    mesh = dog_mesh(walk(spec.graph, fps=30.0).skeleton)
    for doc in docs[:N]:
        t0 = time.perf_counter()
        spec = walk_spec({"graph": doc})
        t1 = time.perf_counter()
        anim = walk(spec.graph, speed=spec.speed, gait=spec.gait, fps=30.0, size=spec.size)
        t2 = time.perf_counter()
        summary(spec, anim)
        t3 = time.perf_counter()
        b"".join(gltf_document(anim, mesh).save_to_bytes())
        t4 = time.perf_counter()
        for k, dt in zip(stages, (t1 - t0, t2 - t1, t3 - t2, t4 - t3), strict=True):
            stages[k].append(1e3 * dt)
    for k, v in stages.items():
        report(f"  stage: {k}", v)
    t = timed(lambda: dog_mesh(anim.skeleton))
    print(f"  (the mesh, built once per dog size: {t:.0f} ms)")


if __name__ == "__main__":
    main()
