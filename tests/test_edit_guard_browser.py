"""Foreign pages against the editor in headless Chromium: what an attacker's page can do.

Two attacks, run by a real browser: a page of another origin posting
"simple" requests (no preflight) to the editor, and DNS rebinding (a name the
attacker controls resolving to 127.0.0.1, simulated with Chromium's host
resolver rules). The editor's own page keeps working meanwhile. Needs
/usr/bin/chromium; fails, never skips, without it.
"""

from __future__ import annotations

import http.server
import json
import threading
from collections.abc import Iterator
from contextlib import contextmanager
from typing import Any

import pytest

from browser_tools import CHROMIUM, CHROMIUM_ARGS
from quadwalk.cli import example_file
from quadwalk.edit.server import make_server

#: Needs Chromium: ``pytest -m 'not browser'`` leaves these out where it is missing.
pytestmark = pytest.mark.browser

ATTACK = """<!doctype html><meta charset="utf-8"><title>attacker</title><script>
window.results = {};
async function attack(editor) {
  const graph = %(graph)s;
  const body = JSON.stringify({graph, width: 1920, height: 1080, laps: 4});
  const targets = [["render", "api/render"], ["walk", "api/walk"], ["route", "api/route"]];
  for (const [name, url] of targets) {
    try {  // what a page may send without asking: text/plain, no-cors
      await fetch(editor + url, {method: "POST", mode: "no-cors", body,
                                 headers: {"Content-Type": "text/plain"}});
      window.results[name] = "sent";
    } catch (e) { window.results[name] = "blocked: " + e; }
  }
  try {  // reading the user's file needs CORS, which the editor never grants
    const r = await fetch(editor + "api/initial");
    window.results.read = "read " + (await r.text()).slice(0, 40);
  } catch (e) { window.results.read = "blocked"; }
  window.results.done = true;
}
</script>"""


@contextmanager
def attacker_site() -> Iterator[int]:
    """A page of another origin (its own port) on 127.0.0.1; yields the port."""
    page = (ATTACK % {"graph": example_file("fig2").read_text()}).encode()

    class Handler(http.server.BaseHTTPRequestHandler):
        def do_GET(self) -> None:
            self.send_response(200)
            self.send_header("Content-Type", "text/html")
            self.send_header("Content-Length", str(len(page)))
            self.end_headers()
            self.wfile.write(page)

        def log_message(self, format: str, *args: Any) -> None:
            pass

    httpd = http.server.ThreadingHTTPServer(("127.0.0.1", 0), Handler)
    threading.Thread(target=httpd.serve_forever, daemon=True).start()
    try:
        yield httpd.server_address[1]
    finally:
        httpd.shutdown()
        httpd.server_close()


def test_foreign_pages_cannot_drive_or_read_the_editor() -> None:
    from playwright.sync_api import sync_playwright

    assert CHROMIUM.exists(), f"{CHROMIUM} is required (apt-get install -y chromium)"
    with make_server(port=0) as srv, attacker_site() as evil_port, sync_playwright() as pw:
        jobs = srv.app.state.jobs
        rules = "--host-resolver-rules=MAP evil.example 127.0.0.1, MAP rebind.example 127.0.0.1"
        browser = pw.chromium.launch(executable_path=str(CHROMIUM), args=[*CHROMIUM_ARGS, rules])
        try:
            # 1. Cross-origin: the attacker's page on another port posts to the editor.
            evil = browser.new_page()
            evil.goto(f"http://evil.example:{evil_port}/")
            evil.evaluate(f"attack({json.dumps(srv.base_url)})")
            evil.wait_for_function("window.results.done", timeout=60_000)
            results = evil.evaluate("window.results")
            # 2. DNS rebinding: the attacker's name now points at the editor's port.
            rebound = browser.new_page()
            reply = rebound.goto(f"http://rebind.example:{srv.port}/api/initial")
            rebound_status, rebound_text = reply.status, rebound.inner_text("body")
            # Meanwhile the editor's own page works.
            own = browser.new_page()
            own.goto(srv.url)
            own.wait_for_function(
                "window.quadwalkEditor && window.quadwalkEditor.ready", timeout=120_000
            )
            own_segments = own.evaluate("window.quadwalkEditor.path.segments.length")
        finally:
            browser.close()
    assert all(results[k] == "sent" for k in ("render", "walk", "route")), results
    assert jobs.jobs == {}, "a foreign page started a render"  # refused before it ran
    assert results["read"] == "blocked", results
    assert rebound_status == 403 and "is not allowed" in rebound_text, rebound_text
    assert '"circles"' not in rebound_text.split("error")[0]  # nothing of the user's file
    assert own_segments > 10
