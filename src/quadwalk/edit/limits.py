"""Every bound the editor server keeps, in one place: bodies, walks, renders, routes.

Each is a module constant so that the docs, the OpenAPI schema and the checks
quote the same number; :class:`ServerLimits` carries the ones a test or an
embedding application may want to set per app.
"""

from __future__ import annotations

from dataclasses import dataclass

from quadwalk.gait.patterns import AUTO
from quadwalk.gait.patterns import GAITS as GAIT_PATTERNS
from quadwalk.render.camera import CAMERAS as RENDER_CAMERAS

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
#: Render jobs remembered (finished ones beyond this are forgotten and their files deleted).
MAX_JOBS = 8
#: Render jobs waiting behind the running one; past this a render request gets 429.
MAX_QUEUED_RENDERS = 2
#: Bytes of video the server's folder may hold (finished and in progress).
MAX_RENDER_DISK = 512 * 1024**2
#: Seconds a finished video is kept for its download; it is deleted once fetched.
RENDER_KEEP_SECONDS = 600.0
#: Wall-clock seconds one route request may plan before it is refused (422).
ROUTE_SECONDS = 5.0
#: Seconds a stopping server waits for requests still running before it drops them.
SHUTDOWN_GRACE_SECONDS = 1.0
#: Most obstacles of one route request.
MAX_OBSTACLES = 200
#: Most points of one route request.
MAX_ROUTE_POINTS = 50
#: Turning radii a route request may ask, metres (the planner takes up to its MAX_RADIUS).
MIN_RADIUS_RANGE = (1e-3, 100.0)
#: Margins (half-width plus clearance) a route request may ask, metres; and its default.
MARGIN_RANGE = (0.0, 10.0)
DEFAULT_MARGIN = 0.2
#: Gaits a walk request may name: the library's, and "auto".
GAITS = (AUTO, *GAIT_PATTERNS)
#: Speeds a walk request may ask, m/s (the gaits' own limits refuse more within it).
SPEED_RANGE = (0.05, 10.0)
#: Dog sizes the editor walks (within the library's SIZE_RANGE: the page's scale).
DOG_SIZES = (0.2, 5.0)
#: Laps of a closed graph a walk request may ask.
LAPS_RANGE = (0.05, 50.0)
#: Most knots of a speed profile.
MAX_SPEED_KNOTS = 50
#: Cameras a render request may name: the renderer's.
CAMERAS = RENDER_CAMERAS
#: Video sizes a render request may ask, pixels (even numbers: MP4).
WIDTH_RANGE = (64, 1920)
HEIGHT_RANGE = (64, 1080)
#: Largest rig upload accepted (POST /api/rig), bytes; 413 beyond.
MAX_RIG_BYTES = 32 * 1024**2
#: Uploaded rigs a server keeps (the oldest is deleted first).
MAX_RIGS = 4
#: Content types of a rig upload: a .glb's bytes. None is CORS-safelisted, so a foreign
#: page cannot send one without the preflight this server never grants.
RIG_CONTENT_TYPES = ("model/gltf-binary", "application/octet-stream")
EXAMPLES = ("fig2", "figure8", "open")
WALK_FIELDS = ("graph", "speed", "gait", "size", "laps")  # speed: m/s or [[s, V], ...]
RENDER_FIELDS = (*WALK_FIELDS, "width", "height", "camera")
ROUTE_FIELDS = (
    "points", "min_radius", "corners", "start_heading", "goal_heading", "obstacles", "margin",
)  # fmt: skip


@dataclass(frozen=True)
class ServerLimits:
    """The per-app bounds (defaults: the module constants above)."""

    max_body: int = MAX_BODY
    max_queued_renders: int = MAX_QUEUED_RENDERS
    max_render_disk: int = MAX_RENDER_DISK
    render_keep_seconds: float = RENDER_KEEP_SECONDS
    route_seconds: float = ROUTE_SECONDS
    max_jobs: int = MAX_JOBS
    max_rig_bytes: int = MAX_RIG_BYTES
    max_rigs: int = MAX_RIGS
