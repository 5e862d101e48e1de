"""The exported GLB in three.js in headless Chromium: loads, plays, renders a dog.

Needs /usr/bin/chromium (Debian ``chromium``; .ci/run installs it) and the
Python ``playwright`` package; fails, never skips, without them.
"""

from __future__ import annotations

import numpy as np
import pytest
from matplotlib.image import imread

from anim_fixtures import fig2_json
from browser_tools import screenshot_glb
from gltf_tools import ensure_node_modules
from quadwalk.animate import walk
from quadwalk.export.gltf import export_gltf
from quadwalk.export.mesh import COLORS
from quadwalk.path import parse_path_graph

#: Needs Chromium: ``pytest -m 'not browser'`` leaves these out where it is missing.
pytestmark = pytest.mark.browser


@pytest.fixture(scope="module")
def shot(tmp_path_factory: pytest.TempPathFactory) -> tuple[dict, np.ndarray]:
    ensure_node_modules()
    d = tmp_path_factory.mktemp("browser")
    anim = walk(parse_path_graph(fig2_json()), fps=30.0, laps=0.1)
    glb = d / "dog.glb"
    export_gltf(anim, glb)
    png = d / "shot.png"
    info = screenshot_glb(glb, png, seconds=1.0, size=(640, 360))
    info["expected_bones"] = len(anim.skeleton)
    return info, imread(png)


def test_page_loads_and_plays_without_errors(shot: tuple[dict, np.ndarray]) -> None:
    info, _ = shot
    assert info["console_errors"] == []
    assert info["ready"] and info["frames"] >= 30 and info["time"] > 0.9
    assert info["bones"] == info["expected_bones"]
    assert info["tracks"] == info["expected_bones"] + 1
    assert info["triangles"] > 10_000


def test_screenshot_shows_the_dog(shot: tuple[dict, np.ndarray]) -> None:
    _, img = shot
    assert img.shape[:2] == (360, 640)
    rgb = img[..., :3].astype(float)
    assert rgb.std() > 0.05  # not blank
    # coat-coloured pixels (sRGB of the coat, shaded): a dog-sized blob
    coat = COLORS["coat"] ** (1 / 2.2)
    hue = rgb / np.maximum(rgb.sum(-1, keepdims=True), 1e-6)
    near = np.linalg.norm(hue - coat / coat.sum(), axis=-1) < 0.06
    frac = near[..., None].any(-1).mean()
    assert 0.02 < frac < 0.5, frac
