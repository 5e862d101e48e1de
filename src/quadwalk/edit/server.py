"""The editor's HTTP API (FastAPI, served by uvicorn) and its static page.

Endpoints (JSON in and out unless stated; OpenAPI at ``/openapi.json``, its
docs at ``/docs`` with Swagger UI vendored in ``static/swagger``):

``GET  /``                      the editor page (``static/index.html``)
``GET  /static/...``            the page's files (nothing outside ``static/``)
``GET  /api/examples``          the bundled example graphs
``GET  /api/initial``           the document the editor opens with (FILE, or fig2)
``GET  /api/example/{name}``    one bundled example graph document
``POST /api/path``              graph document -> segments, candidate tangents, senses
``POST /api/walk``              walk request -> the walk as GLB (``model/gltf-binary``);
                                its metrics in the ``X-Quadwalk-Check`` header
``POST /api/check``             walk request -> the metrics as JSON
``POST /api/bvh``               walk request -> the walk as BVH (attachment)
``POST /api/render``            render request -> 202 and a job; the MP4 is made in the
                                background into the server's own temporary folder
``GET  /api/render/{id}``       the job's state and progress
``GET  /api/render/{id}/video`` the finished MP4 (attachment)
``POST /api/route``             points (and obstacles) -> a generated path graph through them
``POST /api/save``              graph document -> the validated document (attachment)

Every user error is a 4xx with ``{"error", "field", "circles", "tangents",
"segments", "obstacles"}``: the library's own one-line message (the same the
command line prints) and what it names, so that the page can mark them in red.
Bodies are parsed and validated by the library (:mod:`quadwalk.path.io`), not
by pydantic: the pydantic models here only document the bodies in OpenAPI,
which keeps one validator and one set of messages for files, command line
and HTTP.
"""

from __future__ import annotations

import contextlib
import io
import json
import logging
import math
import re
import socket
import tempfile
import threading
import time
import uuid
from collections import OrderedDict
from collections.abc import AsyncIterator, Iterator
from concurrent.futures import Future, ThreadPoolExecutor
from concurrent.futures import wait as futures_wait
from dataclasses import dataclass
from importlib import resources
from pathlib import Path as FilePath
from typing import Any, Literal

from fastapi import FastAPI, Request
from fastapi.exceptions import RequestValidationError
from fastapi.openapi.docs import get_swagger_ui_html
from fastapi.openapi.utils import get_openapi
from fastapi.responses import FileResponse, HTMLResponse, JSONResponse, Response
from fastapi.staticfiles import StaticFiles
from pydantic import BaseModel, ConfigDict, Field
from starlette.concurrency import run_in_threadpool
from starlette.exceptions import HTTPException as StarletteHTTPException

from quadwalk.errors import InputError

DEFAULT_HOST = "127.0.0.1"
DEFAULT_PORT = 8000
#: Largest request body accepted, bytes (a graph of a few hundred circles fits easily).
MAX_BODY = 256 * 1024
#: Most circles in one graph.
MAX_CIRCLES = 200
#: Frame rate of the walk the editor plays and exports.
WALK_FPS = 30.0
#: Longest walk the editor makes, seconds of animation.
MAX_WALK_SECONDS = 600.0
#: Longest walk the editor renders to MP4, seconds of animation.
MAX_RENDER_SECONDS = 300.0
#: Render jobs kept (older ones and their files are deleted).
MAX_JOBS = 8
GAITS = ("walk", "trot", "pace")
CAMERAS = ("follow", "chase", "top", "fixed")
EXAMPLES = ("fig2", "figure8", "open")
WALK_FIELDS = ("graph", "speed", "gait", "size", "laps")
RENDER_FIELDS = (*WALK_FIELDS, "width", "height", "camera")
ROUTE_FIELDS = (
    "points", "min_radius", "corners", "start_heading", "goal_heading", "obstacles", "margin",
)  # fmt: skip
#: Most obstacles of one route request.
MAX_OBSTACLES = 200
#: Most points of one route request.
MAX_ROUTE_POINTS = 50

STATIC = FilePath(str(resources.files("quadwalk.edit") / "static"))
log = logging.getLogger("quadwalk.edit")


# ------------------------------------------------------------------ documented bodies
# These describe the bodies for OpenAPI only; the library validates them.


class CircleDoc(BaseModel):
    """One circle of the path graph."""

    model_config = ConfigDict(extra="forbid")
    center: tuple[float, float] = Field(description="centre (x, y) on the ground, metres")
    radius: float = Field(gt=0, description="metres")
    sense: Literal["cw", "ccw"] | None = Field(
        None, description="travel sense; optional when 'tangents' is given"
    )


class GraphDoc(BaseModel):
    """A path graph document: the JSON format of ``quadwalk path``."""

    model_config = ConfigDict(extra="forbid")
    name: str | None = None
    circles: list[CircleDoc] = Field(min_length=2, max_length=MAX_CIRCLES)
    tangents: list[Literal["external", "internal"]] | None = Field(
        None, description="kind of the tangent leaving each circle (n-1 open, n closed)"
    )
    first_sense: Literal["cw", "ccw"] | None = Field(None, description="sense of C1")
    closed: bool = False
    start_angle: float | None = Field(None, description="open graphs: degrees on C1")
    end_angle: float | None = Field(None, description="open graphs: degrees on Cn")


class WalkRequest(BaseModel):
    """Which dog walks which graph, and how."""

    model_config = ConfigDict(extra="forbid")
    graph: GraphDoc
    speed: float = Field(1.0, ge=0.05, le=10.0, description="m/s")
    gait: Literal["walk", "trot", "pace"] = "walk"
    size: float = Field(1.0, ge=0.2, le=5.0, description="1 = Labrador, withers 0.57 m")
    laps: float = Field(1.0, ge=0.05, le=50.0, description="closed graphs only; else ignored")


class RenderRequest(WalkRequest):
    """A walk request and the video wanted."""

    width: int = Field(640, ge=64, le=1920, multiple_of=2, description="pixels")
    height: int = Field(360, ge=64, le=1080, multiple_of=2, description="pixels")
    camera: Literal["follow", "chase", "top", "fixed"] = "follow"


class RouteRequest(BaseModel):
    """Points to route through, start to goal (the paper's open problem: path generation)."""

    model_config = ConfigDict(extra="forbid")
    points: list[tuple[float, float]] = Field(
        min_length=2, max_length=50, description="start, waypoints..., goal; metres"
    )
    min_radius: float = Field(1.0, ge=1e-3, le=100, description="smallest turning radius, metres")
    corners: bool = Field(
        False, description="keep the polyline and round its corners, instead of the shortest route"
    )
    start_heading: float | None = Field(
        None, description="degrees ccw from +x; default: towards the second point"
    )
    goal_heading: float | None = Field(
        None, description="degrees; default: the direction from the last-but-one point"
    )
    obstacles: list[dict[str, Any]] | None = Field(
        None,
        description="circles {'center': [x, y], 'radius': r} and polygons "
        "{'polygon': [[x, y], ...]} to route around (the format of `quadwalk route --obstacles`)",
    )
    margin: float = Field(
        0.2, ge=0, le=10, description="dog half-width plus clearance kept from obstacles, metres"
    )


class ApiError(BaseModel):
    """Every 4xx (and, for a bug, the 500) answer."""

    error: str = Field(description="one line, naming the circle, field or value and why")
    field: str | None = Field(None, description="e.g. 'circles[2].radius', 'tangents[1]'")
    circles: list[int] = Field(default_factory=list, description="circles named, 1-based (C3 = 3)")
    tangents: list[int] = Field(
        default_factory=list, description="tangents named, 0-based into 'tangents'"
    )
    segments: list[str] = Field(default_factory=list, description="segments named, e.g. 'A5'")
    obstacles: list[int] = Field(
        default_factory=list, description="route obstacles named, 1-based in the request's order"
    )


class PathInfo(BaseModel):
    length: float = Field(description="metres")
    closed: bool
    segments: list[dict[str, Any]] = Field(description="as `quadwalk path --json`")
    candidate_tangents: list[list[list[float]]] = Field(
        description="every common tangent of consecutive circles: [[x0, y0], [x1, y1]]"
    )
    senses: list[Literal["cw", "ccw"]]


class RouteInfo(BaseModel):
    graph: dict[str, Any] = Field(description="the generated path graph document")
    length: float = Field(description="metres")
    mode: Literal["dubins", "waypoints", "corners", "obstacles"]
    detail: str
    path: PathInfo = Field(description="the graph's segments, as POST /api/path answers")


class CheckSummary(BaseModel):
    frames: int
    fps: float
    duration: float = Field(description="seconds")
    length: float = Field(description="metres of path walked per lap")
    speed: float
    gait: str
    size: float
    laps: float
    report: dict[str, Any] = Field(description="`quadwalk check --json`")


class RenderJobInfo(BaseModel):
    id: str
    state: Literal["queued", "running", "done", "failed"]
    done: int = Field(description="frames rendered")
    total: int = Field(description="frames to render")
    error: str | None = None
    url: str | None = Field(None, description="the MP4, once done")
    status_url: str
    frames: int


# ------------------------------------------------------------------ errors


class BodyTooLargeError(Exception):
    def __init__(self, size: int | None, limit: int) -> None:
        got = f"{size} bytes; " if size else ""
        super().__init__(f"request body too large ({got}the limit is {limit} bytes)")


_CIRCLE_FIELD = re.compile(r"^C(\d+): (center|radius|sense)\b")
_LIST_FIELD = re.compile(r"^(tangents|points)\[(\d+)\]")
_TOP_FIELD = re.compile(
    r"^'?(circles|tangents|closed|first_sense|start_angle|end_angle|name|speed|gait|size|laps"
    r"|graph|width|height|camera|points|min_radius|corners|start_heading|goal_heading|obstacles"
    r"|margin)'?\b"
)


#: build_path's message when a chosen tangent does not exist (it names both circles).
_NO_TANGENT = re.compile(r"\bno (?:internal |external )?tangent between them\b")


def error_body(message: str) -> dict:
    """What ``message`` (one of the library's) names: field, circles, tangents, segments."""
    circles = {int(m) for m in re.findall(r"\bC(\d+)\b", message)}
    segments = list(dict.fromkeys(re.findall(r"\b([AL]\d+)\b", message)))
    tangents: set[int] = set()
    for label in segments:
        k = int(label[1:])
        if label[0] == "A":
            circles.add((k + 1) // 2)  # A(2i-1) lies on C_i
        elif k >= 2:
            tangents.add(k // 2 - 1)  # L(2i) leaves C_i
    field_name = None
    if m := _CIRCLE_FIELD.match(message):
        field_name = f"circles[{int(m[1]) - 1}].{m[2]}"
    elif m := _LIST_FIELD.match(message):
        field_name = f"{m[1]}[{m[2]}]"
        if m[1] == "tangents":
            tangents.add(int(m[2]))
    elif m := re.match(r"^C(\d+):", message):
        field_name = f"circles[{int(m[1]) - 1}]"
    elif m := _TOP_FIELD.match(message):
        field_name = m[1]
    elif m := re.match(r"^(?:unknown|missing) field '(\w+)'", message):
        field_name = m[1]
    elif m := re.search(r"\bpoints\[(\d+)\]", message):
        field_name = f"points[{m[1]}]"
    elif m := re.match(r"^obstacle (\d+):", message):
        field_name = f"obstacles[{int(m[1]) - 1}]"
    if _NO_TANGENT.search(message) and len(circles) == 2:
        # Only consecutive circles have a tangent: Ci -> Ci+1 is tangents[i-1], and the
        # pair C1, Cn is the one closing the loop, tangents[n-1].
        a, b = sorted(circles)
        tangents.add(a - 1 if b == a + 1 else b - 1)
    return {
        "error": message,
        "field": field_name,
        "circles": sorted(circles),
        "tangents": sorted(tangents),
        "segments": segments,
        "obstacles": sorted({int(k) for k in re.findall(r"\bobstacle (\d+)\b", message)}),
    }


# ------------------------------------------------------------------ validation


async def read_json(request: Request, limit: int) -> Any:
    """The request's JSON body, or InputError / BodyTooLargeError naming what is wrong."""
    declared = request.headers.get("content-length")
    if declared is not None and declared.isdigit() and int(declared) > limit:
        raise BodyTooLargeError(int(declared), limit)
    chunks, total = [], 0
    async for chunk in request.stream():  # a lying or missing length is caught here
        total += len(chunk)
        if total > limit:
            raise BodyTooLargeError(None, limit)
        chunks.append(chunk)
    raw = b"".join(chunks)
    if not raw.strip():
        raise InputError("empty request body: expected a JSON object")
    try:
        return json.loads(raw.decode("utf-8"), parse_constant=_no_constant)
    except UnicodeDecodeError:
        raise InputError("request body is not UTF-8 text") from None
    except json.JSONDecodeError as e:
        raise InputError(f"invalid JSON: {e.msg} at line {e.lineno} column {e.colno}") from None
    except RecursionError:
        raise InputError("invalid JSON: nested too deeply") from None


def _no_constant(name: str) -> Any:
    raise InputError(f"invalid JSON: {name} is not a JSON number")


def _graph(doc: Any):  # -> PathGraph
    from quadwalk.path import path_graph_from_dict

    if isinstance(doc, dict) and isinstance(doc.get("circles"), list):
        if len(doc["circles"]) > MAX_CIRCLES:
            raise InputError(
                f"too many circles: {len(doc['circles'])} (the editor takes at most {MAX_CIRCLES})"
            )
    return path_graph_from_dict(doc)


def _path(doc: Any):  # -> (PathGraph, Path)
    from quadwalk.path import build_path

    graph = _graph(doc)
    return graph, build_path(graph)


def path_info(doc: Any) -> dict[str, Any]:
    """The answer of ``POST /api/path`` for a graph document (see :class:`PathInfo`)."""
    from quadwalk.cli import path_segments_json
    from quadwalk.path.graph import SENSE_NAMES
    from quadwalk.render.plots import candidate_tangents

    graph, path = _path(doc)
    return {
        "length": float(path.total_length),
        "closed": graph.closed,
        "segments": path_segments_json(path),
        "candidate_tangents": candidate_tangents(graph).tolist(),
        "senses": [SENSE_NAMES[c.sense] for c in graph.circles],
    }


def _number(req: dict[str, Any], key: str, default: float, lo: float, hi: float) -> float:
    v = req.get(key, default)
    if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
        raise InputError(f"{key!r} must be a number, got {json.dumps(v)}")
    if not lo <= v <= hi:
        raise InputError(f"{key!r} must be between {lo:g} and {hi:g}, got {v:g}")
    return float(v)


def _choice(req: dict[str, Any], key: str, default: str, options: tuple[str, ...]) -> str:
    v = req.get(key, default)
    if not isinstance(v, str) or v not in options:
        raise InputError(f"{key!r} must be one of {', '.join(options)}, got {json.dumps(v)}")
    return v


@dataclass(frozen=True)
class WalkSpec:
    """A validated walk request."""

    graph: Any  # PathGraph
    path: Any  # Path
    speed: float
    gait: str
    size: float
    laps: float

    @property
    def duration(self) -> float:
        """Seconds of walking asked for (before any standing start and stop)."""
        return self.path.total_length * self.laps / self.speed


def walk_spec(req: Any, fields: tuple[str, ...] = WALK_FIELDS) -> WalkSpec:
    """Validate a walk request body (InputError naming the field otherwise)."""
    if not isinstance(req, dict):
        raise InputError('expected a JSON object {"graph": {...}, "speed", "gait", "size", "laps"}')
    unknown = sorted(set(req) - set(fields))
    if unknown:
        raise InputError(f"unknown field {unknown[0]!r} (known: {', '.join(sorted(fields))})")
    if "graph" not in req:
        raise InputError("missing field 'graph' (the path graph document)")
    graph, path = _path(req["graph"])
    speed = _number(req, "speed", 1.0, 0.05, 10.0)
    size = _number(req, "size", 1.0, 0.2, 5.0)
    laps = _number(req, "laps", 1.0, 0.05, 50.0)
    if not graph.closed:
        laps = 1.0  # an open path is walked once; the page may still send its laps control
    gait = _choice(req, "gait", "walk", GAITS)
    spec = WalkSpec(graph, path, speed, gait, size, laps)
    if spec.duration > MAX_WALK_SECONDS:
        raise InputError(
            f"the walk is {path.total_length * laps:.0f} m long: at {speed:g} m/s it takes "
            f"{spec.duration / 60:.0f} min; the editor walks at most "
            f"{MAX_WALK_SECONDS / 60:.0f} min"
        )
    return spec


def make_walk(spec: WalkSpec):  # -> Animation
    from quadwalk.animate import walk

    return walk(
        spec.graph, speed=spec.speed, gait=spec.gait, fps=WALK_FPS, laps=spec.laps, size=spec.size
    )


def summary(spec: WalkSpec, anim: Any) -> dict[str, Any]:
    from quadwalk.metrics import check

    return {
        "frames": int(anim.n_frames),
        "fps": float(anim.fps),
        "duration": float(anim.time[-1] - anim.time[0]),
        "length": float(spec.path.total_length),
        "speed": spec.speed,
        "gait": spec.gait,
        "size": spec.size,
        "laps": spec.laps,
        "report": check(anim).to_dict(),
    }


def _api_words(message: str, n: int) -> str:
    """A route planner's message, which names command-line options, in the API's field names."""
    last = f"points[{n - 1}]"
    msg = re.sub(r"--via #(\d+)|\bvia (\d+)\b", lambda m: f"points[{m[1] or m[2]}]", message)
    msg = msg.replace("--start", "points[0]").replace("--goal", last)
    msg = re.sub(r"^start\b", "points[0]", msg)
    msg = re.sub(r"^goal\b", last, msg)
    msg = msg.replace("from start to goal", f"from points[0] to {last}")
    msg = msg.replace("from the start", "from points[0]")
    msg = msg.replace("move start or goal", "move the points")
    msg = msg.replace("--clearance or --half-width", "margin")
    for flag in ("min-radius", "obstacles", "corners"):
        msg = msg.replace(f"--{flag}", flag.replace("-", "_"))
    return msg


def route_doc(req: Any) -> dict[str, Any]:
    """Validate a route request and generate its path graph (see :class:`RouteRequest`)."""
    from quadwalk.path import path_graph_to_dict
    from quadwalk.route.plan import plan_route

    if not isinstance(req, dict):
        raise InputError('expected a JSON object {"points": [[x, y], ...], "min_radius", ...}')
    unknown = sorted(set(req) - set(ROUTE_FIELDS))
    if unknown:
        raise InputError(f"unknown field {unknown[0]!r} (known: {', '.join(sorted(ROUTE_FIELDS))})")
    pts = req.get("points")
    if not isinstance(pts, list) or not 2 <= len(pts) <= MAX_ROUTE_POINTS:
        raise InputError(
            f"'points' must be a list of 2 to {MAX_ROUTE_POINTS} points [x, y] "
            "(start, waypoints..., goal)"
        )
    points = []
    for i, p in enumerate(pts):
        ok = isinstance(p, list) and len(p) == 2
        ok = ok and all(not isinstance(v, bool) and isinstance(v, int | float) for v in p)
        if not ok or not all(math.isfinite(v) and abs(v) <= 1e6 for v in p):
            raise InputError(
                f"points[{i}] must be [x, y] in metres within 1e6, got {json.dumps(p)}"
            )
        points.append((float(p[0]), float(p[1])))
    for i in range(1, len(points)):
        if points[i] == points[i - 1]:
            raise InputError(f"points[{i}] repeats points[{i - 1}]: nothing to route between them")
    radius = _number(req, "min_radius", 1.0, 1e-3, 100.0)
    corners = req.get("corners", False)
    if not isinstance(corners, bool):
        raise InputError(f"'corners' must be true or false, got {json.dumps(corners)}")
    headings = []
    for key, (a, b) in (("start_heading", points[:2]), ("goal_heading", points[-2:])):
        if req.get(key) is None:
            headings.append(math.atan2(b[1] - a[1], b[0] - a[0]))
        else:
            headings.append(math.radians(_number(req, key, 0.0, -1e6, 1e6)))
    obstacles = None
    if req.get("obstacles") is not None:
        from quadwalk.route.obstacles import obstacles_from_json

        if isinstance(req["obstacles"], list) and len(req["obstacles"]) > MAX_OBSTACLES:
            raise InputError(
                f"too many obstacles: {len(req['obstacles'])} (at most {MAX_OBSTACLES})"
            )
        if req["obstacles"]:
            obstacles = obstacles_from_json(req["obstacles"])
    margin = 0.2 if req.get("margin") is None else _number(req, "margin", 0.2, 0.0, 10.0)
    start, goal = (*points[0], headings[0]), (*points[-1], headings[1])
    try:
        plan = plan_route(
            start, goal, radius, via=points[1:-1], corners=corners, obstacles=obstacles,
            margin=margin,
        )  # fmt: skip
    except InputError as e:  # the planner speaks the command line's words: speak the API's
        raise InputError(_api_words(str(e), len(points))) from None
    doc = path_graph_to_dict(plan.graph)
    return {
        "graph": doc,
        "length": float(plan.length),
        "mode": plan.mode,
        "detail": plan.detail,
        "path": path_info(doc),  # built from the document: what the page loads is valid
    }


# ------------------------------------------------------------------ render jobs


class RenderCancelledError(Exception):
    """A render stopped because the server is stopping."""


@dataclass
class RenderJob:
    id: str
    total: int
    file: FilePath
    state: str = "queued"
    done: int = 0
    error: str | None = None

    def info(self) -> dict[str, Any]:
        return {
            "id": self.id,
            "state": self.state,
            "done": self.done,
            "total": self.total,
            "error": self.error,
            "url": f"/api/render/{self.id}/video" if self.state == "done" else None,
            "status_url": f"/api/render/{self.id}",
            "frames": self.total,
        }


class RenderJobs:
    """MP4 renders run one at a time on a worker thread, into the server's own folder."""

    def __init__(self, folder: FilePath, max_jobs: int = MAX_JOBS) -> None:
        self.folder = folder
        self.max_jobs = max_jobs
        self.jobs: OrderedDict[str, RenderJob] = OrderedDict()
        self.lock = threading.Lock()
        self.pool = ThreadPoolExecutor(max_workers=1, thread_name_prefix="quadwalk-render")
        self.closing = threading.Event()
        self.futures: list[Future[None]] = []

    def submit(self, spec: WalkSpec, size: tuple[int, int], camera: str) -> RenderJob:
        from quadwalk.render.video import frame_indices

        anim = make_walk(spec)
        job_id = uuid.uuid4().hex
        job = RenderJob(job_id, len(frame_indices(anim, WALK_FPS)), self.folder / f"{job_id}.mp4")
        with self.lock:
            self.jobs[job_id] = job
            while len(self.jobs) > self.max_jobs:
                _, old = self.jobs.popitem(last=False)
                if old.state in ("done", "failed"):
                    old.file.unlink(missing_ok=True)
                else:  # still wanted by someone: keep it, drop nothing more
                    self.jobs[old.id] = old
                    self.jobs.move_to_end(old.id, last=False)
                    break
        future = self.pool.submit(self._run, job, anim, size, camera)
        with self.lock:
            self.futures = [f for f in self.futures if not f.done()] + [future]
        return job

    def _run(self, job: RenderJob, anim: Any, size: tuple[int, int], camera: str) -> None:
        from quadwalk.render.video import render_video

        job.state = "running"

        def on_frame(done: int, total: int) -> None:
            job.done, job.total = done, total
            if self.closing.is_set():  # the server stops: don't keep it waiting for minutes
                raise RenderCancelledError("the server stopped")

        try:
            render_video(
                anim, job.file, size=size, camera=camera, fps=WALK_FPS, progress=False,
                on_frame=on_frame,
            )  # fmt: skip
            job.state = "done"
        except RenderCancelledError as e:
            job.error = f"cancelled: {e}"
            job.state = "failed"
        except Exception as e:  # a failed render is the job's state, not a crash
            log.exception("render %s failed", job.id)
            job.error = f"{type(e).__name__}: {e}".splitlines()[0]
            job.state = "failed"

    def get(self, job_id: str) -> RenderJob:
        with self.lock:
            job = self.jobs.get(job_id)
        if job is None:
            raise LookupError(f"no render job {job_id!r} (finished jobs are kept {self.max_jobs})")
        return job

    def close(self, timeout: float = 10.0) -> None:
        """Stop: queued renders are dropped, the running one ends at its next frame."""
        self.closing.set()
        self.pool.shutdown(wait=False, cancel_futures=True)
        with self.lock:
            running = [f for f in self.futures if not f.done()]
        futures_wait(running, timeout)


# ------------------------------------------------------------------ the app


def _example_doc(name: str) -> dict[str, Any]:
    from quadwalk.cli import example_file

    if name not in EXAMPLES:
        raise LookupError(f"no example named {name!r} (examples: {', '.join(EXAMPLES)})")
    return json.loads(example_file(name).read_text())


def _plain(status: int, message: str) -> JSONResponse:
    return JSONResponse(error_body(message), status_code=status)


ERRORS: dict[int | str, dict[str, Any]] = {
    400: {"model": ApiError, "description": "invalid body: the message names the field"},
    413: {"model": ApiError, "description": "body over the size limit"},
}
NOT_FOUND: dict[int | str, dict[str, Any]] = {
    404: {"model": ApiError, "description": "no such example or render job"}
}


def _body_doc(model: type[BaseModel]) -> dict[str, Any]:
    ref = {"$ref": f"#/components/schemas/{model.__name__}"}
    return {"requestBody": {"required": True, "content": {"application/json": {"schema": ref}}}}


def create_app(initial: dict[str, Any] | None = None, *, max_body: int = MAX_BODY) -> FastAPI:
    """The editor's app; ``initial`` is the graph document it opens with (default fig2)."""
    start = initial if initial is not None else _example_doc("fig2")
    folder = tempfile.TemporaryDirectory(prefix="quadwalk-edit-")  # removed when collected
    jobs = RenderJobs(FilePath(folder.name))
    meshes: OrderedDict[float, Any] = OrderedDict()  # dog size -> DogMesh (60 ms to build)
    mesh_lock = threading.Lock()

    @contextlib.asynccontextmanager
    async def lifespan(app: FastAPI) -> AsyncIterator[None]:
        yield
        jobs.close()
        folder.cleanup()

    app = FastAPI(
        title="quadwalk editor API",
        version="1",
        summary="Validate path graphs, walk the dog along them, export and render the walk.",
        lifespan=lifespan,
        docs_url=None,  # served below from the vendored Swagger UI: the docs work offline
        redoc_url=None,
    )
    app.state.folder = folder
    app.state.jobs = jobs

    def openapi() -> dict[str, Any]:
        if app.openapi_schema is None:
            schema = get_openapi(
                title=app.title, version=app.version, summary=app.summary, routes=app.routes
            )
            comps = schema.setdefault("components", {}).setdefault("schemas", {})
            for model in (GraphDoc, WalkRequest, RenderRequest, RouteRequest):
                s = model.model_json_schema(ref_template="#/components/schemas/{model}")
                comps.update(s.pop("$defs", {}))
                comps[model.__name__] = s
            app.openapi_schema = schema
        return app.openapi_schema

    app.openapi = openapi  # type: ignore[method-assign]

    @app.exception_handler(InputError)
    async def _input_error(request: Request, e: InputError) -> JSONResponse:
        return _plain(400, str(e))

    @app.exception_handler(BodyTooLargeError)
    async def _too_large(request: Request, e: BodyTooLargeError) -> JSONResponse:
        return _plain(413, str(e))

    @app.exception_handler(LookupError)
    async def _not_found(request: Request, e: LookupError) -> JSONResponse:
        return _plain(404, str(e.args[0]) if e.args else "not found")

    @app.exception_handler(StarletteHTTPException)
    async def _http_error(request: Request, e: StarletteHTTPException) -> JSONResponse:
        return _plain(e.status_code, f"{e.status_code}: {e.detail}")

    @app.exception_handler(RequestValidationError)
    async def _invalid(request: Request, e: RequestValidationError) -> JSONResponse:
        first = e.errors()[0] if e.errors() else {"loc": (), "msg": "invalid request"}
        where = ".".join(str(p) for p in first.get("loc", ()))
        return _plain(400, f"{where}: {first.get('msg')}" if where else str(first.get("msg")))

    @app.exception_handler(Exception)
    async def _bug(request: Request, e: Exception) -> JSONResponse:
        log.exception("unexpected error in %s", request.url.path)
        return _plain(500, f"internal error: {type(e).__name__}: {e}".splitlines()[0])

    @app.middleware("http")
    async def _log_failures(request: Request, call_next: Any) -> Response:
        response = await call_next(request)
        if response.status_code >= 400:
            log.warning("%s %s -> %d", request.method, request.url.path, response.status_code)
        return response

    app.mount("/static", StaticFiles(directory=STATIC), name="static")

    @app.get("/docs", include_in_schema=False)
    async def docs() -> HTMLResponse:
        return get_swagger_ui_html(
            openapi_url="/openapi.json",
            title=f"{app.title} — docs",
            swagger_js_url="/static/swagger/swagger-ui-bundle.js",
            swagger_css_url="/static/swagger/swagger-ui.css",
            swagger_favicon_url="data:,",
            swagger_ui_parameters={"validatorUrl": None},
        )

    @app.get("/", include_in_schema=False)
    async def index() -> FileResponse:
        return FileResponse(STATIC / "index.html", headers={"Cache-Control": "no-cache"})

    @app.get("/api/examples", summary="The bundled example graphs")
    async def examples() -> dict[str, Any]:
        items = [{"name": n, "title": _example_doc(n).get("name", n)} for n in EXAMPLES]
        return {"examples": items, "initial": None if initial is not None else "fig2"}

    @app.get("/api/initial", summary="The graph document the editor opens with")
    async def initial_doc() -> dict[str, Any]:
        return start

    @app.get("/api/example/{name}", summary="A bundled example graph", responses=NOT_FOUND)
    async def example(name: str) -> dict[str, Any]:
        return _example_doc(name)

    @app.post(
        "/api/path",
        summary="Validate a path graph: its segments, or what is wrong",
        response_model=PathInfo,
        responses=ERRORS,
        openapi_extra=_body_doc(GraphDoc),
    )
    async def path_endpoint(request: Request) -> Any:
        return await run_in_threadpool(path_info, await read_json(request, max_body))

    def glb_of(spec: WalkSpec) -> tuple[bytes, dict[str, Any]]:
        from quadwalk.export.gltf import gltf_document
        from quadwalk.export.mesh import dog_mesh

        anim = make_walk(spec)
        with mesh_lock:
            mesh = meshes.get(spec.size)
            if mesh is None:
                mesh = meshes[spec.size] = dog_mesh(anim.skeleton)
                while len(meshes) > 8:
                    meshes.popitem(last=False)
        glb = b"".join(gltf_document(anim, mesh).save_to_bytes())
        return glb, summary(spec, anim)

    @app.post(
        "/api/walk",
        summary="Walk the dog: the animation as a skinned GLB",
        response_class=Response,
        responses={200: {"content": {"model/gltf-binary": {}}}, **ERRORS},
        openapi_extra=_body_doc(WalkRequest),
    )
    async def walk_endpoint(request: Request) -> Response:
        spec = walk_spec(await read_json(request, max_body))
        glb, info = await run_in_threadpool(glb_of, spec)
        return Response(
            glb,
            media_type="model/gltf-binary",
            headers={
                "X-Quadwalk-Check": json.dumps(info, separators=(",", ":")),
                "Cache-Control": "no-store",
                "Content-Disposition": 'inline; filename="walk.glb"',
            },
        )

    @app.post(
        "/api/check",
        summary="Walk the dog: its motion metrics",
        response_model=CheckSummary,
        responses=ERRORS,
        openapi_extra=_body_doc(WalkRequest),
    )
    async def check_endpoint(request: Request) -> Any:
        spec = walk_spec(await read_json(request, max_body))
        return await run_in_threadpool(lambda: summary(spec, make_walk(spec)))

    def bvh_of(spec: WalkSpec) -> bytes:
        from quadwalk.export.bvh import write_bvh

        buf = io.StringIO()
        write_bvh(make_walk(spec), buf)
        return buf.getvalue().encode()

    @app.post(
        "/api/bvh",
        summary="Walk the dog: the skeleton motion as BVH",
        response_class=Response,
        responses={200: {"content": {"text/plain": {}}}, **ERRORS},
        openapi_extra=_body_doc(WalkRequest),
    )
    async def bvh_endpoint(request: Request) -> Response:
        spec = walk_spec(await read_json(request, max_body))
        data = await run_in_threadpool(bvh_of, spec)
        return Response(
            data,
            media_type="text/plain; charset=utf-8",
            headers={"Content-Disposition": 'attachment; filename="walk.bvh"'},
        )

    @app.post(
        "/api/render",
        summary="Render the walk to MP4 in the background",
        status_code=202,
        response_model=RenderJobInfo,
        responses=ERRORS,
        openapi_extra=_body_doc(RenderRequest),
    )
    async def render_endpoint(request: Request) -> Any:
        req = await read_json(request, max_body)
        spec = walk_spec(req, RENDER_FIELDS)
        width = int(_number(req, "width", 640, 64, 1920))
        height = int(_number(req, "height", 360, 64, 1080))
        if width != req.get("width", 640) or height != req.get("height", 360):
            raise InputError("'width' and 'height' must be whole numbers of pixels")
        if width % 2 or height % 2:
            raise InputError(f"MP4 needs an even 'width' and 'height', got {width}x{height}")
        camera = _choice(req, "camera", "follow", CAMERAS)
        if spec.duration > MAX_RENDER_SECONDS:
            raise InputError(
                f"the walk takes {spec.duration:.0f} s: the editor renders at most "
                f"{MAX_RENDER_SECONDS:.0f} s (fewer laps or a faster walk)"
            )
        job = await run_in_threadpool(jobs.submit, spec, (width, height), camera)
        return job.info()

    @app.get(
        "/api/render/{job_id}",
        summary="A render job's state and progress",
        response_model=RenderJobInfo,
        responses=NOT_FOUND,
    )
    async def render_status(job_id: str) -> Any:
        return jobs.get(job_id).info()

    @app.get(
        "/api/render/{job_id}/video",
        summary="The rendered MP4",
        response_class=FileResponse,
        responses={
            200: {"content": {"video/mp4": {}}},
            409: {"model": ApiError, "description": "the render is not done (or failed)"},
            **NOT_FOUND,
        },
    )
    async def render_video_file(job_id: str) -> Response:
        job = jobs.get(job_id)
        if job.state != "done":
            msg = job.error if job.state == "failed" else f"the render is {job.state}"
            return _plain(409, f"render {job_id}: {msg}")
        return FileResponse(job.file, media_type="video/mp4", filename="walk.mp4")

    @app.post(
        "/api/route",
        summary="Generate a path graph through points (start, waypoints, goal)",
        response_model=RouteInfo,
        responses=ERRORS,
        openapi_extra=_body_doc(RouteRequest),
    )
    async def route_endpoint(request: Request) -> Any:
        return await run_in_threadpool(route_doc, await read_json(request, max_body))

    @app.post(
        "/api/save",
        summary="The validated graph document, as a download",
        responses={200: {"content": {"application/json": {}}}, **ERRORS},
        openapi_extra=_body_doc(GraphDoc),
    )
    async def save(request: Request) -> Response:
        from quadwalk.path import path_graph_to_dict

        doc = await read_json(request, max_body)
        out = path_graph_to_dict(_graph(doc))
        if isinstance(doc.get("name"), str):
            out = {"name": doc["name"]} | out
        return Response(
            json.dumps(out, indent=2) + "\n",
            media_type="application/json",
            headers={"Content-Disposition": 'attachment; filename="path-graph.json"'},
        )

    return app


def load_initial(file: str | FilePath | None) -> dict[str, Any] | None:
    """The document in ``file`` (validated as a path graph), or None without a file."""
    if file is None:
        return None
    from quadwalk.path import load_path_graph

    load_path_graph(file)  # one-line InputError for a missing or invalid file
    return json.loads(FilePath(file).read_text())


class EditorServer:
    """The editor served by uvicorn on a socket bound before serving.

    ``serve_forever()`` blocks (Ctrl-C stops it); as a context manager it
    serves on a background thread until the block ends.
    """

    def __init__(self, app: FastAPI, sock: socket.socket) -> None:
        import uvicorn

        self.app = app
        self.socket = sock
        config = uvicorn.Config(app, log_level="warning", access_log=False, lifespan="on")
        self._server = uvicorn.Server(config)
        self._thread: threading.Thread | None = None

    @property
    def host(self) -> str:
        return self.socket.getsockname()[0]

    @property
    def port(self) -> int:
        return int(self.socket.getsockname()[1])

    @property
    def url(self) -> str:
        """Where a browser on this machine finds the editor."""
        host = self.host
        if self.everywhere:  # loopback is among every interface
            host = "127.0.0.1" if host == "0.0.0.0" else "::1"
        shown = f"[{host}]" if ":" in host else host
        return f"http://{shown}:{self.port}/"

    @property
    def everywhere(self) -> bool:
        """Whether the server listens on every interface (``--host 0.0.0.0`` or ``::``)."""
        return self.host in ("0.0.0.0", "::")

    def serve_forever(self) -> None:
        try:
            self._server.run(sockets=[self.socket])
        finally:
            self.socket.close()

    def stop(self) -> None:
        self._server.should_exit = True

    def __enter__(self) -> EditorServer:
        self._thread = threading.Thread(target=self.serve_forever, daemon=True)
        self._thread.start()
        deadline = time.monotonic() + 30
        while not self._server.started:
            if not self._thread.is_alive() or time.monotonic() > deadline:
                raise RuntimeError("the editor server did not start")
            time.sleep(0.01)
        return self

    def __exit__(self, *exc: object) -> None:
        self.stop()
        if self._thread is not None:
            self._thread.join(timeout=10)


def make_server(
    file: str | FilePath | None = None, host: str = DEFAULT_HOST, port: int = DEFAULT_PORT
) -> EditorServer:
    """The editor on ``host:port`` (``port`` 0: a free one), bound but not yet serving."""
    app = create_app(load_initial(file))
    import quadwalk.animate
    import quadwalk.export.gltf
    import quadwalk.metrics
    import quadwalk.render.plots
    import quadwalk.route.plan  # noqa: F401  (imported now: the first edit answers at once)

    try:
        family, kind, _, _, address = socket.getaddrinfo(host, port, type=socket.SOCK_STREAM)[0]
        sock = socket.socket(family, kind)
        try:
            sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
            # Accepted connections inherit this: without it a small answer written after
            # its headers waits ~40 ms for the client's delayed ACK (Nagle).
            sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
            sock.bind(address)
            sock.listen(128)
        except OSError:
            sock.close()
            raise
    except socket.gaierror as e:
        raise InputError(f"cannot listen on {host}:{port}: {e.strerror or e}") from None
    except OSError as e:
        raise InputError(
            f"cannot listen on {host}:{port}: {e.strerror or e} (try --port)"
        ) from None
    return EditorServer(app, sock)


@contextlib.contextmanager
def serving(file: str | FilePath | None = None, host: str = DEFAULT_HOST) -> Iterator[str]:
    """Serve the editor on a free port of ``host`` for the block; yields its URL."""
    with make_server(file, host, 0) as server:
        yield server.url


__all__ = [
    "DEFAULT_HOST",
    "DEFAULT_PORT",
    "EditorServer",
    "create_app",
    "error_body",
    "make_server",
    "serving",
    "walk_spec",
]
