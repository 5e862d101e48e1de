"""The editor page in headless Chromium against a real server: draw, edit, walk, download.

Needs /usr/bin/chromium (Debian ``chromium``; .ci/run installs it) and the
Python ``playwright`` package; fails, never skips, without them.
"""

from __future__ import annotations

import json
import os
import re
import shutil
import tempfile
import urllib.error
import urllib.request
from collections.abc import Iterator
from pathlib import Path as FilePath
from typing import Any

import numpy as np
import pytest
from matplotlib.image import imread

from browser_tools import CHROMIUM, CHROMIUM_ARGS, editor, settle
from quadwalk.edit.guard import new_token
from quadwalk.edit.server import make_server
from quadwalk.path import build_path, load_path_graph, path_graph_from_dict
from quadwalk.route.obstacles import inflate, obstacles_from_json, points_in_polygon

#: Needs Chromium: ``pytest -m 'not browser'`` leaves these out where it is missing.
pytestmark = pytest.mark.browser

SIZE = (1400, 820)
#: The screenshot is kept here for a human to look at.
SHOT = FilePath(
    os.environ.get("QUADWALK_EDITOR_SHOT", FilePath(tempfile.gettempdir()) / "quadwalk-editor.png")
)
#: ... and the page showing an impossible layout in red.
ERROR_SHOT = SHOT.with_name(SHOT.stem + "-error.png")


#: The editor runs as `quadwalk edit` runs it: with a token, which the page gets from its URL.
TOKEN = new_token()


@pytest.fixture(scope="module")
def server() -> Iterator[str]:
    with make_server(port=0, token=TOKEN) as srv:
        yield srv.base_url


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
            pg.goto(f"{server}?token={TOKEN}")  # then the cookie carries it
            pg.wait_for_function(
                "window.quadwalkEditor && window.quadwalkEditor.ready", timeout=120_000
            )
            settle(pg)
            # The tests drive a paused editor: a playing one draws the 3D view every frame,
            # which in software WebGL keeps the main thread busy and every Playwright action
            # waiting for it. The tests that need the dog walking press Play themselves.
            set_playing(pg, False)
            yield pg
        finally:
            browser.close()


def set_playing(pg: Any, on: bool) -> None:
    """Play or pause the walk with the page's button."""
    button = pg.locator("#play")
    if (button.text_content() == "Pause") != on:
        button.click()
    assert button.text_content() == ("Pause" if on else "Play")
    assert editor(pg, "e.playing()") == on


def click_world(pg: Any, x: float, y: float) -> None:
    box = pg.locator("#editor").bounding_box()
    sx, sy = editor(pg, f"e.toScreen({x}, {y})")
    pg.mouse.click(box["x"] + sx, box["y"] + sy)


def drag_world(pg: Any, a: list[float], b: list[float], steps: int = 6) -> None:
    """Drag with the mouse from world point ``a`` to ``b`` in the top view."""
    sa, sb = editor(pg, f"[e.toScreen({a[0]}, {a[1]}), e.toScreen({b[0]}, {b[1]})]")
    drag_screen(pg, sa, sb, steps)


def drag_screen(pg: Any, a: list[float], b: list[float], steps: int = 6) -> None:
    """Drag from pixel ``a`` to pixel ``b`` of the top view in ``steps`` pointer moves."""
    box = pg.locator("#editor").bounding_box()
    (ax, ay), (bx, by) = a, b
    pg.mouse.move(box["x"] + ax, box["y"] + ay)
    pg.mouse.down()
    for k in range(1, steps + 1):
        f = k / steps
        pg.mouse.move(box["x"] + ax + f * (bx - ax), box["y"] + ay + f * (by - ay))
    pg.mouse.up()


def download(pg: Any, button: str, timeout: float = 30_000) -> tuple[str, bytes]:
    """Click ``button``; the suggested name and the bytes of the download it starts."""
    with pg.expect_download(timeout=timeout) as dl:
        pg.locator(button).click()
    return dl.value.suggested_filename, FilePath(dl.value.path()).read_bytes()


def bad_circles(pg: Any) -> list[int]:
    """Indices (0-based) of the circles drawn red in the top view."""
    return pg.eval_on_selector_all(
        "#editor circle.circle.bad", "els => els.map(e => +e.dataset.circle)"
    )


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
    dog = editor(page, "e.dog")  # paused just after it loaded: on the path, near its start
    assert dog is not None and np.hypot(dog[0] + 10.0, dog[1] - 5.2) < 3.0
    # paused, the 3D view draws nothing; playing, the dog walks on
    renders, t0 = editor(page, "e.renders"), editor(page, "e.time()")
    page.wait_for_timeout(500)
    assert editor(page, "e.renders") == renders and editor(page, "e.time()") == t0
    set_playing(page, True)
    page.wait_for_function(f"window.quadwalkEditor.time() > {t0 + 0.5}")
    set_playing(page, False)
    assert editor(page, "e.renders") > renders
    walked = np.subtract(editor(page, "e.dog"), dog)
    assert 0.2 < np.hypot(*walked) < 3.0


def test_toggling_one_tangent_of_a_closed_graph_shows_the_error(page: Any) -> None:
    before = editor(page, "e.path.length")
    page.locator('#editor polyline.hit[data-tangent="0"]').click()
    settle(page)
    assert editor(page, "e.state.doc.tangents[0]") == "external"
    msg = page.locator("#status-msg")
    assert "odd number" in msg.text_content() and "error" in msg.get_attribute("class")
    # the answer names the tangents as a whole (switching any one of them fixes it), no circle
    assert editor(page, "e.pathProblem.field") == "tangents"
    assert editor(page, "e.pathProblem.circles") == [] and bad_circles(page) == []
    assert "bad" in page.locator("#tangents").get_attribute("class")
    # the last valid path stays drawn (greyed), and the dog of it stays in the 3D view
    assert page.locator("#editor polyline.path.stale").count() == 16
    assert editor(page, "e.path.length") == before
    # a second toggle makes the number of internal tangents even again: a new path
    page.locator('#tangents button[data-tangent="1"]').click()
    settle(page)
    assert editor(page, "e.state.doc.tangents.slice(0, 2)") == ["external", "external"]
    assert editor(page, "e.pathError") is None
    assert editor(page, "e.path.length") != pytest.approx(before)
    assert "ok" in msg.get_attribute("class")
    assert bad_circles(page) == [] and page.locator("#editor .errmsg").count() == 0
    assert "bad" not in (page.locator("#tangents").get_attribute("class") or "")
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
    sx, sy = editor(page, f"e.toScreen({c0[0]}, {c0[1]})")
    drag_screen(page, [sx, sy], [sx + 40, sy - 20], steps=5)
    settle(page)
    c1 = editor(page, "e.state.doc.circles[3].center")
    scale = editor(page, "e.toScreen(1, 0)[0] - e.toScreen(0, 0)[0]")
    assert c1[0] - c0[0] == pytest.approx(40 / scale, abs=0.02)
    assert c1[1] - c0[1] == pytest.approx(20 / scale, abs=0.02)
    assert editor(page, "e.path.length") != pytest.approx(length)
    assert editor(page, "e.state.selected") == 3


def test_undo_takes_back_a_whole_drag_and_redo_replays_it(page: Any) -> None:
    moved = editor(page, "e.state.doc.circles[3].center")
    length = editor(page, "e.path.length")
    past = editor(page, "e.history().past")
    c = editor(page, "e.state.doc.circles[2].center")
    sx, sy = editor(page, f"e.toScreen({c[0]}, {c[1]})")
    drag_screen(page, [sx, sy], [sx, sy + 21], steps=7)  # seven pointer moves, one edit
    settle(page)
    assert editor(page, "e.history().past") == past + 1
    assert editor(page, "e.state.doc.circles[2].center") != c
    page.locator("#undo").click()
    settle(page)
    assert editor(page, "e.state.doc.circles[2].center") == c
    assert editor(page, "e.state.doc.circles[3].center") == moved  # the earlier drag stays
    assert editor(page, "e.path.length") == pytest.approx(length)
    assert not page.locator("#redo").is_disabled()
    page.locator("#editor").focus()
    page.keyboard.press("Control+Shift+Z")
    settle(page)
    assert editor(page, "e.state.doc.circles[2].center") != c
    page.keyboard.press("Control+Z")
    settle(page)
    assert editor(page, "e.state.doc.circles[2].center") == c
    assert editor(page, "e.path.length") == pytest.approx(length)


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


def test_laps_change_the_clip_duration(page: Any) -> None:
    one = editor(page, "e.scene.duration")
    assert editor(page, "e.state.doc.closed") and not page.locator("#laps").is_disabled()
    page.locator("#laps").fill("2")
    settle(page)
    assert editor(page, "e.check.laps") == 2
    assert editor(page, "e.scene.duration") == pytest.approx(2 * one, rel=0.02)
    assert "2 laps" in page.locator("#status-info").text_content()
    page.locator("#laps").fill("1")
    settle(page)
    assert editor(page, "e.scene.duration") == pytest.approx(one, rel=0.01)


def test_the_scrubber_shows_the_time_and_seeks(page: Any) -> None:
    duration = editor(page, "e.scene.duration")
    scrub = page.locator("#scrub")
    assert float(scrub.get_attribute("max")) == pytest.approx(duration, abs=0.01)
    set_playing(page, True)
    t0 = editor(page, "e.time()")
    page.wait_for_function(f"window.quadwalkEditor.time() > {t0 + 0.3}")  # the scrubber follows
    value, t = editor(page, "[+document.getElementById('scrub').value, e.time()]")
    assert value == pytest.approx(t, abs=1e-3)
    box = scrub.bounding_box()
    at = lambda f: (box["x"] + 8 + f * (box["width"] - 16), box["y"] + box["height"] / 2)  # noqa: E731
    # hold the thumb: the clip pauses where the pointer is, the dog moves with it
    page.mouse.move(*at(float(scrub.input_value()) / duration))
    page.mouse.down()
    page.mouse.move(*at(0.25), steps=4)
    t1, dog1 = editor(page, "e.time()"), editor(page, "e.dog")
    page.mouse.move(*at(0.75), steps=4)
    page.wait_for_timeout(300)
    t2, dog2 = editor(page, "e.time()"), editor(page, "e.dog")
    assert not editor(page, "e.playing()")
    assert t1 == pytest.approx(0.25 * duration, abs=0.03 * duration)
    assert t2 == pytest.approx(0.75 * duration, abs=0.03 * duration)
    assert np.hypot(dog2[0] - dog1[0], dog2[1] - dog1[1]) > 3.0
    page.wait_for_timeout(300)
    assert editor(page, "e.time()") == t2  # held still
    assert page.locator("#time-out").text_content() == f"{t2:.1f} / {duration:.1f} s"
    page.mouse.up()
    assert editor(page, "e.playing()")  # plays on
    page.wait_for_function(f"window.quadwalkEditor.time() > {t2}")
    # paused with the button, seek() still moves the dog, and the scrubber with it
    set_playing(page, False)
    renders = editor(page, "e.renders")
    editor(page, "e.seek(1.0)")
    page.wait_for_function(f"window.quadwalkEditor.renders > {renders}")  # drawn once more
    assert editor(page, "e.time()") == pytest.approx(1.0) and float(scrub.input_value()) == 1.0
    assert np.hypot(*(np.subtract(editor(page, "e.dog"), dog2))) > 3.0


def closed_tangents(senses: list[str]) -> list[str]:
    """The tangent kinds of a closed graph whose circles turn ``senses``."""
    n = len(senses)
    return ["external" if senses[k] == senses[(k + 1) % n] else "internal" for k in range(n)]


def test_renumbering_swaps_a_circle_with_its_neighbour(page: Any) -> None:
    page.locator("#example").select_option("fig2")
    settle(page)
    doc = editor(page, "e.state.doc")
    senses = editor(page, "e.path.senses")
    n = len(doc["circles"])
    assert senses[1] != senses[2]  # C2 turns the other way from C3 (internal tangent)
    editor(page, "e.select(1)")
    assert page.locator("#sel-name").text_content().startswith("C2 ")
    page.locator("#move-later").click()
    settle(page)
    new = editor(page, "e.state.doc")
    order = [0, 2, 1, *range(3, n)]
    assert new["circles"] == [doc["circles"][i] for i in order]
    assert editor(page, "e.state.selected") == 2
    assert page.locator("#sel-name").text_content().startswith("C3 ")
    # every circle keeps its sense and the tangent kinds follow: an even number internal
    assert editor(page, "e.pathError") is None
    assert editor(page, "e.path.senses") == [senses[i] for i in order]
    assert new["tangents"] == closed_tangents([senses[i] for i in order]) != doc["tangents"]
    assert new["tangents"].count("internal") % 2 == 0
    page.locator("#move-earlier").click()
    settle(page)
    assert editor(page, "e.state.doc") == doc
    # round a closed graph C1 moves earlier to the end: it becomes Cn
    editor(page, "e.select(0)")
    page.locator("#editor").focus()
    page.keyboard.press("[")
    settle(page)
    new = editor(page, "e.state.doc")
    order = [n - 1, *range(1, n - 1), 0]
    assert new["circles"] == [doc["circles"][i] for i in order]
    assert editor(page, "e.path.senses") == [senses[i] for i in order]
    assert editor(page, "e.pathError") is None and editor(page, "e.state.selected") == n - 1
    page.keyboard.press("]")
    settle(page)
    assert editor(page, "e.state.doc") == doc and editor(page, "e.pathError") is None


def test_an_impossible_layout_turns_its_circles_red(page: Any) -> None:
    page.locator("#example").select_option("fig2")
    settle(page)
    doc = editor(page, "e.state.doc")
    k = doc["tangents"].index("internal")  # C(k+1) -> C(k+2): no internal tangent if they overlap
    a, b = doc["circles"][k]["center"], doc["circles"][k + 1]["center"]
    drag_world(page, a, [b[0] + 0.3, b[1]])
    settle(page)
    msg = page.locator("#status-msg").text_content()
    assert f"C{k + 1} and C{k + 2} overlap: no internal tangent" in msg
    assert "error" in page.locator("#status-msg").get_attribute("class")
    assert editor(page, "e.pathProblem.circles") == [k + 1, k + 2]
    assert bad_circles(page) == [k, k + 1]
    numbers = page.locator("#editor text.cnum.bad").all_text_contents()
    assert numbers == [f"C{k + 1}", f"C{k + 2}"]
    # the reason is written beside them, on the tangent and its chip as well
    assert page.locator("#editor text.errmsg").text_content() == msg
    assert page.locator(f'#editor line.bad-tangent[data-tangent="{k}"]').count() == 1
    assert "bad" in page.locator(f'#tangents button[data-tangent="{k}"]').get_attribute("class")
    assert msg in page.locator(f'#editor circle.circle[data-circle="{k}"] title').text_content()
    page.screenshot(path=str(ERROR_SHOT))
    # back where it was: valid again, nothing red
    page.locator("#sel-x").fill(str(a[0]))
    page.locator("#sel-y").fill(str(a[1]))
    settle(page)
    assert editor(page, "e.state.doc") == doc
    assert editor(page, "e.pathError") is None and editor(page, "e.walkError") is None
    assert bad_circles(page) == []
    assert page.locator("#editor .errmsg, #editor .bad-tangent").count() == 0
    assert page.locator("#tangents .bad").count() == 0
    assert "ok" in page.locator("#status-msg").get_attribute("class")


def test_glb_and_bvh_downloads(page: Any) -> None:
    name, glb = download(page, "#dl-glb")
    assert name == "walk.glb" and glb[:4] == b"glTF" and len(glb) == editor(page, "e.scene.bytes")
    name, bvh = download(page, "#dl-bvh")
    assert name.endswith(".bvh")
    text = bvh.decode()
    assert text.startswith("HIERARCHY") and "\nMOTION\n" in text
    frames = int(re.search(r"^Frames:\s*(\d+)", text, re.M)[1])
    assert frames == editor(page, "e.check.frames")
    assert "downloaded walk.bvh" in page.locator("#status-job").text_content()


def test_the_saved_json_is_what_the_cli_reads(page: Any, tmp_path: FilePath) -> None:
    name, data = download(page, "#download")
    assert name == "path-graph.json"
    saved = tmp_path / name
    saved.write_bytes(data)
    graph = load_path_graph(saved)
    assert graph == path_graph_from_dict(editor(page, "e.state.doc"))
    assert build_path(graph).total_length == pytest.approx(editor(page, "e.path.length"))
    assert [c["sense"] for c in json.loads(data)["circles"]] == editor(page, "e.path.senses")


#: An open path of two circles 3 m apart: a few seconds of walk, quick to render.
SHORT_OPEN = {
    "name": "short open path",
    "circles": [{"center": [0.0, 0.0], "radius": 1.0}, {"center": [3.0, 0.0], "radius": 1.0}],
    "tangents": ["external"],
    "closed": False,
    "first_sense": "cw",
}


def test_mp4_download_of_a_short_open_path(page: Any, tmp_path: FilePath) -> None:
    file = tmp_path / "short.json"
    file.write_text(json.dumps(SHORT_OPEN))
    page.locator("#file-input").set_input_files(str(file))
    settle(page)
    assert editor(page, "e.state.doc.circles.length") == 2 and editor(page, "e.pathError") is None
    assert page.locator("#laps").is_disabled()  # an open path is walked once
    assert editor(page, "e.scene.duration") < 10
    frames = editor(page, "e.check.frames")
    with page.expect_download(timeout=90_000) as dl:
        page.locator("#dl-mp4").click()
        page.wait_for_function(
            "/^rendering MP4 \\d+ %$/.test(document.getElementById('status-job').textContent)"
        )
        # one render at a time: the button is off until this one is done
        assert page.locator("#dl-mp4").is_disabled()
        page.eval_on_selector("#dl-mp4", "b => b.click()")
    mp4 = FilePath(dl.value.path()).read_bytes()
    assert mp4[4:8] == b"ftyp" and len(mp4) > 10_000
    renders = editor(page, "e.requests.filter(r => r.url === '/api/render')")
    assert [r["status"] for r in renders] == [202]
    job = editor(page, "e.job")
    assert job["state"] == "done" and job["done"] == job["total"] == frames
    page.wait_for_function("!document.getElementById('dl-mp4').disabled")
    assert page.locator("#status-job").text_content() == "downloaded walk.mp4"


def test_the_metrics_table_is_the_walks_report(page: Any) -> None:
    page.locator("#metrics summary").click()
    rows = page.locator("#metrics-table tbody tr")
    report = editor(page, "e.check.report")
    assert rows.count() == len(report["metrics"]) > 10
    for i, m in enumerate(report["metrics"]):
        cells = rows.nth(i).locator("td").all_inner_texts()
        assert cells[0] == m["name"] and cells[1].endswith(m["unit"])
        assert cells[3] == ("" if m["limit"] is None else "ok" if m["ok"] else "FAIL")
    page.locator("#metrics summary").click()  # closed again: the dog stays in view


def test_start_and_end_angles_of_an_open_path(page: Any) -> None:
    page.locator("#example").select_option("open")
    settle(page)
    assert page.locator("#ends").is_visible()
    assert page.locator("#start-angle").input_value() == "90"  # from the file
    page.locator("#start-angle").fill("180")
    page.locator("#start-angle").press("Enter")
    settle(page)
    assert editor(page, "e.state.doc.start_angle") == 180
    c1 = editor(page, "e.state.doc.circles[0]")
    start = editor(page, "e.path.segments[0].start")
    assert start == pytest.approx([c1["center"][0] - c1["radius"], c1["center"][1]], abs=1e-9)
    # drag the end square a quarter turn round the last circle
    c4 = editor(page, "e.state.doc.circles[3]")
    end = editor(page, "e.path.segments.at(-1).end")
    assert editor(page, "e.state.doc.end_angle") == -90
    box = page.locator("#editor").bounding_box()
    sx, sy = editor(page, f"e.toScreen({end[0]}, {end[1]})")
    tx, ty = editor(page, f"e.toScreen({c4['center'][0] + c4['radius']}, {c4['center'][1]})")
    page.mouse.move(box["x"] + sx, box["y"] + sy)
    page.mouse.down()
    for k in range(1, 6):
        page.mouse.move(box["x"] + sx + (tx - sx) * k / 5, box["y"] + sy + (ty - sy) * k / 5)
    page.mouse.up()
    settle(page)
    assert editor(page, "e.state.doc.end_angle") == 0
    assert editor(page, "e.state.doc.circles[3].center") == c4["center"]  # not moved
    end = editor(page, "e.path.segments.at(-1).end")
    assert end == pytest.approx([c4["center"][0] + c4["radius"], c4["center"][1]], abs=1e-9)
    assert page.locator("#end-angle").input_value() == "0"
    # empty: back to the tangent point
    page.locator("#start-angle").fill("")
    page.locator("#start-angle").press("Enter")
    settle(page)
    assert editor(page, "'start_angle' in e.state.doc") is False
    assert editor(page, "e.path.segments[0].kind") == "line"  # starts where L2 leaves C1
    assert editor(page, "e.pathError") is None


def post_json(url: str, body: dict[str, Any]) -> tuple[int, dict[str, Any]]:
    """POST ``body`` to the server directly (not through the page): status and JSON answer."""
    req = urllib.request.Request(
        url,
        json.dumps(body).encode(),
        {"Content-Type": "application/json", "Authorization": f"token {TOKEN}"},
        method="POST",
    )
    try:
        with urllib.request.urlopen(req, timeout=60) as resp:
            return resp.status, json.loads(resp.read())
    except urllib.error.HTTPError as e:
        return e.code, json.loads(e.read())


def path_samples(segments: list[dict[str, Any]], step: float = 0.01) -> np.ndarray:
    """Points every ~``step`` metres along the segments of an /api/path answer."""
    out = []
    for seg in segments:
        n = max(2, int(np.ceil(seg["length"] / step)) + 1)
        f = np.linspace(0.0, 1.0, n)[:, None]
        if seg["kind"] == "line":
            out.append(np.add(seg["start"], f * np.subtract(seg["end"], seg["start"])))
        else:
            c = np.asarray(seg["center"])
            a0 = np.arctan2(seg["start"][1] - c[1], seg["start"][0] - c[0])
            a = a0 + f[:, 0] * seg["sweep"]
            out.append(c + seg["radius"] * np.column_stack([np.cos(a), np.sin(a)]))
    return np.concatenate(out)


def route_points(page: Any) -> list[list[float]]:
    return editor(page, "e.route.points")


def test_route_mode_makes_a_path_through_clicked_points(page: Any, server: str) -> None:
    page.locator("#example").select_option("fig2")
    settle(page)
    before, past = editor(page, "e.state.doc"), editor(page, "e.history().past")
    loads = editor(page, "e.scene.loads")
    page.locator("#editor").focus()
    page.keyboard.press("r")
    assert editor(page, "e.route.on") and editor(page, "e.route.points") == []
    assert page.locator("#legend-route").is_visible()
    assert not page.locator("#legend-edit").is_visible()
    assert page.locator("#route-box").is_visible() and not page.locator("#tangents").is_visible()
    assert page.locator("#route-make").is_disabled()
    clicked = [(-8.0, -3.0), (-1.0, 3.5), (6.0, -1.5)]
    for k, (x, y) in enumerate(clicked):
        click_world(page, x, y)
        if k == 0:
            assert page.locator("#route-make").is_disabled()  # one point: nothing to route
    settle(page)
    pts = route_points(page)
    assert np.allclose(pts, clicked, atol=0.01)  # clicks land on the cm the page rounds to
    assert editor(page, "e.state.doc") == before  # clicks in route mode add no circle
    # the graph stays drawn (faintly) under the points, their polyline and the preview
    assert page.locator("#editor polyline.path").count() == 16
    assert page.locator("#editor text.rlab").all_text_contents() == ["P1", "P2", "P3"]
    assert page.locator("#editor polyline.rpoly").count() == 1
    preview = editor(page, "e.route.preview")
    assert preview["mode"] == "waypoints" and editor(page, "e.route.error") is None
    assert page.locator("#editor polyline.rpath").count() == len(preview["path"]["segments"]) > 0
    assert "preview: waypoints path" in page.locator("#status-msg").text_content()
    assert not page.locator("#route-make").is_disabled()
    page.locator("#route-make").click()
    settle(page)
    # the document is the server's route through the points, loaded as one edit
    status, direct = post_json(f"{server}api/route", {"points": pts, "min_radius": 1.0})
    assert status == 200 and editor(page, "e.route.result") == direct
    doc = editor(page, "e.state.doc")
    assert path_graph_from_dict(doc) == path_graph_from_dict(direct["graph"])
    assert not editor(page, "e.route.on") and page.locator("#legend-edit").is_visible()
    assert editor(page, "e.pathError") is None and editor(page, "e.walkError") is None
    segs = editor(page, "e.path.segments")
    assert segs[0]["start"] == pytest.approx(pts[0], abs=1e-6)
    assert segs[-1]["end"] == pytest.approx(pts[-1], abs=1e-6)
    assert np.hypot(*(path_samples(segs) - pts[1]).T).min() < 0.02  # through the waypoint
    assert editor(page, "e.path.length") == pytest.approx(direct["length"], rel=1e-6)
    job = page.locator("#status-job").text_content()
    assert "made a waypoints path" in job and f"{direct['length']:.2f} m" in job
    assert editor(page, "e.scene.loads") > loads  # the dog walks the new path
    assert editor(page, "e.check.length") == pytest.approx(direct["length"], rel=1e-6)
    assert editor(page, "e.history().past") == past + 1
    page.locator("#editor").focus()
    page.keyboard.press("Control+Z")
    settle(page)
    assert editor(page, "e.state.doc") == before
    assert page.locator("#editor text.cnum").count() == len(before["circles"])


def test_route_points_move_and_delete_and_corners(page: Any) -> None:
    page.locator("#route-toggle").click()
    assert editor(page, "e.route.on")
    assert page.locator("#route-toggle").get_attribute("aria-pressed") == "true"
    pts = route_points(page)
    assert len(pts) == 3  # the points of the last route are kept
    settle(page)
    length = editor(page, "e.route.preview.length")
    # drag P2 one metre up: the point moves, the preview follows
    drag_world(page, pts[1], [pts[1][0], pts[1][1] + 1.0])
    settle(page)
    moved = route_points(page)
    assert moved[1] == pytest.approx([pts[1][0], pts[1][1] + 1.0], abs=0.011)
    assert moved[0] == pts[0] and moved[2] == pts[2]
    assert editor(page, "e.route.preview.length") != pytest.approx(length)
    # round corners: the polyline kept, one arc per waypoint
    page.locator("#route-corners").check()
    settle(page)
    preview = editor(page, "e.route.preview")
    assert preview["mode"] == "corners"
    kinds = [s["kind"] for s in preview["path"]["segments"] if s["length"] > 1e-9]
    assert kinds == ["line", "arc", "line"]
    # Del removes the clicked point, Backspace the last one
    click_world(page, *moved[1])
    assert editor(page, "e.route.selected") == 1
    page.keyboard.press("Delete")
    settle(page)
    assert route_points(page) == [moved[0], moved[2]]
    assert page.locator("#editor text.rlab").all_text_contents() == ["P1", "P2"]
    segs = editor(page, "e.route.preview.path.segments")
    assert [s["kind"] for s in segs if s["length"] > 1e-9] == ["line"]  # no corner left
    page.keyboard.press("Backspace")
    settle(page)
    assert route_points(page) == [moved[0]] and editor(page, "e.route.preview") is None
    assert page.locator("#route-make").is_disabled()
    page.locator("#route-corners").uncheck()
    page.keyboard.press("Escape")
    assert not editor(page, "e.route.on") and not page.locator("#route-box").is_visible()


def test_route_errors_show_the_servers_message(page: Any, server: str) -> None:
    doc = editor(page, "e.state.doc")
    page.locator("#editor").focus()
    page.keyboard.press("R")
    page.locator("#route-clear").click()
    for x, y in [(-6.0, 0.0), (0.0, 2.0), (5.0, 0.0)]:
        click_world(page, x, y)
    settle(page)
    pts = route_points(page)
    assert editor(page, "e.route.error") is None
    msg = page.locator("#status-msg")
    # min radius 0: the server's message in the status line, the input marked
    page.locator("#route-radius").fill("0")
    settle(page)
    status, direct = post_json(f"{server}api/route", {"points": pts, "min_radius": 0})
    assert status == 400 and direct["field"] == "min_radius"
    assert msg.text_content() == direct["error"] and "error" in msg.get_attribute("class")
    assert "bad" in page.locator("#route-radius").get_attribute("class")
    assert editor(page, "e.route.preview") is None
    assert page.locator("#editor polyline.rpath").count() == 0
    page.locator("#route-make").click()
    settle(page)
    assert msg.text_content() == direct["error"] and editor(page, "e.route.on")
    assert editor(page, "e.state.doc") == doc  # nothing loaded
    page.locator("#route-radius").fill("1")
    settle(page)
    assert editor(page, "e.route.error") is None and "ok" in msg.get_attribute("class")
    assert "bad" not in page.locator("#route-radius").get_attribute("class")
    # P3 dragged onto P2: the server names points[2], drawn red
    drag_world(page, pts[2], pts[1])
    settle(page)
    assert route_points(page)[2] == pts[1]
    assert editor(page, "e.route.problem.field") == "points[2]"
    assert msg.text_content() == "points[2] repeats points[1]: nothing to route between them"
    # both points the message names are red (they lie on each other)
    assert page.eval_on_selector_all(
        "#editor circle.rpt.bad", "els => els.map(e => +e.dataset.point)"
    ) == [1, 2]
    page.locator("#route-make").click()
    settle(page)
    assert editor(page, "e.route.on") and editor(page, "e.state.doc") == doc
    assert "points[2] repeats" in msg.text_content()
    # the page still works: move it away and the route is fine again
    drag_world(page, pts[1], [5.0, 0.0])
    settle(page)
    assert editor(page, "e.route.error") is None and editor(page, "e.route.bad") == []
    assert page.locator("#editor circle.rpt.bad").count() == 0
    page.keyboard.press("Escape")
    settle(page)
    assert not editor(page, "e.route.on") and editor(page, "e.pathError") is None
    assert "ok" in msg.get_attribute("class")


#: The obstacles of ``quadwalk route --obstacles`` in the examples: three circles, a polygon.
OBSTACLES = FilePath(__file__).resolve().parents[1] / "examples" / "obstacles.json"


def enter_route_mode(page: Any) -> None:
    """Fig. 2 in route mode with no points and no obstacles, min radius 1 m, margin 0.2 m."""
    page.locator("#editor").focus()
    if editor(page, "e.route.on"):
        page.keyboard.press("Escape")
    page.locator("#example").select_option("fig2")
    settle(page)
    page.locator("#editor").focus()
    page.keyboard.press("r")
    for button in ("#route-clear", "#route-obs-clear"):  # (disabled: nothing to clear)
        if not page.locator(button).is_disabled():
            page.locator(button).click()
    page.locator("#route-radius").fill("1")
    page.locator("#route-margin").fill("0.2")
    page.locator("#route-corners").uncheck()
    page.locator("#fit").click()  # Fig. 2 in view (an earlier test may have zoomed elsewhere)
    settle(page)
    assert editor(page, "[e.route.on, e.route.points, e.route.obstacles]") == [True, [], []]


def test_route_around_obstacles_loaded_from_a_file(page: Any, server: str) -> None:
    enter_route_mode(page)
    with page.expect_file_chooser() as chooser:
        page.locator("#route-obs-open").click()
    chooser.value.set_files(str(OBSTACLES))
    page.wait_for_function("window.quadwalkEditor.route.obstacles.length === 4")
    obstacles = json.loads(OBSTACLES.read_text())
    assert editor(page, "e.route.obstacles") == obstacles
    assert editor(page, "e.route.margin") == 0.2
    assert page.locator("#route-obs-count").text_content() == "4 obstacles"
    # drawn: three grey circles with a dotted clearance, the polygon; numbered like the server
    assert page.locator("#editor circle.obst").count() == 3
    assert page.locator("#editor polygon.obst").count() == 1
    assert page.locator("#editor text.olab").all_text_contents() == ["O1", "O2", "O3", "O4"]
    rings = page.eval_on_selector_all(
        "#editor circle.obst-ring", "els => els.map(e => +e.getAttribute('r'))"
    )
    scale = editor(page, "e.toScreen(1, 0)[0] - e.toScreen(0, 0)[0]")
    # radius + margin, at least the turning radius (the server's "clearance radius")
    assert np.allclose(rings, [1.0 * scale, 1.2 * scale, 1.0 * scale], rtol=1e-3)
    # three points around them: the straight legs would cross O3's clearance and the polygon
    clicked = [(0.0, 0.0), (6.0, 4.0), (12.0, 0.0)]
    for x, y in clicked:
        click_world(page, x, y)
    settle(page)
    pts = route_points(page)
    assert np.allclose(pts, clicked, atol=0.01)
    assert editor(page, "e.route.preview.mode") == "obstacles"
    assert editor(page, "e.route.error") is None
    assert "obstacles path" in page.locator("#status-msg").text_content()
    name, data = download(page, "#route-obs-save")  # what was loaded, to load again
    assert name == "obstacles.json" and json.loads(data) == obstacles
    page.locator("#route-make").click()
    settle(page)
    body = {
        "points": pts,
        "min_radius": 1.0,
        "corners": False,
        "obstacles": obstacles,
        "margin": 0.2,
    }
    status, direct = post_json(f"{server}api/route", body)
    assert status == 200 and direct["mode"] == "obstacles"
    assert editor(page, "e.route.result") == direct
    doc = editor(page, "e.state.doc")
    assert path_graph_from_dict(doc) == path_graph_from_dict(direct["graph"])
    assert editor(page, "e.pathError") is None and not editor(page, "e.route.on")
    job = page.locator("#status-job").text_content()
    assert f"made a path around the obstacles, {direct['length']:.2f} m" in job
    # the path goes around the obstacles: longer than the route without them, clear of each one
    _, free = post_json(f"{server}api/route", {**body, "obstacles": []})
    assert direct["length"] > free["length"] + 0.5
    segs = editor(page, "e.path.segments")
    assert segs[0]["start"] == pytest.approx(pts[0], abs=1e-6)
    assert segs[-1]["end"] == pytest.approx(pts[-1], abs=1e-6)
    samples = path_samples(segs)
    assert np.hypot(*(samples - pts[1]).T).min() < 0.02  # through the waypoint
    centers, radii, _ = inflate(obstacles_from_json(obstacles), 0.2, 1.0)
    gap = np.linalg.norm(samples[:, None] - centers[None], axis=-1) - radii
    assert gap.min() > -1e-6
    assert not points_in_polygon(samples, np.array(obstacles[3]["polygon"])).any()
    # the obstacles stay, faint and unnumbered in the editor
    assert editor(page, "e.route.obstacles") == obstacles
    assert page.locator("#editor g.obstacle-layer.faint .obst").count() == 4
    assert page.locator("#editor text.olab").count() == 0


def test_route_obstacles_drawn_dragged_and_deleted(page: Any, server: str) -> None:
    enter_route_mode(page)
    pts = [[-6.0, -2.0], [0.0, 3.0], [6.0, -2.0]]
    for x, y in pts:
        click_world(page, x, y)
    # Shift+drag: a circle obstacle, centre where pressed, radius as far as dragged
    page.keyboard.down("Shift")
    drag_world(page, [3.0, 4.0], [3.8, 4.0])
    page.keyboard.up("Shift")
    settle(page)
    assert route_points(page) == pts  # no point added
    (obstacle,) = editor(page, "e.route.obstacles")
    assert obstacle["center"] == pytest.approx([3.0, 4.0], abs=0.011)
    assert obstacle["radius"] == pytest.approx(0.8, abs=0.011)
    assert editor(page, "[e.route.obstacleSelected, e.route.selected]") == [0, None]
    assert page.locator("#editor circle.obst.sel").count() == 1
    assert (
        editor(page, "e.route.error") is None
        and editor(page, "e.route.preview.mode") == "obstacles"
    )
    # dragged onto P2: the server's "inside obstacle 1", the obstacle and the point red
    drag_world(page, [3.0, 4.0], [0.2, 3.1])
    settle(page)
    (moved,) = editor(page, "e.route.obstacles")
    assert moved["center"] == pytest.approx([0.2, 3.1], abs=0.011)
    body = {"points": pts, "min_radius": 1.0, "obstacles": [moved], "margin": 0.2}
    status, direct = post_json(f"{server}api/route", body)
    assert status == 400 and direct["field"] == "points[1]" and direct["obstacles"] == [1]
    assert "is inside obstacle 1" in direct["error"]
    msg = page.locator("#status-msg")
    assert msg.text_content() == direct["error"] and "error" in msg.get_attribute("class")
    assert editor(page, "[e.route.bad, e.route.badObstacles]") == [[1], [0]]
    assert page.eval_on_selector_all(
        "#editor circle.rpt.bad", "els => els.map(e => +e.dataset.point)"
    ) == [1]
    assert page.locator("#editor circle.obst.bad").count() == 1
    assert page.locator("#editor circle.obst-ring.bad").count() == 1
    assert editor(page, "e.route.preview") is None
    # round corners with obstacles: the server's message (not yet)
    page.locator("#route-corners").check()
    settle(page)
    assert msg.text_content() == "obstacles cannot be combined with corners (yet)"
    assert "bad" in page.locator("#route-corners").get_attribute("class")
    page.locator("#route-corners").uncheck()
    settle(page)
    assert msg.text_content() == direct["error"]
    # a click selects the point, another the obstacle; Del removes the obstacle, the error goes
    click_world(page, *pts[0])
    assert editor(page, "[e.route.obstacleSelected, e.route.selected]") == [None, 0]
    click_world(page, 0.8, 2.8)  # in the obstacle, off P2
    assert editor(page, "[e.route.obstacleSelected, e.route.selected]") == [0, None]
    assert route_points(page) == pts  # the click on the obstacle added no point
    page.keyboard.press("Delete")
    settle(page)
    assert editor(page, "e.route.obstacles") == [] and route_points(page) == pts
    assert editor(page, "[e.route.error, e.route.bad, e.route.badObstacles]") == [None, [], []]
    assert page.locator("#editor .obst").count() == 0
    assert editor(page, "e.route.preview.mode") == "waypoints" and "ok" in msg.get_attribute(
        "class"
    )
    # with nothing selected Del is for the points again: the last one goes
    page.keyboard.press("Delete")
    settle(page)
    assert route_points(page) == pts[:2]
    page.keyboard.press("Escape")
    assert not editor(page, "e.route.on")


def test_auto_gait_and_a_speed_profile(page: Any, tmp_path: FilePath) -> None:
    # A long straight (two circles 60 m apart): the dog speeds up into a gallop and back.
    doc = {"circles": [{"center": [0, 0], "radius": 1.5}, {"center": [60, 0], "radius": 1.5}],
           "tangents": ["external"], "first_sense": "ccw"}  # fmt: skip
    before = editor(page, "e.state.doc")
    editor(page, f"e.setDoc({json.dumps(doc)})")
    settle(page)
    assert page.locator("#gait").input_value() == "auto"
    page.locator("#profile").fill("0:0.8, 15:3.8, 40:3.8, 60:0.8")
    settle(page)
    assert editor(page, "e.walkError") is None, editor(page, "e.walkError")
    assert editor(page, "e.check.speed_profile") == [[0, 0.8], [15, 3.8], [40, 3.8], [60, 0.8]]
    gaits = [g for _, g in editor(page, "e.check.gaits")]
    assert gaits == ["walk", "trot", "canter", "gallop", "canter", "trot", "walk"], gaits
    assert editor(page, "e.check.report.ok")
    # The HUD names the gait of the moment.
    t_gallop = editor(page, "e.check.gaits")[3][0] + 0.5
    editor(page, f"e.seek({t_gallop})")
    page.wait_for_timeout(300)
    assert page.locator("#hud").text_content().startswith("gallop"), page.locator(
        "#hud"
    ).text_content()
    page.screenshot(path=str(tmp_path / "gallop.png"))
    shutil.copy(tmp_path / "gallop.png", SHOT.with_name(SHOT.stem + "-gallop.png"))
    # A malformed profile is marked at once; the server's refusal names the knot.
    page.locator("#profile").fill("0:0.8, 15")
    assert "bad" in page.locator("#profile").get_attribute("class")
    page.locator("#profile").fill("0:0.8, 0:2")
    settle(page)
    assert "speed[1]" in (editor(page, "e.walkProblem && e.walkProblem.field") or "")
    assert "bad" in page.locator("#profile").get_attribute("class")
    page.locator("#profile").fill("")
    page.locator("#gait").select_option("gallop")  # at 1 m/s: too slow, named
    settle(page)
    assert "too slow for a gallop" in editor(page, "e.walkError")
    page.locator("#gait").select_option("auto")
    editor(page, f"e.setDoc({json.dumps(before)})")
    settle(page)
    assert editor(page, "e.walkError") is None


def test_screenshot(page: Any, tmp_path: FilePath) -> None:
    # the picture of the README: Fig. 2 from the examples menu, C4 selected, the dog paused
    page.locator("#example").select_option("fig2")
    settle(page)
    assert editor(page, "e.state.doc.circles.length") == 8 and editor(page, "e.pathError") is None
    editor(page, "e.select(3)")
    set_playing(page, False)
    editor(page, "e.seek(24.5)")
    editor(page, "e.placeCamera()")
    page.mouse.move(SIZE[0] / 2, 10)  # off the top view: no circle hovered
    page.wait_for_timeout(500)
    assert page.locator("#editor circle.hover").count() == 0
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
    other = [e for e in page.console_errors if "status of 400" not in e]
    failed = editor(page, "e.requests.filter(r => r.status >= 400).length")
    assert other == [] and len(page.console_errors) == failed > 0
    shutil.copy(png, SHOT)
