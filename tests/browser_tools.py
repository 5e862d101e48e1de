"""Open a .glb in three.js in headless Chromium and screenshot it.

The page is ``tests/js/viewer.html`` with three.js from ``tests/js/node_modules``,
served from 127.0.0.1 on a free port; the model is served as ``/model.glb``.

Run by hand: ``python tests/browser_tools.py IN.glb OUT.png [seconds]``.
"""

from __future__ import annotations

import functools
import http.server
import shutil
import sys
import threading
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path as FilePath
from typing import Any

JS_DIR = FilePath(__file__).resolve().parent / "js"
CHROMIUM = FilePath("/usr/bin/chromium")
CHROMIUM_ARGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--enable-unsafe-swiftshader",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--no-first-run",
]


class _Handler(http.server.SimpleHTTPRequestHandler):
    model: FilePath

    def translate_path(self, path: str) -> str:
        if path.split("?")[0] == "/model.glb":
            return str(self.model)
        return super().translate_path(path)

    def log_message(self, format: str, *args: Any) -> None:
        pass


@contextmanager
def serve(model: FilePath) -> Iterator[str]:
    """Serve tests/js and ``model`` (as /model.glb) on 127.0.0.1; yields the base URL."""
    handler = type("Handler", (_Handler,), {"model": FilePath(model).resolve()})
    httpd = http.server.ThreadingHTTPServer(
        ("127.0.0.1", 0), functools.partial(handler, directory=str(JS_DIR))
    )
    t = threading.Thread(target=httpd.serve_forever, daemon=True)
    t.start()
    try:
        yield f"http://127.0.0.1:{httpd.server_address[1]}"
    finally:
        httpd.shutdown()
        httpd.server_close()


def screenshot_glb(
    glb: FilePath, png: FilePath, seconds: float = 1.5, size: tuple[int, int] = (960, 540)
) -> dict[str, Any]:
    """Load ``glb`` in the viewer page, play ``seconds`` of it, save a PNG screenshot.

    Returns what the page reported (``bones``, ``tracks``, ``duration``,
    ``frames``, ...) plus ``console_errors`` (console errors and page errors).
    """
    if not CHROMIUM.exists() or shutil.which(str(CHROMIUM)) is None:
        raise RuntimeError(f"{CHROMIUM} is required (apt-get install -y chromium)")
    from playwright.sync_api import sync_playwright

    errors: list[str] = []
    with serve(glb) as base, sync_playwright() as pw:
        browser = pw.chromium.launch(executable_path=str(CHROMIUM), args=CHROMIUM_ARGS)
        try:
            page = browser.new_page(viewport={"width": size[0], "height": size[1]})
            page.on("console", lambda m: errors.append(m.text) if m.type == "error" else None)
            page.on("pageerror", lambda e: errors.append(str(e)))
            w, h = size
            page.goto(f"{base}/viewer.html?model=/model.glb&seconds={seconds}&w={w}&h={h}")
            page.wait_for_function("window.quadwalk && window.quadwalk.ready", timeout=120_000)
            info = page.evaluate("window.quadwalk")
            page.locator("canvas").screenshot(path=str(png))
        finally:
            browser.close()
    info["console_errors"] = errors + list(info.get("errors", []))
    return info


if __name__ == "__main__":
    res = screenshot_glb(FilePath(sys.argv[1]), FilePath(sys.argv[2]), *map(float, sys.argv[3:4]))
    print(res)


def settle(pg: Any) -> None:
    """Wait until the editor page has no path or walk request pending."""
    pg.wait_for_timeout(100)
    pg.wait_for_function("!window.quadwalkEditor.busy()", timeout=120_000)


def editor(pg: Any, expr: str) -> Any:
    """Evaluate ``expr`` on the editor page with ``e`` bound to ``window.quadwalkEditor``."""
    return pg.evaluate(f"(() => {{ const e = window.quadwalkEditor; return {expr}; }})()")
