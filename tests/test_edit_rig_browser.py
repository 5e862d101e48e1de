"""The editor page walks a user's rig: chosen with the Rig… file input, shown walking the
path in the 3D view, refused in the status line, and back to the default dog.

Needs /usr/bin/chromium and the Python ``playwright`` package; fails, never skips.
"""

from __future__ import annotations

import os
import shutil
import tempfile
from collections.abc import Iterator
from pathlib import Path as FilePath
from typing import Any

import numpy as np
import pytest
from matplotlib.image import imread

from browser_tools import CHROMIUM, CHROMIUM_ARGS, editor, settle
from quadwalk.edit.guard import new_token
from quadwalk.edit.server import make_server
from quadwalk.path import build_path, path_graph_from_dict
from rig_fixtures import build_rig, cat_bones

pytestmark = pytest.mark.browser

SIZE = (1400, 820)
#: The screenshot is kept here for a human to look at (docs/img/editor-rig.png is a copy).
SHOT = FilePath(
    os.environ.get(
        "QUADWALK_EDITOR_RIG_SHOT", FilePath(tempfile.gettempdir()) / "quadwalk-editor-rig.png"
    )
)
TOKEN = new_token()


@pytest.fixture(scope="module")
def rigs(tmp_path_factory: pytest.TempPathFactory) -> dict[str, FilePath]:
    d = tmp_path_factory.mktemp("rigs")
    hind = ("L_thigh", "L_shin", "L_metatarsus", "L_hind_paw")
    return {
        "cat": build_rig(d / "cat.glb", cat_bones()),
        "three": build_rig(d / "three-legs.glb", [b for b in cat_bones() if b[0] not in hind]),
    }


@pytest.fixture(scope="module")
def page() -> Iterator[Any]:
    if not CHROMIUM.exists():
        raise RuntimeError(f"{CHROMIUM} is required (apt-get install -y chromium)")
    from playwright.sync_api import sync_playwright

    errors: list[str] = []
    with make_server(port=0, token=TOKEN) as srv, sync_playwright() as pw:
        browser = pw.chromium.launch(executable_path=str(CHROMIUM), args=CHROMIUM_ARGS)
        try:
            pg = browser.new_page(viewport={"width": SIZE[0], "height": SIZE[1]})
            pg.on("console", lambda m: errors.append(m.text) if m.type == "error" else None)
            pg.on("pageerror", lambda e: errors.append(str(e)))
            pg.console_errors = errors
            pg.goto(f"{srv.base_url}?token={TOKEN}")
            pg.wait_for_function(
                "window.quadwalkEditor && window.quadwalkEditor.ready", timeout=120_000
            )
            settle(pg)
            yield pg
        finally:
            browser.close()


def choose(pg: Any, file: FilePath) -> None:
    """Choose ``file`` in the Rig… file input and wait for the upload and its walk."""
    loads = editor(pg, "e.scene.loads")
    pg.locator("#rig-input").set_input_files(str(file))
    pg.wait_for_function(
        "(n) => { const e = window.quadwalkEditor; return (e.state.rig && e.scene.loads > n)"
        " || e.rigError; }",
        arg=loads,
        timeout=120_000,
    )
    settle(pg)


def pause(pg: Any) -> None:
    if pg.locator("#play").text_content() == "Pause":
        pg.locator("#play").click()


def test_a_rig_that_is_no_quadruped_is_refused_in_the_status_line(
    page: Any, rigs: dict[str, FilePath]
) -> None:
    choose(page, rigs["three"])
    msg = editor(page, "e.rigError")
    assert msg.startswith("rig not loaded: three-legs.glb: cannot find the left hind leg (LH)")
    assert page.locator("#status-msg").text_content() == msg
    assert "error" in page.locator("#status-msg").get_attribute("class")
    assert editor(page, "e.state.rig") is None
    assert editor(page, "e.scene.rig") is None  # the default dog still walks


def test_the_rig_walks_the_path_in_the_preview(
    page: Any, rigs: dict[str, FilePath], tmp_path: FilePath
) -> None:
    page.locator("#speed").fill("0.5")
    page.locator("#gait").select_option("walk")
    settle(page)
    choose(page, rigs["cat"])
    assert editor(page, "e.rigError") is None and editor(page, "e.walkError") is None
    rig = editor(page, "e.state.rig")
    assert rig["name"] == "cat.glb" and rig["bones"] == len(cat_bones())
    scene = editor(page, "e.scene")
    assert scene["rig"] == "cat.glb" and scene["bones"] == len(cat_bones())
    assert scene["tracks"] > 20 and scene["duration"] > 10
    info = page.locator("#rig-info").text_content()
    assert info.startswith(f"cat.glb: {len(cat_bones())} bones, hip 0.2")
    assert "fastest walk 1." in info and "tightest turn" in info
    assert page.locator("#status-msg").text_content() == "ok: cat.glb walks this path"
    assert page.locator("#hud").text_content().startswith(f"cat.glb · {len(cat_bones())} bones")
    assert page.locator("#size").is_disabled() and page.locator("#dl-bvh").is_disabled()
    # It walks: the root moves along the path as the clip plays.
    pause(page)
    editor(page, "e.seek(2)")
    page.wait_for_timeout(300)
    a = np.array(editor(page, "e.dog"))
    editor(page, "e.seek(9)")
    editor(page, "e.placeCamera()")
    page.wait_for_timeout(500)
    b = np.array(editor(page, "e.dog"))
    assert np.linalg.norm(b - a) > 1.5, (a, b)
    # ... on the path: the page maps the rig's file world back to the ground (rig.world).
    path = build_path(path_graph_from_dict(editor(page, "e.state.doc")))
    _, dist = path.nearest(np.stack([a, b]))
    assert np.abs(dist).max() < 0.15, dist
    png = tmp_path / "editor-rig.png"
    page.mouse.move(SIZE[0] / 2, 10)
    page.screenshot(path=str(png))
    img = imread(png)[..., :3]
    right = img[100:700, SIZE[0] // 2 + 50 :]
    assert right.std() > 0.03
    shutil.copy(png, SHOT)


def test_default_dog_button_returns_to_our_dog(page: Any) -> None:
    assert page.locator("#rig-default").is_visible()
    loads = editor(page, "e.scene.loads")
    page.locator("#rig-default").click()
    page.wait_for_function("(n) => window.quadwalkEditor.scene.loads > n", arg=loads)
    settle(page)
    assert editor(page, "e.state.rig") is None and editor(page, "e.scene.rig") is None
    assert editor(page, "e.scene.bones") != len(cat_bones())
    assert editor(page, "e.check.report.ok") is not None
    assert page.locator("#rig-info").text_content() == "the default dog"
    assert not page.locator("#rig-default").is_visible()
    assert not page.locator("#size").is_disabled() and not page.locator("#dl-bvh").is_disabled()
    # the only console errors: Chromium logging the refused upload (400)
    other = [e for e in page.console_errors if "status of 400" not in e]
    assert other == [], other
