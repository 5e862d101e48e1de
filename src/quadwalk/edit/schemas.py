"""The editor API's documented bodies (pydantic models used by OpenAPI only).

The library validates every body itself (:mod:`quadwalk.edit.requests`), so
files, command line and HTTP share one validator and one set of messages;
these models describe the bodies for ``/docs`` and ``/openapi.json``.
"""

from __future__ import annotations

from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field

from quadwalk.edit.limits import (
    CAMERAS,
    DEFAULT_MARGIN,
    DOG_SIZES,
    GAITS,
    HEIGHT_RANGE,
    LAPS_RANGE,
    MARGIN_RANGE,
    MAX_CIRCLES,
    MAX_ROUTE_POINTS,
    MAX_SPEED_KNOTS,
    MIN_RADIUS_RANGE,
    SPEED_RANGE,
    WIDTH_RANGE,
)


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
    speed: float | list[tuple[float, float]] = Field(
        1.0,
        description=f"m/s ({SPEED_RANGE[0]:g}..{SPEED_RANGE[1]:g}), or a profile [[s, V], ...]: "
        f"arc length metres (increasing) and m/s, linear between 2 to {MAX_SPEED_KNOTS} knots",
    )
    gait: Literal[GAITS] = Field(  # type: ignore[valid-type]
        "auto", description="auto: chosen along the walk by speed (Froude number)"
    )
    size: float = Field(
        1.0, ge=DOG_SIZES[0], le=DOG_SIZES[1], description="1 = Labrador, withers 0.57 m"
    )
    laps: float = Field(
        1.0, ge=LAPS_RANGE[0], le=LAPS_RANGE[1], description="closed graphs only; else ignored"
    )


class RigWalkRequest(WalkRequest):
    """A walk request for ``POST /api/walk``, which may walk an uploaded rig."""

    rig: str | None = Field(
        None,
        description="the id POST /api/rig answered: that rig walks instead of the dog "
        "(at its own size: size must stay 1)",
    )


class RigInfo(BaseModel):
    """An uploaded rig (``POST /api/rig``): what was found in it and its own limits."""

    rig: str = Field(description="its id, for the walk request's 'rig'")
    name: str = Field(description="the upload's name (?name=), as messages call it")
    bones: int = Field(description="the skin's joints")
    chains: dict[str, list[str]] = Field(
        description="bone names of spine, neck, tail and legs LF RF LH RH (top to foot)"
    )
    hip_height: float = Field(description="metres, the plan's size")
    root: str = Field(description="the root bone")
    frame: list[list[float]] = Field(
        description="3x3: the file's world axes -> quadwalk's (x forward, y left, z up); "
        "the walk comes back in the file's frame, the path's point p at frame^T p"
    )
    limits: dict[str, Any] = Field(
        description="max_speed: fastest steady speed per gait on a line, m/s; "
        "min_turning_radius: {gait, speed m/s, radius m}, its tightest steady turn"
    )


class RenderRequest(WalkRequest):
    """A walk request and the video wanted."""

    width: int = Field(
        640, ge=WIDTH_RANGE[0], le=WIDTH_RANGE[1], multiple_of=2, description="pixels"
    )
    height: int = Field(
        360, ge=HEIGHT_RANGE[0], le=HEIGHT_RANGE[1], multiple_of=2, description="pixels"
    )
    camera: Literal[CAMERAS] = "follow"  # type: ignore[valid-type]


class RouteRequest(BaseModel):
    """Points to route through, start to goal (the paper's open problem: path generation)."""

    model_config = ConfigDict(extra="forbid")
    points: list[tuple[float, float]] = Field(
        min_length=2, max_length=MAX_ROUTE_POINTS, description="start, waypoints..., goal; metres"
    )
    min_radius: float = Field(
        1.0, ge=MIN_RADIUS_RANGE[0], le=MIN_RADIUS_RANGE[1],
        description="smallest turning radius, metres",
    )  # fmt: skip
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
        DEFAULT_MARGIN,
        ge=MARGIN_RANGE[0],
        le=MARGIN_RANGE[1],
        description="dog half-width plus clearance kept from obstacles, metres",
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
    speed: float = Field(description="mean speed, m/s")
    speed_profile: list[list[float]] | None = Field(None, description="the knots asked for")
    gait: str
    gaits: list[list[Any]] = Field(description="[[t_start s, gait], ...]: the gait in time")
    size: float
    laps: float
    report: dict[str, Any] = Field(description="`quadwalk check --json`")


class RenderJobInfo(BaseModel):
    id: str
    state: Literal["queued", "running", "done", "failed", "expired"] = Field(
        description="'expired': the video was downloaded or kept past its time, and deleted"
    )
    done: int = Field(description="frames rendered")
    total: int = Field(description="frames to render")
    error: str | None = None
    url: str | None = Field(None, description="the MP4, once done")
    status_url: str
    frames: int
