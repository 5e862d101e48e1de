"""Editor under load: ``python benchmarks/bench_edit_load.py``.

Latency of concurrent requests to a real ``quadwalk edit`` server (its own
process, as users run it): 100 concurrent ``POST /api/path`` and 20
concurrent ``POST /api/walk`` of the Fig. 2 loop, p50 and p95 of the whole
request as each client sees it; ``ROUNDS`` rounds, figures from all of them.
Also the cost of the guard: requests refused for a foreign Host.

``QUADWALK_SRC=/other/checkout/src`` runs the server from another checkout
(for before/after figures on the same machine, in the same run).
"""

from __future__ import annotations

import http.client
import json
import os
import re
import statistics
import subprocess
import sys
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path as FilePath

ROOT = FilePath(__file__).resolve().parents[1]
ROUNDS = 3


def start_server() -> tuple[subprocess.Popen, int, dict[str, str]]:
    env = dict(os.environ)
    if "QUADWALK_SRC" in env:
        env["PYTHONPATH"] = env["QUADWALK_SRC"]
    proc = subprocess.Popen(
        [sys.executable, "-m", "quadwalk.cli", "edit", "--port", "0"],
        env=env, stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True,
    )  # fmt: skip
    line = proc.stdout.readline()
    m = re.search(r"http://127\.0\.0\.1:(\d+)/(\?token=([\w-]+))?", line)
    if not m:
        proc.kill()
        raise RuntimeError(f"the editor did not start: {line!r}")
    headers = {"Content-Type": "application/json"}
    if m[3]:
        headers["Authorization"] = f"token {m[3]}"
    return proc, int(m[1]), headers


def request(port: int, url: str, body: bytes, headers: dict[str, str]) -> tuple[float, int]:
    t0 = time.perf_counter()
    conn = http.client.HTTPConnection("127.0.0.1", port, timeout=300)
    conn.request("POST", url, body, headers)
    resp = conn.getresponse()
    resp.read()
    conn.close()
    return time.perf_counter() - t0, resp.status


def burst(port: int, n: int, url: str, body: bytes, headers: dict[str, str]) -> list[float]:
    with ThreadPoolExecutor(max_workers=n) as pool:
        results = list(pool.map(lambda _: request(port, url, body, headers), range(n)))
    bad = [s for _, s in results if s != 200]
    if bad and url != "/api/path?foreign":
        raise RuntimeError(f"{url}: {len(bad)} answers were not 200: {bad[:5]}")
    return [t for t, _ in results]


def pct(values: list[float], q: float) -> float:
    v = sorted(values)
    return v[min(len(v) - 1, round(q * (len(v) - 1)))]


def main() -> None:
    fig2 = json.loads((ROOT / "src/quadwalk/examples/fig2.json").read_text())
    graph = json.dumps(fig2).encode()
    walk = json.dumps({"graph": fig2}).encode()
    proc, port, headers = start_server()
    try:
        request(port, "/api/walk", walk, headers)  # first-call costs: imports, the dog's mesh
        paths, walks = [], []
        for _ in range(ROUNDS):
            paths += burst(port, 100, "/api/path", graph, headers)
            walks += burst(port, 20, "/api/walk", walk, headers)
        foreign = headers | {"Host": "evil.example"}
        refused = burst(port, 100, "/api/path?foreign", graph, foreign)
    finally:
        proc.terminate()
        proc.wait(10)
    src = os.environ.get("QUADWALK_SRC", str(ROOT / "src"))
    print(f"server from {src}; Fig. 2, one lap at 1 m/s; {ROUNDS} rounds")
    for name, v in (("100 concurrent POST /api/path", paths),
                    ("20 concurrent POST /api/walk", walks),
                    ("100 concurrent, foreign Host (403)", refused)):  # fmt: skip
        print(
            f"{name:<36} p50 {pct(v, 0.5):6.3f} s  p95 {pct(v, 0.95):6.3f} s  "
            f"mean {statistics.fmean(v):6.3f} s"
        )


if __name__ == "__main__":
    main()
