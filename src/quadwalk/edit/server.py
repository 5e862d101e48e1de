"""The editor's HTTP API (Flask) and the static page.

Endpoints (JSON in and out; every user error is HTTP 400 with
``{"error": "<one-line message>"}``, the library's own message):

``GET  /``                  the editor page (``static/index.html``)
``GET  /api/examples``      ``{"examples": [{"name", "title"}], "initial": name or null}``
``GET  /api/initial``       the document the editor opens with (the FILE given, or fig2)
``GET  /api/example/NAME``  a bundled example graph document
``POST /api/path``          graph document -> ``{"length", "closed", "segments",
                            "candidate_tangents", "senses"}`` (segments as ``quadwalk path --json``)
``POST /api/walk``          ``{"graph", "speed", "gait", "size"}`` -> one lap as GLB
                            (``model/gltf-binary``); the motion metrics and a summary in the
                            ``X-Quadwalk-Check`` header (compact JSON)
``POST /api/check``         the same request -> the metrics and summary as JSON
``POST /api/save``          graph document -> the validated document as a JSON download
"""

from __future__ import annotations

import json
import logging
import math
import socket
from importlib import resources
from pathlib import Path as FilePath
from typing import Any

from flask import Flask, Response, jsonify, request, send_from_directory
from werkzeug.exceptions import HTTPException, RequestEntityTooLarge
from werkzeug.serving import BaseWSGIServer, WSGIRequestHandler
from werkzeug.serving import make_server as _werkzeug_server

from quadwalk.errors import InputError

DEFAULT_HOST = "127.0.0.1"
DEFAULT_PORT = 8765
#: Largest request body accepted, bytes (a graph of a few hundred circles fits easily).
MAX_BODY = 256 * 1024
#: Most circles in one graph.
MAX_CIRCLES = 200
#: Frame rate of the walk the editor plays.
WALK_FPS = 30.0
#: Longest walk the editor makes, seconds of animation (one lap).
MAX_WALK_SECONDS = 600.0
GAITS = ("walk", "trot", "pace")
EXAMPLES = ("fig2", "figure8", "open")

STATIC = FilePath(str(resources.files("quadwalk.edit") / "static"))
log = logging.getLogger("quadwalk.edit")


def _example_doc(name: str) -> dict[str, Any]:
    from quadwalk.cli import example_file

    if name not in EXAMPLES:
        raise LookupError(f"no example named {name!r} (examples: {', '.join(EXAMPLES)})")
    return json.loads(example_file(name).read_text())


def _body() -> Any:
    """The request's JSON body, or InputError naming what is wrong with it."""
    raw = request.get_data(cache=False)  # raises RequestEntityTooLarge past the limit
    if not raw:
        raise InputError("empty request body: expected a JSON object")
    try:
        return json.loads(raw.decode("utf-8"))
    except UnicodeDecodeError:
        raise InputError("request body is not UTF-8 text") from None
    except json.JSONDecodeError as e:
        raise InputError(f"invalid JSON: {e.msg} at line {e.lineno} column {e.colno}") from None


def _graph(doc: Any):  # -> PathGraph
    from quadwalk.path import path_graph_from_dict

    if isinstance(doc, dict) and isinstance(doc.get("circles"), list):
        if len(doc["circles"]) > MAX_CIRCLES:
            raise InputError(
                f"too many circles: {len(doc['circles'])} (the editor takes at most {MAX_CIRCLES})"
            )
    return path_graph_from_dict(doc)


def _number(req: dict[str, Any], key: str, default: float, lo: float, hi: float) -> float:
    v = req.get(key, default)
    if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
        raise InputError(f"{key!r} must be a number, got {json.dumps(v)}")
    if not lo <= v <= hi:
        raise InputError(f"{key!r} must be between {lo:g} and {hi:g}, got {v:g}")
    return float(v)


def _walk_request(req: Any):  # -> (graph, path, speed, gait, size)
    from quadwalk.path import build_path

    if not isinstance(req, dict):
        raise InputError('expected a JSON object {"graph": {...}, "speed", "gait", "size"}')
    unknown = sorted(set(req) - {"graph", "speed", "gait", "size"})
    if unknown:
        raise InputError(f"unknown field {unknown[0]!r} (known: gait, graph, size, speed)")
    if "graph" not in req:
        raise InputError("missing field 'graph' (the path graph document)")
    graph = _graph(req["graph"])
    path = build_path(graph)
    speed = _number(req, "speed", 1.0, 0.05, 10.0)
    size = _number(req, "size", 1.0, 0.2, 5.0)
    gait = req.get("gait", "walk")
    if gait not in GAITS:
        raise InputError(f"'gait' must be one of {', '.join(GAITS)}, got {json.dumps(gait)}")
    seconds = path.total_length / speed
    if seconds > MAX_WALK_SECONDS:
        raise InputError(
            f"the path is {path.total_length:.0f} m long: at {speed:g} m/s one lap takes "
            f"{seconds / 60:.0f} min; the editor walks at most {MAX_WALK_SECONDS / 60:.0f} min"
        )
    return graph, path, speed, gait, size


def _walk(req: Any) -> tuple[Any, dict[str, Any]]:
    """The Animation of a walk request and its check summary."""
    from quadwalk.animate import walk
    from quadwalk.metrics import check

    graph, path, speed, gait, size = _walk_request(req)
    anim = walk(graph, speed=speed, gait=gait, fps=WALK_FPS, laps=1.0, size=size)
    report = check(anim)
    summary = {
        "frames": int(anim.n_frames),
        "fps": float(anim.fps),
        "duration": float(anim.time[-1] - anim.time[0]),
        "length": float(path.total_length),
        "speed": speed,
        "gait": gait,
        "size": size,
        "report": report.to_dict(),
    }
    return anim, summary


def create_app(initial: dict[str, Any] | None = None, *, max_body: int = MAX_BODY) -> Flask:
    """The editor's Flask app; ``initial`` is the graph document it opens with."""
    app = Flask(__name__, static_folder=None)
    app.config["MAX_CONTENT_LENGTH"] = max_body
    app.json.sort_keys = False  # type: ignore[attr-defined]
    start = initial if initial is not None else _example_doc("fig2")

    @app.errorhandler(InputError)
    def _input_error(e: InputError) -> tuple[Response, int]:
        return jsonify(error=str(e)), 400

    @app.errorhandler(RequestEntityTooLarge)
    def _too_large(e: RequestEntityTooLarge) -> tuple[Response, int]:
        n = request.content_length
        got = f"{n} bytes; " if n else ""
        return jsonify(error=f"request body too large ({got}the limit is {max_body} bytes)"), 413

    @app.errorhandler(HTTPException)
    def _http_error(e: HTTPException) -> tuple[Response, int]:
        return jsonify(error=f"{e.code} {e.name}: {e.description}"), e.code or 500

    @app.errorhandler(Exception)
    def _bug(e: Exception) -> tuple[Response, int]:
        log.exception("unexpected error in %s", request.path)
        return jsonify(error=f"internal error: {type(e).__name__}: {e}".splitlines()[0]), 500

    @app.get("/")
    def index() -> Response:
        return send_from_directory(STATIC, "index.html", max_age=0)

    @app.get("/static/<path:name>")
    def static_file(name: str) -> Response:
        return send_from_directory(STATIC, name, max_age=0)

    @app.get("/api/examples")
    def examples() -> Response:
        items = [{"name": n, "title": _example_doc(n).get("name", n)} for n in EXAMPLES]
        return jsonify(examples=items, initial=None if initial is not None else "fig2")

    @app.get("/api/initial")
    def initial_doc() -> Response:
        return jsonify(start)

    @app.get("/api/example/<name>")
    def example(name: str) -> Response | tuple[Response, int]:
        try:
            return jsonify(_example_doc(name))
        except LookupError as e:
            return jsonify(error=str(e)), 404

    @app.post("/api/path")
    def path_info() -> Response:
        from quadwalk.cli import path_segments_json
        from quadwalk.path import build_path
        from quadwalk.path.graph import SENSE_NAMES
        from quadwalk.render.plots import candidate_tangents

        graph = _graph(_body())
        path = build_path(graph)
        return jsonify(
            length=float(path.total_length),
            closed=graph.closed,
            segments=path_segments_json(path),
            candidate_tangents=candidate_tangents(graph).tolist(),
            senses=[SENSE_NAMES[c.sense] for c in graph.circles],
        )

    @app.post("/api/walk")
    def walk_glb() -> Response:
        from quadwalk.export.gltf import gltf_document

        anim, summary = _walk(_body())
        glb = b"".join(gltf_document(anim).save_to_bytes())
        resp = Response(glb, mimetype="model/gltf-binary")
        resp.headers["X-Quadwalk-Check"] = json.dumps(summary, separators=(",", ":"))
        resp.headers["Cache-Control"] = "no-store"
        return resp

    @app.post("/api/check")
    def check_json() -> Response:
        _, summary = _walk(_body())
        return jsonify(summary)

    @app.post("/api/save")
    def save() -> Response:
        from quadwalk.path import path_graph_to_dict

        doc = _body()
        out = path_graph_to_dict(_graph(doc))
        if isinstance(doc.get("name"), str):
            out = {"name": doc["name"]} | out
        resp = Response(json.dumps(out, indent=2) + "\n", mimetype="application/json")
        resp.headers["Content-Disposition"] = 'attachment; filename="path-graph.json"'
        return resp

    return app


def load_initial(file: str | FilePath | None) -> dict[str, Any] | None:
    """The document in ``file`` (validated as a path graph), or None without a file."""
    if file is None:
        return None
    from quadwalk.path import load_path_graph

    load_path_graph(file)  # one-line InputError for a missing or invalid file
    return json.loads(FilePath(file).read_text())


class _Handler(WSGIRequestHandler):
    """Logs only failed requests (the page makes one or two per edit)."""

    def log_request(self, code: int | str = "-", size: int | str = "-") -> None:
        if str(code).isdigit() and int(code) >= 400:
            super().log_request(code, size)


def make_server(
    file: str | FilePath | None = None, host: str = DEFAULT_HOST, port: int = DEFAULT_PORT
) -> BaseWSGIServer:
    """A threaded HTTP server of the editor (``port`` 0: a free port); call ``serve_forever``."""
    app = create_app(load_initial(file))
    import quadwalk.animate
    import quadwalk.export.gltf
    import quadwalk.metrics
    import quadwalk.render.plots  # noqa: F401  (imported now: the first edit answers at once)

    try:
        if port:  # werkzeug exits the process on a busy port: find out first
            family, kind, _, _, address = socket.getaddrinfo(host, port, type=socket.SOCK_STREAM)[0]
            with socket.socket(family, kind) as probe:
                probe.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
                probe.bind(address)
        return _werkzeug_server(host, port, app, threaded=True, request_handler=_Handler)
    except socket.gaierror as e:
        raise InputError(f"cannot listen on {host}:{port}: {e.strerror or e}") from None
    except OSError as e:
        raise InputError(
            f"cannot listen on {host}:{port}: {e.strerror or e} (try --port)"
        ) from None


def server_url(server: BaseWSGIServer) -> str:
    host = server.host
    shown = f"[{host}]" if ":" in host else host
    return f"http://{shown}:{server.port}/"
