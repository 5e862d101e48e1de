"""The editor's API docs (/docs, Swagger UI served from the package) in headless Chromium.

Needs /usr/bin/chromium (Debian ``chromium``; .ci/run installs it); fails, never skips.
"""

from __future__ import annotations

import os
import tempfile
from pathlib import Path as FilePath

import pytest

from browser_tools import CHROMIUM, CHROMIUM_ARGS
from quadwalk.edit.guard import new_token
from quadwalk.edit.server import make_server

#: Needs Chromium: ``pytest -m 'not browser'`` leaves these out where it is missing.
pytestmark = pytest.mark.browser

TOKEN = new_token()

SHOT = FilePath(
    os.environ.get("QUADWALK_DOCS_SHOT", FilePath(tempfile.gettempdir()) / "quadwalk-api-docs.png")
)


def test_api_docs_render_offline_with_every_endpoint() -> None:
    from playwright.sync_api import sync_playwright

    assert CHROMIUM.exists(), f"{CHROMIUM} is required (apt-get install -y chromium)"
    errors: list[str] = []
    outside: list[str] = []
    with make_server(port=0, token=TOKEN) as srv, sync_playwright() as pw:
        browser = pw.chromium.launch(executable_path=str(CHROMIUM), args=CHROMIUM_ARGS)
        try:
            page = browser.new_page(viewport={"width": 1200, "height": 1400})
            page.on("console", lambda m: errors.append(m.text) if m.type == "error" else None)
            page.on("pageerror", lambda e: errors.append(str(e)))
            page.on(
                "request",
                lambda r: (
                    None if r.url.startswith((srv.base_url, "data:")) else outside.append(r.url)
                ),
            )
            page.goto(f"{srv.base_url}docs?token={TOKEN}")  # Swagger's fetches carry the cookie
            page.wait_for_selector(".opblock-summary-path", timeout=60_000)
            paths = page.locator(".opblock-summary-path").all_inner_texts()
            title = page.locator(".title").first.inner_text()
            page.screenshot(path=str(SHOT), full_page=False)
        finally:
            browser.close()
    assert "quadwalk editor API" in title
    for p in ("/api/path", "/api/walk", "/api/check", "/api/bvh", "/api/render",
              "/api/render/{job_id}", "/api/route", "/api/save"):  # fmt: skip
        assert p in paths, (p, paths)
    assert errors == [] and outside == [], (errors, outside)
