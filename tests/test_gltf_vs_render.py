"""The exported GLB in three.js looks like our own render of the same frame.

A short walk on examples/figure8.json is exported to .glb; frames on an arc, on
a straight and on the other arc are rendered by quadwalk's renderer with the
follow camera, and the GLB is posed in three.js (headless Chromium, the page
tests/js/viewer.html) at the same animation time ``k / fps`` with the same
camera, converted to glTF's Y-up frame. The dog is segmented in both images by
its coat colours (warm, saturated pixels: nothing else in either scene is) and
the two silhouettes must overlap (IoU) and sit at the same place (centroid).
Controls show that the comparison can fail: a later time or a mirrored axis
convention gives a clearly worse overlap.

Needs /usr/bin/chromium and Python ``playwright`` (as test_gltf_browser.py);
fails, never skips, without them.

Run by hand to write the side-by-side picture of the README:
``python tests/test_gltf_vs_render.py docs/img/gltf-vs-render.png``.
"""

from __future__ import annotations

import io
import sys
import tempfile
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from pathlib import Path as FilePath
from typing import Any

import numpy as np
import pytest
from matplotlib.colors import rgb_to_hsv
from matplotlib.image import imread

from browser_tools import CHROMIUM, CHROMIUM_ARGS, serve
from gltf_tools import ensure_node_modules
from quadwalk.animate import walk
from quadwalk.animation import Animation
from quadwalk.export.gltf import export_gltf, to_gltf_vectors
from quadwalk.path import load_path_graph
from quadwalk.render.gl import FrameCamera, Renderer

#: Needs Chromium: ``pytest -m 'not browser'`` leaves these out where it is missing.
pytestmark = pytest.mark.browser

ROOT = FilePath(__file__).resolve().parents[1]
FIGURE8 = ROOT / "examples" / "figure8.json"
FPS = 10.0
SIZE = (480, 270)
IOU_MIN = 0.85
CENTROID_PX = 3.0


def figure8_walk() -> Animation:
    """Most of one lap of the figure eight at 10 fps (A1, L2, A3 and L4)."""
    return walk(load_path_graph(FIGURE8), fps=FPS, laps=0.7)


def pick_frames(anim: Animation) -> dict[str, int]:
    """Frame indices in the middle of the first arc, the first straight and the second arc."""
    out = {}
    for label in anim.segment_labels[:3]:
        seg = anim.segment_labels.index(label)
        ks = np.flatnonzero(anim.segment == seg)
        out[label] = int(ks[len(ks) // 2])
    return out


def threejs_camera(cam: FrameCamera, t: float, mirror: bool = False) -> dict[str, Any]:
    """The viewer page's pose (glTF Y-up, fov in degrees) for our camera at time ``t``.

    ``mirror`` converts with the wrong-handed (x, z, y) instead of (x, z, -y):
    a control that must not match.
    """

    def conv(v: np.ndarray) -> list[float]:
        g = to_gltf_vectors(v)
        if mirror:
            g[..., 2] *= -1.0
        return [float(x) for x in g]

    return {
        "t": float(t),
        "eye": conv(cam.eye),
        "target": conv(cam.target),
        "up": conv(cam.up),
        "fov": float(np.degrees(cam.fov)),
        "near": cam.near,
        "far": cam.far,
    }


@contextmanager
def viewer(glb: FilePath, size: tuple[int, int]) -> Iterator[Any]:
    """The viewer page with ``glb`` loaded in pose mode; yields ``shoot(pose) -> (rgb, info)``."""
    if not CHROMIUM.exists():
        raise RuntimeError(f"{CHROMIUM} is required (apt-get install -y chromium)")
    from playwright.sync_api import sync_playwright

    errors: list[str] = []
    w, h = size
    with serve(glb) as base, sync_playwright() as pw:
        browser = pw.chromium.launch(executable_path=str(CHROMIUM), args=CHROMIUM_ARGS)
        try:
            page = browser.new_page(viewport={"width": w, "height": h})
            page.on("console", lambda m: errors.append(m.text) if m.type == "error" else None)
            page.on("pageerror", lambda e: errors.append(str(e)))
            page.goto(f"{base}/viewer.html?model=/model.glb&w={w}&h={h}&t=0")
            page.wait_for_function("window.quadwalk && window.quadwalk.ready", timeout=120_000)
            load_errors = page.evaluate("window.quadwalk.errors")
            assert not load_errors and not errors, f"viewer failed: {load_errors + errors}"

            def shoot(pose: dict[str, Any]) -> tuple[np.ndarray, dict[str, Any]]:
                info = page.evaluate("(pose) => window.quadwalk.show(pose)", pose)
                png = page.locator("canvas").screenshot()
                assert not errors, f"viewer errors: {errors}"
                rgb = (imread(io.BytesIO(png))[..., :3] * 255).round().astype(np.uint8)
                return rgb, info

            yield shoot
        finally:
            browser.close()


def dog_mask(rgb: np.ndarray) -> np.ndarray:
    """Pixels of the dog: the coat, belly, ears and paws are warm (hue 15-55 degrees)
    and saturated; the sky, ground, grid, shadow and path are not."""
    hsv = rgb_to_hsv(rgb.astype(float) / 255.0)
    hue = hsv[..., 0] * 360.0
    return (hue > 15.0) & (hue < 55.0) & (hsv[..., 1] > 0.25) & (hsv[..., 2] > 0.12)


def iou(a: np.ndarray, b: np.ndarray) -> float:
    return float((a & b).sum() / max((a | b).sum(), 1))


def centroid(m: np.ndarray) -> np.ndarray:
    ys, xs = np.nonzero(m)
    return np.array([xs.mean(), ys.mean()]) if len(xs) else np.array([np.nan, np.nan])


def compare(
    anim: Animation, glb: FilePath, frames: Sequence[int], size: tuple[int, int]
) -> dict[str, Any]:
    """Our render and the three.js screenshot of each frame, plus the controls.

    Returns ``{"ours": {k: rgb}, "three": {k: rgb}, "info": {k: page report},
    "later": {k: rgb}, "mirrored": {k: rgb}}``; ``later`` is three.js at
    ``k / fps + 0.3 s`` with frame k's camera, ``mirrored`` at frame k with the
    camera converted by a mirrored axis convention.
    """
    out: dict[str, Any] = {"ours": {}, "three": {}, "info": {}, "later": {}, "mirrored": {}}
    cams = {}
    with Renderer(anim, size, "follow", samples=4) as r:
        for k in frames:
            out["ours"][k] = r.render(k)
            cams[k] = r.camera(k)
    with viewer(glb, size) as shoot:
        for k in frames:
            t = k / anim.fps
            out["three"][k], out["info"][k] = shoot(threejs_camera(cams[k], t))
            out["later"][k], _ = shoot(threejs_camera(cams[k], t + 0.3))
            out["mirrored"][k], _ = shoot(threejs_camera(cams[k], t, mirror=True))
    return out


@pytest.fixture(scope="module")
def result(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Any]:
    ensure_node_modules()
    anim = figure8_walk()
    glb = tmp_path_factory.mktemp("vs") / "dog.glb"
    export_gltf(anim, glb)
    frames = pick_frames(anim)
    res = compare(anim, glb, list(frames.values()), SIZE)
    res["frames"] = frames
    res["anim"] = anim
    return res


def test_the_frames_cover_arcs_and_a_straight(result: dict[str, Any]) -> None:
    anim, frames = result["anim"], result["frames"]
    kappa = {label: anim.curvature[k] for label, k in frames.items()}
    assert sum(abs(c) > 0.1 for c in kappa.values()) >= 2, kappa
    assert any(abs(c) < 1e-9 for c in kappa.values()), kappa


def test_viewer_stops_the_clip_at_the_frame_time(result: dict[str, Any]) -> None:
    anim = result["anim"]
    for k, info in result["info"].items():
        assert info["time"] == pytest.approx(k / anim.fps, abs=1e-6)
        # the page's "root" is the spine_mid joint: where the animation has it
        j = anim.skeleton.names.index("spine_mid")
        np.testing.assert_allclose(
            info["root"], to_gltf_vectors(anim.joint_position[k, j]), atol=1e-4
        )


def test_silhouettes_agree(result: dict[str, Any]) -> None:
    report = []
    for label, k in result["frames"].items():
        ours, three = dog_mask(result["ours"][k]), dog_mask(result["three"][k])
        assert ours.mean() > 0.01 and three.mean() > 0.01, (label, ours.mean(), three.mean())
        score = iou(ours, three)
        shift = float(np.linalg.norm(centroid(ours) - centroid(three)))
        report.append(f"{label} (frame {k}): IoU {score:.3f}, centroid off by {shift:.2f} px")
        print(report[-1])
        assert score >= IOU_MIN and shift <= CENTROID_PX, "\n".join(report)


def test_the_comparison_can_fail(result: dict[str, Any]) -> None:
    """A pose 0.3 s later (the dog moved on about 0.3 m) or a mirrored axis must not pass."""
    for label, k in result["frames"].items():
        ours = dog_mask(result["ours"][k])
        same = iou(ours, dog_mask(result["three"][k]))
        later = iou(ours, dog_mask(result["later"][k]))
        mirrored = iou(ours, dog_mask(result["mirrored"][k]))
        print(f"{label}: IoU same {same:.3f}, 0.3 s later {later:.3f}, mirrored {mirrored:.3f}")
        assert later < IOU_MIN - 0.15 and later < same - 0.2, (label, same, later)
        assert mirrored < IOU_MIN - 0.25 and mirrored < same - 0.3, (label, same, mirrored)


def side_by_side(ours: np.ndarray, three: np.ndarray, gap: int = 4) -> np.ndarray:
    """``ours | three`` with a white gap."""
    h = ours.shape[0]
    return np.hstack([ours, np.full((h, gap, 3), 255, np.uint8), three])


def main(out: str, size: tuple[int, int] = (640, 360)) -> None:
    """Write the side-by-side picture (our render | three.js) of the first arc's frame."""
    from PIL import Image

    ensure_node_modules()
    anim = figure8_walk()
    k = pick_frames(anim)["A1"]
    with tempfile.TemporaryDirectory() as d:
        glb = FilePath(d) / "dog.glb"
        export_gltf(anim, glb)
        res = compare(anim, glb, [k], size)
    ours, three = res["ours"][k], res["three"][k]
    m1, m2 = dog_mask(ours), dog_mask(three)
    print(
        f"frame {k}: IoU {iou(m1, m2):.3f}, centroid shift "
        f"{np.linalg.norm(centroid(m1) - centroid(m2)):.2f} px"
    )
    Image.fromarray(side_by_side(ours, three)).save(out, optimize=True)


if __name__ == "__main__":
    main(sys.argv[1] if len(sys.argv) > 1 else "gltf-vs-render.png")
