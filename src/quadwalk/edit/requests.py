"""The editor API's request bodies: read, validate, and turn into library calls.

A body is read with a size limit, decoded as strict JSON (no NaN, no
Infinity, no integer the float range cannot hold), and validated by the
library's own parsers, so that a bad body is a 4xx naming the field and never
a 500. Every number goes through :func:`number_field`, whatever its size.
Where the library words a field as the command line does (``--via #2``), the
API words the same error from a table (:func:`route_words`, :data:`WALK_WORDS`:
``points[2]``); the error's field and objects are data, never read from text.
"""

from __future__ import annotations

import json
import math
import threading
from dataclasses import dataclass
from typing import Any

import numpy as np
from starlette.requests import Request

from quadwalk.edit.errors import BodyTooLargeError
from quadwalk.edit.limits import (
    CAMERAS,
    DEFAULT_MARGIN,
    DOG_SIZES,
    GAITS,
    HEIGHT_RANGE,
    LAPS_RANGE,
    MARGIN_RANGE,
    MAX_CIRCLES,
    MAX_OBSTACLES,
    MAX_RENDER_SECONDS,
    MAX_ROUTE_POINTS,
    MAX_SPEED_KNOTS,
    MAX_WALK_SECONDS,
    MIN_RADIUS_RANGE,
    RENDER_FIELDS,
    ROUTE_FIELDS,
    SPEED_RANGE,
    WALK_FIELDS,
    WALK_FPS,
    WIDTH_RANGE,
)
from quadwalk.errors import InputError, Name, Ref, Words, field_name
from quadwalk.validate import number, shown


def field(*key: str | int) -> Name:
    """The request field ``key`` as the API's messages name it: ``'points[1]'``."""
    return Name(key, repr(field_name(key)))


def number_field(value: Any, key: Name | str, lo: float, hi: float) -> float:
    """``value`` as a float in ``[lo, hi]``, or an InputError naming ``key``
    (:func:`quadwalk.validate.number`: booleans, strings, non-finite values and
    integers of any size are refused without converting them first)."""
    return number(value, key if isinstance(key, Name) else field(key), lo, hi)


def route_words(n: int) -> Words:
    """How the API calls the route planner's fields for a request of ``n`` points
    (``via`` k is ``points[k]``), where the library words them as the command line."""
    return {
        "start": "points[0]", "goal": f"points[{n - 1}]", "via": "points[{}]",
        "poses": "the points", "min_radius": "min_radius", "margin": "margin",
        "obstacles": "obstacles", "corners": "corners",
    }  # fmt: skip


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
    except InputError:
        raise
    except ValueError:  # an integer literal of more digits than Python converts (4300)
        raise InputError("invalid JSON: an integer with too many digits") from None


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
    from quadwalk.path.graph import SENSE_NAMES, candidate_tangents
    from quadwalk.path.io import path_segments_json

    graph, path = _path(doc)
    return {
        "length": float(path.total_length),
        "closed": graph.closed,
        "segments": path_segments_json(path),
        "candidate_tangents": candidate_tangents(graph).tolist(),
        "senses": [SENSE_NAMES[c.sense] for c in graph.circles],
    }


def _choice(req: dict[str, Any], key: str, default: str, options: tuple[str, ...]) -> str:
    v = req.get(key, default)
    if not isinstance(v, str) or v not in options:
        raise InputError(field(key), f" must be one of {', '.join(options)}, got {shown(v)}")
    return v


@dataclass(frozen=True)
class WalkSpec:
    """A validated walk request."""

    graph: Any  # PathGraph
    path: Any  # Path
    speed: float | tuple[tuple[float, float], ...]  # m/s, or (s, V) knots
    gait: str
    size: float
    laps: float

    @property
    def distance(self) -> float:
        return float(self.path.total_length * self.laps)

    @property
    def duration(self) -> float:
        """Seconds of walking asked for (before any standing start and stop)."""
        if isinstance(self.speed, float):
            return self.distance / self.speed
        from quadwalk.gait.schedule import speed_profile
        from quadwalk.walkspec import walk_duration

        return walk_duration(speed_profile(list(self.speed)), 0.0, self.distance)

    @property
    def mean_speed(self) -> float:
        return self.distance / self.duration


#: Largest arc length of a speed profile's knot, metres.
MAX_KNOT_S = 1e6


def speed_field(value: Any) -> float | tuple[tuple[float, float], ...]:
    """``speed``: m/s, or a profile ``[[s, V], ...]`` of 2 to MAX_SPEED_KNOTS knots
    (arc length metres, increasing; m/s), linear between them."""
    if not isinstance(value, list):
        return number_field(value, "speed", *SPEED_RANGE)
    if not 2 <= len(value) <= MAX_SPEED_KNOTS:
        raise InputError(
            field("speed"), f" as a profile needs 2 to {MAX_SPEED_KNOTS} knots [s, V], "
            f"got {len(value)}"
        )  # fmt: skip
    knots = []
    for i, k in enumerate(value):
        if not isinstance(k, list) or len(k) != 2:
            raise InputError(
                f"speed[{i}] must be [s, V] (metres, m/s), got {shown(k)}", field=("speed", i)
            )
        s = number_field(k[0], field("speed", i), 0.0, MAX_KNOT_S)
        v = number_field(k[1], field("speed", i), *SPEED_RANGE)
        if knots and s <= knots[-1][0]:
            raise InputError(f"speed[{i}]: knot positions must increase, got {s:g} m after "
                             f"{knots[-1][0]:g} m", field=("speed", i))  # fmt: skip
        knots.append((s, v))
    return tuple(knots)


def walk_spec(req: Any, fields: tuple[str, ...] = WALK_FIELDS) -> WalkSpec:
    """Validate a walk request body (InputError naming the field otherwise)."""
    if not isinstance(req, dict):
        raise InputError('expected a JSON object {"graph": {...}, "speed", "gait", "size", "laps"}')
    unknown = sorted(set(req) - set(fields))
    if unknown:
        raise InputError(
            f"unknown field {unknown[0]!r} (known: {', '.join(sorted(fields))})", field=unknown[0]
        )
    if "graph" not in req:
        raise InputError("missing field 'graph' (the path graph document)", field="graph")
    graph, path = _path(req["graph"])
    speed = speed_field(req.get("speed", 1.0))
    size = number_field(req.get("size", 1.0), "size", *DOG_SIZES)
    laps = number_field(req.get("laps", 1.0), "laps", *LAPS_RANGE)
    if not graph.closed:
        laps = 1.0  # an open path is walked once; the page may still send its laps control
    gait = _choice(req, "gait", "auto", GAITS)
    spec = WalkSpec(graph, path, speed, gait, size, laps)
    if spec.duration > MAX_WALK_SECONDS:
        raise InputError(
            f"the walk is {path.total_length * laps:.0f} m long: at {spec.mean_speed:.3g} m/s "
            f"it takes {spec.duration / 60:.0f} min; the editor walks at most "
            f"{MAX_WALK_SECONDS / 60:.0f} min"
        )
    return spec


#: How the API calls the walk's fields where the library words them for the command line.
WALK_WORDS: Words = {"gait": '"gait": "auto"'}


def make_walk(spec: WalkSpec):  # -> Animation
    from quadwalk.animate import walk

    try:
        return walk(
            spec.graph, speed=spec.speed, gait=spec.gait, fps=WALK_FPS, laps=spec.laps,
            size=spec.size,
        )  # fmt: skip
    except InputError as e:
        raise e.reworded(WALK_WORDS) from None


def summary(spec: WalkSpec, anim: Any) -> dict[str, Any]:
    from quadwalk.metrics import check

    return {
        "frames": int(anim.n_frames),
        "fps": float(anim.fps),
        "duration": float(anim.time[-1] - anim.time[0]),
        "length": float(spec.path.total_length),
        "speed": spec.mean_speed,
        "speed_profile": None if isinstance(spec.speed, float) else [list(k) for k in spec.speed],
        "gait": spec.gait,
        "gaits": gait_segments(anim),
        "size": spec.size,
        "laps": spec.laps,
        "report": check(anim).to_dict(),
    }


def gait_segments(anim: Any) -> list[list[Any]]:
    """The walk's gaits in time: ``[[t_start, name], ...]``, one entry per change."""
    names = anim.frame_gait
    starts = np.concatenate([[0], np.flatnonzero(names[1:] != names[:-1]) + 1])
    return [[float(anim.time[i]), str(names[i])] for i in starts]


def route_doc(
    req: Any, *, cancel: threading.Event | None = None, deadline: float | None = None
) -> dict[str, Any]:
    """Validate a route request and generate its path graph (see :class:`RouteRequest`)."""
    from quadwalk.path import path_graph_to_dict
    from quadwalk.route.obstacles import MAX_COORD
    from quadwalk.route.plan import MAX_HEADING_DEG, plan_route

    if not isinstance(req, dict):
        raise InputError('expected a JSON object {"points": [[x, y], ...], "min_radius", ...}')
    unknown = sorted(set(req) - set(ROUTE_FIELDS))
    if unknown:
        raise InputError(
            f"unknown field {unknown[0]!r} (known: {', '.join(sorted(ROUTE_FIELDS))})",
            field=unknown[0],
        )
    pts = req.get("points")
    if not isinstance(pts, list) or not 2 <= len(pts) <= MAX_ROUTE_POINTS:
        raise InputError(
            field("points"), f" must be a list of 2 to {MAX_ROUTE_POINTS} points [x, y] "
            "(start, waypoints..., goal)"
        )  # fmt: skip
    points = []
    for i, p in enumerate(pts):
        numbers = isinstance(p, list) and len(p) == 2
        numbers = numbers and all(isinstance(v, int | float) and not isinstance(v, bool) for v in p)
        if not numbers:
            raise InputError(
                f"points[{i}] must be [x, y] in metres within {MAX_COORD:g}, got {shown(p)}",
                field=("points", i), objects=(Ref("point", i),),
            )  # fmt: skip
        x, y = (number_field(v, field("points", i), -MAX_COORD, MAX_COORD) for v in p)
        points.append((x, y))
    for i in range(1, len(points)):
        if points[i] == points[i - 1]:
            raise InputError(
                f"points[{i}] repeats points[{i - 1}]: nothing to route between them",
                field=("points", i), objects=(Ref("point", i - 1), Ref("point", i)),
            )  # fmt: skip
    radius = number_field(req.get("min_radius", 1.0), "min_radius", *MIN_RADIUS_RANGE)
    corners = req.get("corners", False)
    if not isinstance(corners, bool):
        raise InputError(field("corners"), f" must be true or false, got {shown(corners)}")
    headings = []
    for key, (a, b) in (("start_heading", points[:2]), ("goal_heading", points[-2:])):
        if req.get(key) is None:
            headings.append(math.atan2(b[1] - a[1], b[0] - a[0]))
        else:
            deg = number_field(req[key], key, -MAX_HEADING_DEG, MAX_HEADING_DEG)
            headings.append(math.radians(deg))
    obstacles = None
    if req.get("obstacles") is not None:
        from quadwalk.route.obstacles import obstacles_from_json

        if isinstance(req["obstacles"], list) and len(req["obstacles"]) > MAX_OBSTACLES:
            raise InputError(
                f"too many obstacles: {len(req['obstacles'])} (at most {MAX_OBSTACLES})"
            )
        if req["obstacles"]:
            obstacles = obstacles_from_json(req["obstacles"])
    margin = req.get("margin")
    margin = DEFAULT_MARGIN if margin is None else number_field(margin, "margin", *MARGIN_RANGE)
    start, goal = (*points[0], headings[0]), (*points[-1], headings[1])
    try:
        plan = plan_route(
            start, goal, radius, via=points[1:-1], corners=corners, obstacles=obstacles,
            margin=margin, cancel=cancel, deadline=deadline,
        )  # fmt: skip
    except InputError as e:  # the planner's names, in the API's words
        raise e.reworded(route_words(len(points))) from None
    doc = path_graph_to_dict(plan.graph)
    return {
        "graph": doc,
        "length": float(plan.length),
        "mode": plan.mode,
        "detail": plan.detail,
        "path": path_info(doc),  # built from the document: what the page loads is valid
    }


@dataclass(frozen=True)
class RenderSpec:
    """A validated render request: the walk, the video's size in pixels and the camera."""

    walk: WalkSpec
    size: tuple[int, int]
    camera: str

    @property
    def frames(self) -> int:
        """Frames the video will have (the walk's seconds at the editor's frame rate)."""
        return int(self.walk.duration * WALK_FPS) + 1


def render_spec(req: Any) -> RenderSpec:
    """Validate a render request body (InputError naming the field otherwise)."""
    spec = walk_spec(req, RENDER_FIELDS)
    width, height = (
        number_field(req.get(k, d), k, lo, hi)
        for k, d, (lo, hi) in (("width", 640, WIDTH_RANGE), ("height", 360, HEIGHT_RANGE))
    )
    if not (width.is_integer() and height.is_integer()):
        raise InputError("'width' and 'height' must be whole numbers of pixels", field="width")
    if width % 2 or height % 2:
        raise InputError(f"MP4 needs an even 'width' and 'height', got {width:g}x{height:g}")
    camera = _choice(req, "camera", "follow", CAMERAS)
    if spec.duration > MAX_RENDER_SECONDS:
        raise InputError(
            f"the walk takes {spec.duration:.0f} s: the editor renders at most "
            f"{MAX_RENDER_SECONDS:.0f} s (fewer laps or a faster walk)"
        )
    return RenderSpec(spec, (int(width), int(height)), camera)
