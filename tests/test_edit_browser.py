"""The editor page in headless Chromium against a real server: draw, edit, walk.

Needs /usr/bin/chromium (Debian ``chromium``; .ci/run installs it) and the
Python ``playwright`` package; fails, never skips, without them.
"""

from __future__ import annotations

import os
import shutil
import tempfile
import threading
from collections.abc import Iterator
from pathlib import Path as FilePath
from typing import Any

import numpy as np
import pytest
from matplotlib.image import imread

from browser_tools import CHROMIUM, CHROMIUM_ARGS
from quadwalk.edit.server import make_server, server_url

SIZE = (1400, 820)
#: The screenshot is kept here for a human to look at.
SHOT = FilePath(
    os.environ.get("QUADWALK_EDITOR_SHOT", FilePath(tempfile.gettempdir()) / "quadwalk-editor.png")
)


@pytest.fixture(scope="module")
def server() -> Iterator[str]:
    srv = make_server(port=0)
    t = threading.Thread(target=srv.serve_forever, daemon=True)
    t.start()
    try:
        yield server_url(srv)
    finally:
        srv.shutdown()
        srv.server_close()


@pytest.fixture(scope="module")
def page(server: str) -> Iterator[Any]:
    if not CHROMIUM.exists():
        raise RuntimeError(f"{CHROMIUM} is required (apt-get install -y chromium)")
    from playwright.sync_api import sync_playwright

    errors: list[str] = []
    with sync_playwright() as pw:
        browser = pw.chromium.launch(executable_path=str(CHROMIUM), args=CHROMIUM_ARGS)
        try:
            pg = browser.new_page(viewport={"width": SIZE[0], "height": SIZE[1]})
            pg.on("console", lambda m: errors.append(m.text) if m.type == "error" else None)
            pg.on("pageerror", lambda e: errors.append(str(e)))
            pg.console_errors = errors
            pg.goto(server)
            pg.wait_for_function(
                "window.quadwalkEditor && window.quadwalkEditor.ready", timeout=120_000
            )
            settle(pg)
            yield pg
        finally:
            browser.close()


def settle(pg: Any) -> None:
    """Wait until the page has no path or walk request pending."""
    pg.wait_for_timeout(100)
    pg.wait_for_function("!window.quadwalkEditor.busy()", timeout=120_000)


def editor(pg: Any, expr: str) -> Any:
    return pg.evaluate(f"(() => {{ const e = window.quadwalkEditor; return {expr}; }})()")


def click_world(pg: Any, x: float, y: float) -> None:
    box = pg.locator("#editor").bounding_box()
    sx, sy = editor(pg, f"e.toScreen({x}, {y})")
    pg.mouse.click(box["x"] + sx, box["y"] + sy)


def test_page_loads_without_errors_and_draws_the_example(page: Any) -> None:
    assert page.console_errors == []
    assert editor(page, "e.state.doc.circles.length") == 8
    assert page.locator("#editor text.cnum").all_text_contents() == [f"C{i}" for i in range(1, 9)]
    labels = page.locator("#editor text.lab").all_text_contents()
    assert labels == [f"{k}{j}" for i in range(1, 9) for k, j in (("A", 2 * i - 1), ("L", 2 * i))]
    assert page.locator("#editor polyline.path").count() == 16
    assert page.locator("#editor line.cand").count() == 32
    assert page.locator("#example").input_value() == "fig2"
    assert "ok" in page.locator("#status-msg").get_attribute("class")


def test_the_3d_view_has_loaded_the_dog(page: Any) -> None:
    scene = editor(page, "e.scene")
    assert scene["loads"] >= 1 and scene["bones"] == 31
    assert scene["tracks"] == 32 and scene["triangles"] > 10_000
    check = editor(page, "e.check")
    assert check["report"]["ok"] and check["duration"] == pytest.approx(scene["duration"], 0.01)
    page.wait_for_timeout(500)
    dog = editor(page, "e.dog")  # the dog walks: it is on the path, near its start
    assert dog is not None and np.hypot(dog[0] + 10.0, dog[1] - 5.2) < 3.0


def test_toggling_one_tangent_of_a_closed_graph_shows_the_error(page: Any) -> None:
    before = editor(page, "e.path.length")
    page.locator('#editor polyline.hit[data-tangent="0"]').click()
    settle(page)
    assert editor(page, "e.state.doc.tangents[0]") == "external"
    msg = page.locator("#status-msg")
    assert "odd number" in msg.text_content() and "error" in msg.get_attribute("class")
    # the last valid path stays drawn (greyed), the dog keeps walking it
    assert page.locator("#editor polyline.path.stale").count() == 16
    assert editor(page, "e.path.length") == before
    # a second toggle makes the number of internal tangents even again: a new path
    page.locator('#tangents button[data-tangent="1"]').click()
    settle(page)
    assert editor(page, "e.state.doc.tangents.slice(0, 2)") == ["external", "external"]
    assert editor(page, "e.pathError") is None
    assert editor(page, "e.path.length") != pytest.approx(before)
    assert "ok" in msg.get_attribute("class")
    reqs = editor(page, "e.requests.filter(r => r.url === '/api/path').map(r => r.status)")
    assert reqs[-2:] == [400, 200]


def test_clicking_the_ground_adds_a_circle(page: Any) -> None:
    loads = editor(page, "e.scene.loads")
    before = editor(page, "e.path.segments.length")
    click_world(page, 0.0, 0.0)
    settle(page)
    assert editor(page, "e.state.doc.circles.length") == 9
    assert editor(page, "e.pathError") is None and editor(page, "e.walkError") is None
    assert editor(page, "e.path.segments.length") == before + 2
    assert page.locator("#editor text.cnum").count() == 9
    assert editor(page, "e.scene.loads") > loads  # the 3D view walked the new path
    walks = editor(page, "e.requests.filter(r => r.url === '/api/walk').map(r => r.status)")
    assert walks[-1] == 200


def test_dragging_a_circle_moves_it_and_the_path(page: Any) -> None:
    c0 = editor(page, "e.state.doc.circles[3].center")
    length = editor(page, "e.path.length")
    box = page.locator("#editor").bounding_box()
    sx, sy = editor(page, f"e.toScreen({c0[0]}, {c0[1]})")
    page.mouse.move(box["x"] + sx, box["y"] + sy)
    page.mouse.down()
    for k in range(1, 6):
        page.mouse.move(box["x"] + sx + 8 * k, box["y"] + sy - 4 * k)
    page.mouse.up()
    settle(page)
    c1 = editor(page, "e.state.doc.circles[3].center")
    scale = editor(page, "e.toScreen(1, 0)[0] - e.toScreen(0, 0)[0]")
    assert c1[0] - c0[0] == pytest.approx(40 / scale, abs=0.02)
    assert c1[1] - c0[1] == pytest.approx(20 / scale, abs=0.02)
    assert editor(page, "e.path.length") != pytest.approx(length)
    assert editor(page, "e.state.selected") == 3


def test_an_invalid_radius_shows_the_library_message(page: Any) -> None:
    page.locator("#sel-r").fill("0.15")
    settle(page)
    msg = page.locator("#status-msg").text_content()
    assert "minimum turning radius" in msg, msg
    page.locator("#sel-r").fill("1.5")
    settle(page)
    assert "ok" in page.locator("#status-msg").get_attribute("class")


@pytest.mark.parametrize("i", [0, 4])
def test_deleting_a_circle_keeps_the_others_senses(page: Any, i: int) -> None:
    senses = editor(page, "e.path.senses")
    n = len(senses)
    editor(page, f"e.select({i})")
    page.locator("#editor").focus()
    page.keyboard.press("Delete")
    settle(page)
    assert editor(page, "e.state.doc.circles.length") == n - 1
    assert editor(page, "e.pathError") is None
    assert editor(page, "e.path.senses") == senses[:i] + senses[i + 1 :]
    assert page.locator("#editor text.cnum").count() == n - 1


def test_screenshot(page: Any, tmp_path: FilePath) -> None:
    png = tmp_path / "editor.png"
    page.screenshot(path=str(png))
    img = imread(png)
    assert img.shape[:2] == (SIZE[1], SIZE[0])
    rgb = img[..., :3]
    assert rgb.std() > 0.05
    # the 3D view (right half) is rendered, not blank
    right = rgb[100:700, SIZE[0] // 2 + 50 :]
    assert right.std() > 0.03
    # the only console errors: Chromium logging the 400 answers of the invalid edits above
    other = [e for e in page.console_errors if "status of 400 (BAD REQUEST)" not in e]
    assert other == [] and len(page.console_errors) == 3
    shutil.copy(png, SHOT)
