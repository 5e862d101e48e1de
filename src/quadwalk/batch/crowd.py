"""Crowds: several dogs walked together in one scene, one glTF with every dog, one video.

A scene file (JSON)::

    {"fps": 30,
     "dogs": [
       {"graph": "fig2", "speed": 1.2, "gait": "auto", "size": 1.0},
       {"graph": "paths/loop.json", "speed": 2.5, "size": 0.8, "start": 6.0},
       {"graph": {"circles": [...], "closed": true}, "delay": 2.0, "laps": 2}
     ]}

Each dog: ``graph`` (required) a bundled example's name, a path graph file
(relative to the scene file) or an inline graph; ``speed`` m/s or ``[[s, V],
...]`` knots (default 1); ``gait`` (default ``auto``); ``size`` (default 1);
``laps`` (closed graphs, default 1); ``start`` metres along its path where it
is at time 0, already walking (default 0); ``delay`` seconds it stands in its
first pose before it sets off (default 0); ``ease_arcs`` (default true). All
dogs are walked in one call of :func:`quadwalk.animate.walk_many` (posed
together) at the scene's ``fps``; the scene lasts as long as its longest dog,
and a dog that is done holds its last pose.

The closest approach is the least distance between two dogs' body centres
(the root joints, on the ground) over the whole scene.
"""

from __future__ import annotations

import copy
import dataclasses
import difflib
import os
from dataclasses import dataclass
from pathlib import Path as FilePath
from types import SimpleNamespace
from typing import Any

import numpy as np
from numpy.typing import NDArray

from quadwalk.animation import Animation
from quadwalk.errors import InputError
from quadwalk.render.gl import CameraTrack, Renderer, bone_matrices, path_triangles

DOG_KEYS = ("graph", "speed", "gait", "size", "laps", "start", "delay", "ease_arcs")
SCENE_KEYS = ("dogs", "fps", "name")
MAX_DOGS = 50
CROWD_CAMERAS = ("fixed", "follow", "top")


@dataclass(frozen=True)
class CrowdDog:
    """One dog of a scene: its path graph (a JSON document), how it walks, and when."""

    graph: dict[str, Any]
    source: str
    speed: float | list[list[float]] = 1.0
    gait: str = "auto"
    size: float = 1.0
    laps: float = 1.0
    start: float = 0.0
    delay: float = 0.0
    ease_arcs: bool = True


@dataclass(frozen=True)
class Scene:
    dogs: tuple[CrowdDog, ...]
    fps: float = 30.0
    name: str = ""


@dataclass(frozen=True)
class Approach:
    """The closest two dogs come: ``distance`` (m) between dogs ``dogs`` (0-based)
    at ``time`` (s), scene frame ``frame``."""

    distance: float
    time: float
    frame: int
    dogs: tuple[int, int]


@dataclass(frozen=True, eq=False)
class Crowd:
    """A walked scene: one Animation per dog, all on the scene's frames."""

    scene: Scene
    anims: tuple[Animation, ...]
    closest: Approach | None

    @property
    def n_frames(self) -> int:
        return self.anims[0].n_frames


def _unknown(where: str, key: str, known: tuple[str, ...]) -> InputError:
    near = difflib.get_close_matches(key, known, n=1)
    hint = f" (did you mean {near[0]!r}?)" if near else f" (known: {', '.join(known)})"
    return InputError(f"{where}.{key}: unknown key{hint}")


def _num(v: Any, where: str, lo: float, hi: float) -> float:
    if isinstance(v, bool) or not isinstance(v, int | float) or not lo <= v <= hi:
        raise InputError(f"{where}: must be a number {lo:g}..{hi:g}, got {v!r}")
    return float(v)


def _graph(v: Any, where: str, base: FilePath) -> tuple[dict[str, Any], str]:
    from quadwalk.path.io import example_file, path_graph_from_dict
    from quadwalk.util import parse_json, read_text

    if isinstance(v, dict):
        doc, source = v, "inline"
    elif isinstance(v, str):
        f = base / v
        if not f.suffix and not f.exists() and example_file(v).exists():
            f = example_file(v)
        doc, source = parse_json(read_text(f)), str(f)
    else:
        raise InputError(f"{where}: must be a file name, an example name or a graph object")
    try:
        path_graph_from_dict(doc)
    except InputError as e:
        raise e.prefixed(f"{where}: ") from None
    return doc, source


def parse_scene(doc: Any, base: str | os.PathLike[str] = ".") -> Scene:
    """Check a decoded scene; every error names the key (``scene.dogs[1].size: ...``)."""
    from quadwalk.gait.patterns import GAITS
    from quadwalk.walkspec import FPS_RANGE, SIZE_RANGE

    if not isinstance(doc, dict):
        raise InputError("scene: must be an object with a list of dogs")
    for k in doc:
        if k not in SCENE_KEYS:
            raise _unknown("scene", str(k), SCENE_KEYS)
    dogs = doc.get("dogs")
    if not isinstance(dogs, list) or not 1 <= len(dogs) <= MAX_DOGS:
        raise InputError(f"scene.dogs: must be a list of 1..{MAX_DOGS} dogs, got {dogs!r:.60}")
    out = []
    for i, d in enumerate(dogs):
        at = f"scene.dogs[{i}]"
        if not isinstance(d, dict):
            raise InputError(f"{at}: must be an object, got {d!r:.60}")
        for k in d:
            if k not in DOG_KEYS:
                raise _unknown(at, str(k), DOG_KEYS)
        if "graph" not in d:
            raise InputError(f"{at}.graph: is required")
        graph, source = _graph(d["graph"], f"{at}.graph", FilePath(base))
        speed = d.get("speed", 1.0)
        if isinstance(speed, list):
            ok = all(
                isinstance(k, list) and len(k) == 2 and all(isinstance(x, int | float) for x in k)
                for k in speed
            )
            if not ok or not speed:
                raise InputError(f"{at}.speed: must be m/s or [[s, V], ...] knots")
            speed = [[float(a), float(b)] for a, b in speed]
        else:
            speed = _num(speed, f"{at}.speed", 1e-3, 50)
        gait = d.get("gait", "auto")
        if gait not in ("auto", *GAITS):
            raise InputError(f"{at}.gait: must be one of auto, {', '.join(GAITS)}, got {gait!r}")
        ease = d.get("ease_arcs", True)
        if not isinstance(ease, bool):
            raise InputError(f"{at}.ease_arcs: must be true or false, got {ease!r}")
        out.append(
            CrowdDog(
                graph=graph,
                source=source,
                speed=speed,
                gait=gait,
                size=_num(d.get("size", 1.0), f"{at}.size", *SIZE_RANGE),
                laps=_num(d.get("laps", 1.0), f"{at}.laps", 1e-3, 1000),
                start=_num(d.get("start", 0.0), f"{at}.start", 0, 1e5),
                delay=_num(d.get("delay", 0.0), f"{at}.delay", 0, 3600),
                ease_arcs=ease,
            )
        )
    fps = _num(doc.get("fps", 30.0), "scene.fps", *FPS_RANGE)
    name = doc.get("name", "")
    return Scene(tuple(out), fps, str(name))


def load_scene(file: str | os.PathLike[str]) -> Scene:
    """Read and check a scene file; errors name the file and the key."""
    from quadwalk.util import parse_json, read_text

    file = FilePath(file)
    text = read_text(file)  # its errors name the file already
    try:
        return parse_scene(parse_json(text), file.parent)
    except InputError as e:
        raise e.prefixed(f"{file}: ") from None


def _frames_of(anim: Animation, dog: CrowdDog, fps: float) -> NDArray[np.intp]:
    """The dog's animation frames shown in scene frames 0, 1, ...: ``delay`` of its
    first, then from where it passes ``start`` metres on."""
    first = int(np.searchsorted(anim.s, dog.start))
    if first >= anim.n_frames:
        raise InputError(f"start {dog.start:g} m is beyond the end of the dog's walk")
    hold = round(dog.delay * fps)
    return np.concatenate([np.full(hold, first), np.arange(first, anim.n_frames)])


def retimed(anim: Animation, frames: NDArray[np.intp], fps: float) -> Animation:
    """``anim`` showing ``frames`` (shape (K,), its frame indices) at ``fps``: time
    restarts at 0 and the speed is 0 where a frame is held."""
    held = np.zeros(len(frames), bool)
    held[1:] = frames[1:] == frames[:-1]
    if len(frames) > 1 and frames[0] == frames[1]:
        held[0] = True
    names = (
        "s", "curvature", "lean", "phase", "segment", "root_position", "joint_rotation",
        "foot_position", "contact", "gait_index", "frame_duty", "frame_offsets",
    )  # fmt: skip
    pick = {name: getattr(anim, name)[frames] for name in names}
    return dataclasses.replace(
        anim,
        **pick,
        time=np.arange(len(frames)) / fps,
        speed=np.where(held, 0.0, anim.speed[frames]),
        meta=dict(anim.meta),
    )


def closest_approach(anims: tuple[Animation, ...], fps: float) -> Approach | None:
    """Least distance between two dogs' root joints (ground plane) over every frame."""
    if len(anims) < 2:
        return None
    P = np.stack([a.root_position[:, :2] for a in anims])  # (N, F, 2)
    i, j = np.triu_indices(len(anims), 1)
    D = np.linalg.norm(P[i] - P[j], axis=-1)  # (pairs, F)
    p, k = np.unravel_index(int(np.argmin(D)), D.shape)
    return Approach(float(D[p, k]), float(k / fps), int(k), (int(i[p]), int(j[p])))


def walk_crowd(scene: Scene, *, budget: Any = None) -> Crowd:
    """Walk every dog of ``scene`` (posed together in one pass) onto the scene's frames."""
    from quadwalk.animate import walk_many
    from quadwalk.path import build_path
    from quadwalk.path.io import path_graph_from_dict

    dogs = []
    for d in scene.dogs:
        graph = path_graph_from_dict(d.graph)
        laps = d.laps
        if graph.closed and d.start > 0:  # the laps asked for, after the start
            laps += d.start / build_path(graph).total_length
        knots = isinstance(d.speed, list)
        dogs.append(
            {
                "graph": graph,
                "speed": [tuple(k) for k in d.speed] if knots else d.speed,
                "gait": d.gait,
                "fps": scene.fps,
                "laps": laps,
                "size": d.size,
                "ease_arcs": d.ease_arcs,
            }
        )
    anims = walk_many(dogs, budget=budget)
    picks = []
    for i, (a, d) in enumerate(zip(anims, scene.dogs, strict=True)):
        try:
            picks.append(_frames_of(a, d, scene.fps))
        except InputError as e:
            raise InputError(f"scene.dogs[{i}].start: {e}") from None
    F = max(len(p) for p in picks)
    out = tuple(
        retimed(a, np.concatenate([p, np.full(F - len(p), p[-1])]), scene.fps)
        for a, p in zip(anims, picks, strict=True)
    )
    return Crowd(scene, out, closest_approach(out, scene.fps))


# ----------------------------------------------------------------- glTF


def crowd_gltf(crowd: Crowd) -> Any:
    """One glTF document of every dog: each dog's nodes, meshes, materials and skin
    prefixed ``dog0_``, ``dog1_``, ..., and one animation ``crowd`` playing them all."""
    import pygltflib as g

    from quadwalk.export.gltf import gltf_document

    out = g.GLTF2(asset=g.Asset(version="2.0", generator="quadwalk crowd"))
    blob = bytearray()
    samplers: list[Any] = []
    channels: list[Any] = []
    roots: list[int] = []
    for d, anim in enumerate(crowd.anims):
        doc = gltf_document(anim)
        nn, na, nv = len(out.nodes), len(out.accessors), len(out.bufferViews)
        nm, nmat, nsk = len(out.meshes), len(out.materials), len(out.skins)
        blob += b"\0" * (-len(blob) % 4)
        base = len(blob)
        blob += doc.binary_blob()
        for v in doc.bufferViews:
            out.bufferViews.append(
                dataclasses.replace(v, buffer=0, byteOffset=(v.byteOffset or 0) + base)
            )
        for a in doc.accessors:
            out.accessors.append(dataclasses.replace(a, bufferView=a.bufferView + nv))
        for m in doc.materials:
            out.materials.append(dataclasses.replace(m, name=f"dog{d}_{m.name}"))
        for m in doc.meshes:
            prims = []
            for p in m.primitives:
                attrs = copy.deepcopy(p.attributes)
                for k, v in vars(attrs).items():
                    if isinstance(v, int):
                        setattr(attrs, k, v + na)
                prims.append(
                    dataclasses.replace(
                        p,
                        attributes=attrs,
                        indices=None if p.indices is None else p.indices + na,
                        material=None if p.material is None else p.material + nmat,
                    )
                )
            out.meshes.append(dataclasses.replace(m, name=f"dog{d}_{m.name}", primitives=prims))
        for s in doc.skins:
            out.skins.append(
                dataclasses.replace(
                    s,
                    name=f"dog{d}_{s.name}",
                    joints=[j + nn for j in s.joints],
                    inverseBindMatrices=s.inverseBindMatrices + na,
                    skeleton=None if s.skeleton is None else s.skeleton + nn,
                )
            )
        for n in doc.nodes:
            out.nodes.append(
                dataclasses.replace(
                    n,
                    name=f"dog{d}_{n.name}",
                    children=[c + nn for c in n.children] if n.children else None,
                    mesh=None if n.mesh is None else n.mesh + nm,
                    skin=None if n.skin is None else n.skin + nsk,
                )
            )
        for a in doc.animations:
            ns = len(samplers)
            for s in a.samplers:
                samplers.append(dataclasses.replace(s, input=s.input + na, output=s.output + na))
            for c in a.channels:
                target = dataclasses.replace(c.target, node=c.target.node + nn)
                channels.append(dataclasses.replace(c, sampler=c.sampler + ns, target=target))
        roots += [r + nn for r in doc.scenes[0].nodes]
    blob += b"\0" * (-len(blob) % 4)
    out.buffers.append(g.Buffer(byteLength=len(blob)))
    out.animations.append(g.Animation(name="crowd", samplers=samplers, channels=channels))
    c = crowd.closest
    extras: dict[str, Any] = {
        "generator": "quadwalk crowd",
        "axes": "glTF (x, y, z) = quadwalk (x, z, -y); quadwalk is Z-up",
        "fps": float(crowd.scene.fps),
        "frames": int(crowd.n_frames),
        "dogs": len(crowd.anims),
    }
    if c is not None:
        extras["closest_approach"] = {
            "distance_m": c.distance, "time_s": c.time, "dogs": list(c.dogs)
        }  # fmt: skip
    out.scenes.append(g.Scene(name=crowd.scene.name or "crowd", nodes=roots, extras=extras))
    out.scene = 0
    out.set_binary_blob(bytes(blob))
    return out


def export_crowd_gltf(crowd: Crowd, out: str | os.PathLike[str]) -> None:
    """Write the crowd as one .glb, atomically."""
    from quadwalk.util import atomic_write

    chunks = crowd_gltf(crowd).save_to_bytes()
    with atomic_write(out, "wb") as f:
        for c in chunks:
            f.write(c)


# ----------------------------------------------------------------- rendering

#: Per-dog tints of the coat, so that dogs can be told apart in the video.
TINTS = np.array(
    [[1.0, 1.0, 1.0], [0.75, 0.85, 1.15], [1.2, 0.9, 0.7], [0.8, 1.1, 0.8], [1.1, 0.8, 1.05]]
)


def crowd_camera(crowd: Crowd, mode: str = "fixed") -> CameraTrack:
    """The crowd's camera for every frame: ``fixed`` (still, elevated, from the south,
    over every dog's whole walk), ``top`` (still, straight down, north up) or
    ``follow`` (from the south-west, aimed at the dogs' centre and as far away as
    their spread needs, both smoothed over about a second)."""
    from scipy.ndimage import gaussian_filter1d

    if mode not in CROWD_CAMERAS:
        raise InputError(f"unknown crowd camera {mode!r} (use {', '.join(CROWD_CAMERAS)})")
    R = np.stack([a.root_position[:, :2] for a in crowd.anims])  # (N, F, 2)
    size = max(a.skeleton.size for a in crowd.anims)
    F = crowd.n_frames
    up = np.array([0.0, 0.0, 1.0])
    if mode == "follow":
        fps = crowd.scene.fps
        lo, hi = R.min(axis=0), R.max(axis=0)  # (F, 2): the dogs' box, frame by frame
        c = gaussian_filter1d((lo + hi) / 2, 0.8 * fps, axis=0, mode="nearest")
        half = gaussian_filter1d(np.max(hi - lo, axis=1) / 2, 0.8 * fps, mode="nearest")
        half = np.maximum(half + 0.8 * size, 1.5 * size)
        target = np.column_stack([c, np.full(F, 0.3 * size)])
        eye = target + half[:, None] * np.array([-1.15, -2.0, 1.45])
        return CameraTrack(eye, target, up, np.radians(40.0), 80.0)
    lo, hi = R.reshape(-1, 2).min(axis=0) - 0.8 * size, R.reshape(-1, 2).max(axis=0) + 0.8 * size
    c = (lo + hi) / 2
    half = float(max((hi - lo).max() / 2, 1.0))
    target = np.tile([c[0], c[1], 0.0], (F, 1))
    if mode == "top":
        eye = target + np.array([0.0, 0.0, 2.6 * half])
        return CameraTrack(eye, target, np.array([0.0, 1.0, 0.0]), np.radians(40.0), 6 * half)
    eye = target + np.array([0.0, -1.2 * half, 0.85 * half])
    return CameraTrack(eye, target, up, np.radians(45.0), 8.0 * half)


class CrowdRenderer(Renderer):
    """:class:`~quadwalk.render.gl.Renderer` of every dog of a crowd in one scene
    (their meshes skinned together, every path on the ground, one shadow box
    round them all), seen by :func:`crowd_camera`."""

    def __init__(self, crowd: Crowd, size: tuple[int, int] = (1280, 720), camera: str = "fixed",
                 samples: int = 0) -> None:  # fmt: skip
        self.crowd = crowd
        track = crowd_camera(crowd, camera)
        super().__init__(crowd.anims[0], size, "fixed", samples)
        self.track = track

    def _dog_mesh(self) -> Any:
        from quadwalk.export.mesh import dog_mesh

        parts = [dog_mesh(a.skeleton) for a in self.crowd.anims]
        J = len(self.crowd.anims[0].skeleton)
        starts = np.cumsum([0] + [len(m.positions) for m in parts])
        return SimpleNamespace(
            positions=np.concatenate([m.positions for m in parts]),
            normals=np.concatenate([m.normals for m in parts]),
            colors=np.concatenate(
                [np.clip(m.colors * TINTS[d % len(TINTS)], 0, 1) for d, m in enumerate(parts)]
            ),
            joints=np.concatenate([np.asarray(m.joints) + d * J for d, m in enumerate(parts)]),
            weights=np.concatenate([m.weights for m in parts]),
            indices=np.concatenate(
                [np.asarray(m.indices) + starts[d] for d, m in enumerate(parts)]
            ),
        )

    def _bones(self, k: int) -> NDArray[np.float64]:
        return np.concatenate([bone_matrices(a, k) for a in self.crowd.anims])

    def _shadow_box(self, k: int) -> tuple[NDArray[np.float64], float]:
        P = np.array([a.root_position[k] for a in self.crowd.anims])
        size = max(a.skeleton.size for a in self.crowd.anims)
        lo, hi = P.min(axis=0), P.max(axis=0)
        centre = (lo + hi) / 2 + np.array([0.0, 0.0, 0.3 * size])
        return centre, float(np.max(hi - lo) / 2 + 0.8 * size)

    def _path_geometry(self) -> tuple[NDArray, NDArray, NDArray]:
        parts = [path_triangles(a) for a in self.crowd.anims]
        base = np.cumsum([0] + [len(p[0]) for p in parts])
        return (
            np.concatenate([p[0] for p in parts]).astype(np.float32),
            np.concatenate([p[1] for p in parts]).astype(np.float32),
            np.concatenate([p[2] + base[d] for d, p in enumerate(parts)]).astype(np.uint32),
        )


CROWD_FORMATS = (".glb", ".mp4", ".gif", ".png")


def check_crowd_output(out: str | os.PathLike[str]) -> FilePath:
    """``out`` if the crowd can be written there (by its extension), else an InputError."""
    from quadwalk.util import check_output_file

    target = check_output_file(out)
    if target.suffix.lower() not in CROWD_FORMATS:
        raise InputError(
            f"{out}: unknown output format {target.suffix or '(none)'!r} "
            f"(use {', '.join(CROWD_FORMATS)})"
        )
    return target


def write_crowd(
    crowd: Crowd,
    out: str | os.PathLike[str],
    *,
    size: str | tuple[int, int] = (1280, 720),
    fps: float | None = None,
    camera: str = "fixed",
) -> str:
    """Write the crowd by ``out``'s extension: ``.glb`` (every dog), ``.mp4``/``.gif``
    (one video of all of them) or ``.png`` (the middle frame); returns what was written."""
    from quadwalk.render.gl import parse_size
    from quadwalk.render.video import VideoSpec, check_video_fps, output_format, render_videos

    out = check_crowd_output(out)
    ext = out.suffix.lower()
    if ext == ".glb":
        export_crowd_gltf(crowd, out)
        return f"wrote {out}: {len(crowd.anims)} dogs, {crowd.n_frames} frames"
    output_format(out)
    wh = parse_size(size) if isinstance(size, str) else tuple(size)
    if ext == ".png":
        from PIL import Image

        from quadwalk.util import atomic_path

        with CrowdRenderer(crowd, wh, camera, samples=4) as r:
            img = r.render(crowd.n_frames // 2)
        with atomic_path(out) as tmp:
            Image.fromarray(img).save(tmp, format="PNG")
        return f"wrote {out}: frame {crowd.n_frames // 2}, {wh[0]}x{wh[1]}"
    rate = check_video_fps(fps) if fps is not None else min(30.0, crowd.scene.fps)
    (res,) = render_videos(
        crowd.anims[0],
        [VideoSpec(out, wh, rate)],
        camera="fixed",
        make_renderer=lambda a, s, c: CrowdRenderer(crowd, s, camera),
    )
    return (
        f"wrote {out}: {res.frames} frames {wh[0]}x{wh[1]} at {res.fps:g} fps, {res.seconds:.1f} s"
    )
