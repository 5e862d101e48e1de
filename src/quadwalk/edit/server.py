"""The editor's HTTP app (FastAPI) and the server that runs it (uvicorn).

Endpoints (JSON in and out unless stated; OpenAPI at ``/openapi.json``, its
docs at ``/docs`` with Swagger UI vendored in ``static/swagger``):

``GET  /``                      the editor page (``static/index.html``)
``GET  /static/...``            the page's files (nothing outside ``static/``)
``GET  /api/examples``          the bundled example graphs
``GET  /api/initial``           the document the editor opens with (FILE, or fig2)
``GET  /api/example/{name}``    one bundled example graph document
``POST /api/path``              graph document -> segments, candidate tangents, senses
``POST /api/walk``              walk request -> the walk as GLB (``model/gltf-binary``);
                                its metrics in the ``X-Quadwalk-Check`` header; with
                                ``"rig": id``, the uploaded rig walking instead
``POST /api/rig``               a .glb's bytes -> the rig's id, bones, chains and limits
                                (:mod:`quadwalk.edit.rigs`)
``POST /api/check``             walk request -> the metrics as JSON
``POST /api/bvh``               walk request -> the walk as BVH (attachment)
``POST /api/render``            render request -> 202 and a job (429 when the queue is full)
``GET  /api/render/{id}``       the job's state and progress
``GET  /api/render/{id}/video`` the finished MP4 (attachment, deleted once fetched: 410 after)
``POST /api/route``             points (and obstacles) -> a generated path graph through them
``POST /api/save``              graph document -> the validated document (attachment)

Each concern is one router (:func:`pages_router`, :func:`examples_router`,
:func:`path_router`, :func:`walk_router`, :func:`render_router`,
:func:`route_router`, :func:`rig_router`) reading what it shares from ``app.state``;
:func:`create_app` puts them together. Who may call them is decided before
routing (:mod:`quadwalk.edit.guard`: Host, Origin, content type, token); what
a body may ask is bounded
(:mod:`quadwalk.edit.limits`). Every refusal is a 4xx with ``{"error", "field",
"circles", "tangents", "segments", "obstacles"}`` (:mod:`quadwalk.edit.errors`);
a bug is a JSON 500 that leaves the connection usable. Stopping the server
(Ctrl-C, SIGTERM) cancels running routes and renders, waits at most
:data:`~quadwalk.edit.limits.SHUTDOWN_GRACE_SECONDS` for requests in flight
and removes the server's temporary folder.
"""

from __future__ import annotations

import contextlib
import functools
import io
import json
import logging
import os
import shutil
import signal
import socket
import sys
import tempfile
import threading
import time
import weakref
from collections import OrderedDict
from collections.abc import AsyncIterator, Callable, Iterable, Iterator
from importlib import resources
from pathlib import Path as FilePath
from typing import Any

import uvicorn
from fastapi import APIRouter, FastAPI, Request
from fastapi.exceptions import RequestValidationError
from fastapi.openapi.docs import get_swagger_ui_html
from fastapi.openapi.utils import get_openapi
from fastapi.responses import FileResponse, HTMLResponse, JSONResponse, Response
from fastapi.staticfiles import StaticFiles
from pydantic import BaseModel
from starlette.background import BackgroundTask
from starlette.concurrency import run_in_threadpool
from starlette.exceptions import HTTPException as StarletteHTTPException

from quadwalk.edit.errors import BodyTooLargeError, BusyError, GoneError, error_body
from quadwalk.edit.guard import AccessPolicy, GuardMiddleware
from quadwalk.edit.jobs import RenderJobs
from quadwalk.edit.limits import (
    DEFAULT_HOST,
    DEFAULT_PORT,
    EXAMPLES,
    MAX_BODY,
    MAX_RIG_BYTES,
    SHUTDOWN_GRACE_SECONDS,
    WALK_FPS,
    ServerLimits,
)
from quadwalk.edit.limits import RIG_CONTENT_TYPES as RIG_TYPES
from quadwalk.edit.requests import (
    WalkSpec,
    _graph,
    make_walk,
    path_info,
    read_json,
    render_spec,
    route_doc,
    summary,
    walk_spec,
)
from quadwalk.edit.rigs import RigStore, read_bytes, rig_glb, rig_walk_spec, upload_name
from quadwalk.edit.schemas import (
    ApiError,
    CheckSummary,
    GraphDoc,
    PathInfo,
    RenderJobInfo,
    RenderRequest,
    RigInfo,
    RigWalkRequest,
    RouteInfo,
    RouteRequest,
    WalkRequest,
)
from quadwalk.errors import CancelledError, InputError, WorkLimitError

STATIC = FilePath(str(resources.files("quadwalk.edit") / "static"))
log = logging.getLogger("quadwalk.edit")


def _example_doc(name: str) -> dict[str, Any]:
    from quadwalk.path.io import example_file

    if name not in EXAMPLES:
        raise LookupError(f"no example named {name!r} (examples: {', '.join(EXAMPLES)})")
    return json.loads(example_file(name).read_text())


def _plain(status: int, message: str, headers: dict[str, str] | None = None) -> JSONResponse:
    return JSONResponse(error_body(message), status_code=status, headers=headers)


def _refusal(status: int, e: InputError) -> JSONResponse:
    """An InputError's answer: its message and, as data, the field and objects it names."""
    return JSONResponse(error_body(e), status_code=status)


ERRORS: dict[int | str, dict[str, Any]] = {
    400: {"model": ApiError, "description": "invalid body: the message names the field"},
    403: {"model": ApiError, "description": "foreign Host, cross-origin request or no token"},
    413: {"model": ApiError, "description": "body over the size limit"},
    415: {"model": ApiError, "description": "the body is not Content-Type: application/json"},
}
NOT_FOUND: dict[int | str, dict[str, Any]] = {
    404: {"model": ApiError, "description": "no such example, render job or rig"}
}
WORK_LIMIT: dict[int | str, dict[str, Any]] = {
    422: {"model": ApiError, "description": "the request asks more work than the server allows"}
}
BUSY: dict[int | str, dict[str, Any]] = {
    429: {"model": ApiError, "description": "the render queue is full (see Retry-After)"}
}


def _body_doc(model: type[BaseModel]) -> dict[str, Any]:
    ref = {"$ref": f"#/components/schemas/{model.__name__}"}
    return {"requestBody": {"required": True, "content": {"application/json": {"schema": ref}}}}


class _ErrorsMiddleware:
    """Turn an exception no handler took into a JSON 500, and log every 4xx/5xx.

    Starlette's own last-resort handler answers and then re-raises, and uvicorn
    closes a connection whose request raised: the page's next request on that
    keep-alive connection would be reset. Here nothing is re-raised.
    """

    def __init__(self, app: Any) -> None:
        self.app = app

    async def __call__(self, scope: Any, receive: Any, send: Any) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        started = False

        async def send_logged(message: Any) -> None:
            nonlocal started
            if message["type"] == "http.response.start":
                started = True
                if message["status"] >= 400:
                    log.warning("%s %s -> %d", scope["method"], scope["path"], message["status"])
            await send(message)

        try:
            await self.app(scope, receive, send_logged)
        except Exception as e:
            log.exception("unexpected error in %s", scope.get("path"))
            if started:  # half an answer cannot be mended; the server closes this one
                raise
            response = _plain(500, f"internal error: {type(e).__name__}: {e}".splitlines()[0])
            await response(scope, receive, send)


def shutdown_app(app: FastAPI) -> None:
    """Stop what the app runs (routes, renders) and remove its folder; safe to call twice."""
    app.state.stopping.set()
    app.state.jobs.close()
    shutil.rmtree(app.state.folder_path, ignore_errors=True)


class _MeshCache:
    """The dog's skin per size (60 ms to build), the last few kept; shared by request threads."""

    def __init__(self, keep: int = 8) -> None:
        self.keep = keep
        self.meshes: OrderedDict[float, Any] = OrderedDict()  # dog size -> DogMesh
        self.lock = threading.Lock()

    def get(self, skeleton: Any, size: float) -> Any:
        from quadwalk.export.mesh import dog_mesh

        with self.lock:
            mesh = self.meshes.get(size)
            if mesh is None:
                mesh = self.meshes[size] = dog_mesh(skeleton)
                while len(self.meshes) > self.keep:
                    self.meshes.popitem(last=False)
            return mesh


def create_app(
    initial: dict[str, Any] | None = None,
    *,
    max_body: int | None = None,
    limits: ServerLimits | None = None,
    policy: AccessPolicy | None = None,
) -> FastAPI:
    """The editor's app; ``initial`` is the graph document it opens with (default fig2).

    ``policy`` says who may call it (default: the loopback host names, no
    token); ``limits`` bound what a request may ask (default
    :class:`~quadwalk.edit.limits.ServerLimits`).
    """
    limits = limits or ServerLimits()
    if max_body is not None:
        limits = ServerLimits(**{**limits.__dict__, "max_body": max_body})
    policy = policy or AccessPolicy()
    app = FastAPI(
        title="quadwalk editor API",
        version="1",
        summary="Validate path graphs, walk the dog along them, export and render the walk.",
        lifespan=_lifespan,
        docs_url=None,  # served below from the vendored Swagger UI: the docs work offline
        redoc_url=None,
    )
    _set_state(app, initial, limits, policy)
    app.add_middleware(_ErrorsMiddleware)
    app.add_middleware(
        GuardMiddleware, policy=policy, json_paths=lambda path: path.startswith("/api/")
    )
    app.openapi = functools.partial(_openapi, app)  # type: ignore[method-assign]
    _add_error_handlers(app)
    app.mount("/static", StaticFiles(directory=STATIC), name="static")
    for router in (
        pages_router(), examples_router(), path_router(), walk_router(), render_router(),
        route_router(), rig_router(),
    ):  # fmt: skip
        app.include_router(router)
    return app


@contextlib.asynccontextmanager
async def _lifespan(app: FastAPI) -> AsyncIterator[None]:
    yield
    shutdown_app(app)


def _set_state(
    app: FastAPI, initial: dict[str, Any] | None, limits: ServerLimits, policy: AccessPolicy
) -> None:
    """What the app's endpoints share: its folder, render jobs, stop signal and bounds."""
    folder = FilePath(tempfile.mkdtemp(prefix="quadwalk-edit-"))
    app.state.folder_path = folder
    # An app that is never served (a test client without its lifespan) still cleans up.
    weakref.finalize(app, shutil.rmtree, folder, True)
    app.state.jobs = RenderJobs(
        folder, max_queued=limits.max_queued_renders, max_disk=limits.max_render_disk,
        keep_seconds=limits.render_keep_seconds, max_jobs=limits.max_jobs,
    )  # fmt: skip
    app.state.stopping = threading.Event()  # set when the server stops: running routes give up
    app.state.policy = policy
    app.state.limits = limits
    app.state.initial = initial
    app.state.start = initial if initial is not None else _example_doc("fig2")
    app.state.meshes = _MeshCache()
    app.state.rigs = RigStore(folder / "rigs", limits.max_rigs)


def _openapi(app: FastAPI) -> dict[str, Any]:
    """The schema, with the request bodies the endpoints read themselves."""
    if app.openapi_schema is None:
        schema = get_openapi(
            title=app.title, version=app.version, summary=app.summary, routes=app.routes
        )
        comps = schema.setdefault("components", {}).setdefault("schemas", {})
        for model in (GraphDoc, WalkRequest, RigWalkRequest, RenderRequest, RouteRequest):
            s = model.model_json_schema(ref_template="#/components/schemas/{model}")
            comps.update(s.pop("$defs", {}))
            comps[model.__name__] = s
        app.openapi_schema = schema
    return app.openapi_schema


def _add_error_handlers(app: FastAPI) -> None:
    """Every refusal as a JSON error body (:func:`~quadwalk.edit.errors.error_body`)."""

    @app.exception_handler(InputError)
    async def _input_error(request: Request, e: InputError) -> JSONResponse:
        return _refusal(400, e)

    @app.exception_handler(WorkLimitError)
    async def _work_limit(request: Request, e: WorkLimitError) -> JSONResponse:
        return _refusal(422, e)

    @app.exception_handler(CancelledError)
    async def _cancelled(request: Request, e: CancelledError) -> JSONResponse:
        return _plain(503, f"cancelled: {e}", {"Connection": "close"})

    @app.exception_handler(BusyError)
    async def _busy(request: Request, e: BusyError) -> JSONResponse:
        return _plain(429, str(e), {"Retry-After": str(e.retry_after)})

    @app.exception_handler(BodyTooLargeError)
    async def _too_large(request: Request, e: BodyTooLargeError) -> JSONResponse:
        return _plain(413, str(e))

    @app.exception_handler(GoneError)
    async def _gone(request: Request, e: GoneError) -> JSONResponse:
        return _plain(410, str(e.args[0]) if e.args else "gone")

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


async def _body(request: Request) -> Any:
    """The request's JSON body within the app's size limit."""
    return await read_json(request, request.app.state.limits.max_body)


def pages_router() -> APIRouter:
    """The editor page and the API docs (Swagger UI, vendored)."""
    router = APIRouter(include_in_schema=False)

    @router.get("/docs")
    async def docs(request: Request) -> HTMLResponse:
        return get_swagger_ui_html(
            openapi_url="/openapi.json",
            title=f"{request.app.title} — docs",
            swagger_js_url="/static/swagger/swagger-ui-bundle.js",
            swagger_css_url="/static/swagger/swagger-ui.css",
            swagger_favicon_url="data:,",
            swagger_ui_parameters={"validatorUrl": None},
        )

    @router.get("/")
    async def index() -> FileResponse:
        return FileResponse(STATIC / "index.html", headers={"Cache-Control": "no-cache"})

    return router


def examples_router() -> APIRouter:
    """The bundled example graphs and the document the editor opens with."""
    router = APIRouter()

    @router.get("/api/examples", summary="The bundled example graphs")
    async def examples(request: Request) -> dict[str, Any]:
        items = [{"name": n, "title": _example_doc(n).get("name", n)} for n in EXAMPLES]
        opened = None if request.app.state.initial is not None else "fig2"
        return {"examples": items, "initial": opened}

    @router.get("/api/initial", summary="The graph document the editor opens with")
    async def initial_doc(request: Request) -> dict[str, Any]:
        return request.app.state.start

    @router.get("/api/example/{name}", summary="A bundled example graph", responses=NOT_FOUND)
    async def example(name: str) -> dict[str, Any]:
        return _example_doc(name)

    return router


def path_router() -> APIRouter:
    """Path graphs: validate one (its segments), save one."""
    router = APIRouter()

    @router.post(
        "/api/path",
        summary="Validate a path graph: its segments, or what is wrong",
        response_model=PathInfo,
        responses=ERRORS,
        openapi_extra=_body_doc(GraphDoc),
    )
    async def path_endpoint(request: Request) -> Any:
        return await run_in_threadpool(path_info, await _body(request))

    @router.post(
        "/api/save",
        summary="The validated graph document, as a download",
        responses={200: {"content": {"application/json": {}}}, **ERRORS},
        openapi_extra=_body_doc(GraphDoc),
    )
    async def save(request: Request) -> Response:
        from quadwalk.path import path_graph_to_dict

        doc = await _body(request)
        out = path_graph_to_dict(_graph(doc))
        if isinstance(doc.get("name"), str):
            out = {"name": doc["name"]} | out
        return Response(
            json.dumps(out, indent=2) + "\n",
            media_type="application/json",
            headers={"Content-Disposition": 'attachment; filename="path-graph.json"'},
        )

    return router


def _glb_of(spec: WalkSpec, meshes: _MeshCache) -> tuple[bytes, dict[str, Any]]:
    from quadwalk.export.gltf import gltf_document

    anim = make_walk(spec)
    mesh = meshes.get(anim.skeleton, spec.size)
    glb = b"".join(gltf_document(anim, mesh).save_to_bytes())
    return glb, summary(spec, anim)


def _bvh_of(spec: WalkSpec) -> bytes:
    from quadwalk.export.bvh import write_bvh

    buf = io.StringIO()
    write_bvh(make_walk(spec), buf)
    return buf.getvalue().encode()


def walk_router() -> APIRouter:
    """Walks: the animation as GLB or BVH, and its metrics."""
    router = APIRouter()

    @router.post(
        "/api/walk",
        summary="Walk the dog (or an uploaded rig): the animation as a skinned GLB",
        response_class=Response,
        responses={200: {"content": {"model/gltf-binary": {}}}, **ERRORS, **NOT_FOUND},
        openapi_extra=_body_doc(RigWalkRequest),
    )
    async def walk_endpoint(request: Request) -> Response:
        body = await _body(request)
        state = request.app.state
        if isinstance(body, dict) and "rig" in body:
            rig_id, spec = rig_walk_spec(body)
            stored = state.rigs.get(rig_id)
            glb, info = await run_in_threadpool(rig_glb, stored, spec, state.rigs.folder)
        else:
            spec = walk_spec(body)
            glb, info = await run_in_threadpool(_glb_of, spec, state.meshes)
        return Response(
            glb,
            media_type="model/gltf-binary",
            headers={
                "X-Quadwalk-Check": json.dumps(info, separators=(",", ":")),
                "Cache-Control": "no-store",
                "Content-Disposition": 'inline; filename="walk.glb"',
            },
        )

    @router.post(
        "/api/check",
        summary="Walk the dog: its motion metrics",
        response_model=CheckSummary,
        responses=ERRORS,
        openapi_extra=_body_doc(WalkRequest),
    )
    async def check_endpoint(request: Request) -> Any:
        spec = walk_spec(await _body(request))
        return await run_in_threadpool(lambda: summary(spec, make_walk(spec)))

    @router.post(
        "/api/bvh",
        summary="Walk the dog: the skeleton motion as BVH",
        response_class=Response,
        responses={200: {"content": {"text/plain": {}}}, **ERRORS},
        openapi_extra=_body_doc(WalkRequest),
    )
    async def bvh_endpoint(request: Request) -> Response:
        spec = walk_spec(await _body(request))
        data = await run_in_threadpool(_bvh_of, spec)
        return Response(
            data,
            media_type="text/plain; charset=utf-8",
            headers={"Content-Disposition": 'attachment; filename="walk.bvh"'},
        )

    return router


def render_router() -> APIRouter:
    """Render jobs: submit one, follow it, fetch its video once."""
    router = APIRouter()

    @router.post(
        "/api/render",
        summary="Render the walk to MP4 in the background",
        status_code=202,
        response_model=RenderJobInfo,
        responses={**ERRORS, **BUSY},
        openapi_extra=_body_doc(RenderRequest),
    )
    async def render_endpoint(request: Request) -> Any:
        spec = render_spec(await _body(request))
        return request.app.state.jobs.submit(spec).info()

    @router.get(
        "/api/render/{job_id}",
        summary="A render job's state and progress",
        response_model=RenderJobInfo,
        responses=NOT_FOUND,
    )
    async def render_status(request: Request, job_id: str) -> Any:
        return request.app.state.jobs.get(job_id).info()

    @router.get(
        "/api/render/{job_id}/video",
        summary="The rendered MP4 (deleted from the server once fetched)",
        response_class=FileResponse,
        responses={
            200: {"content": {"video/mp4": {}}},
            409: {"model": ApiError, "description": "the render is not done (or failed)"},
            410: {"model": ApiError, "description": "the video was fetched or expired"},
            **NOT_FOUND,
        },
    )
    async def render_video_file(request: Request, job_id: str) -> Response:
        jobs: RenderJobs = request.app.state.jobs
        file = jobs.video(job_id)
        job = jobs.get(job_id)
        if job.state != "done":
            msg = job.error if job.state == "failed" else f"the render is {job.state}"
            return _plain(409, f"render {job_id}: {msg}")
        # Opened now, deleted once sent: the name goes, the open file streams to the end.
        return FileResponse(
            file, media_type="video/mp4", filename="walk.mp4",
            background=BackgroundTask(jobs.fetched, job_id),
        )  # fmt: skip

    return router


def route_router() -> APIRouter:
    """Routes: a path graph generated through points, around obstacles."""
    router = APIRouter()

    @router.post(
        "/api/route",
        summary="Generate a path graph through points (start, waypoints, goal)",
        response_model=RouteInfo,
        responses={**ERRORS, **WORK_LIMIT},
        openapi_extra=_body_doc(RouteRequest),
    )
    async def route_endpoint(request: Request) -> Any:
        req = await _body(request)
        state = request.app.state
        deadline = time.monotonic() + state.limits.route_seconds
        return await run_in_threadpool(
            lambda: route_doc(req, cancel=state.stopping, deadline=deadline)
        )

    return router


def rig_router() -> APIRouter:
    """Rigs: upload a skinned glTF quadruped for ``/api/walk`` to walk."""
    router = APIRouter()
    body = {"content": {t: {"schema": {"type": "string", "format": "binary"}} for t in RIG_TYPES}}
    upload_errors = {
        **ERRORS,
        400: {"model": ApiError, "description": "not a glTF rig, or no four legs found in it"},
        413: {"model": ApiError, "description": f"the file is over the limit ({MAX_RIG_BYTES} B)"},
        415: {"model": ApiError, "description": f"the body is not {' or '.join(RIG_TYPES)}"},
    }

    @router.post(
        "/api/rig",
        summary='Upload a skinned glTF (.glb) quadruped; /api/walk walks it with "rig": id',
        response_model=RigInfo,
        responses=upload_errors,
        openapi_extra={"requestBody": {"required": True, **body}},
    )
    async def rig_endpoint(request: Request, name: str | None = None) -> Any:
        state = request.app.state
        data = await read_bytes(request, state.limits.max_rig_bytes)
        stored = await run_in_threadpool(state.rigs.add, data, upload_name(name))
        return stored.info

    return router


def load_initial(file: str | FilePath | None) -> dict[str, Any] | None:
    """The document in ``file`` (validated as a path graph), or None without a file."""
    if file is None:
        return None
    from quadwalk.path import load_path_graph

    load_path_graph(file)  # one-line InputError for a missing or invalid file
    return json.loads(FilePath(file).read_text())


class _SignalServer(uvicorn.Server):
    """A uvicorn server whose signals stop the editor cleanly (see :class:`EditorServer`).

    uvicorn's own handlers re-raise the signal after shutdown, and a second
    Ctrl-C skips the lifespan: SIGTERM then killed the process before its
    folder was removed. These stop the same way whatever the signal, calling
    ``on_stop`` at once so that running work gives up.
    """

    def __init__(self, app: FastAPI, on_stop: Callable[[], None]) -> None:
        config = uvicorn.Config(
            app, log_level="warning", access_log=False, lifespan="on",
            timeout_graceful_shutdown=SHUTDOWN_GRACE_SECONDS,
        )  # fmt: skip
        super().__init__(config)
        self.on_stop = on_stop
        self.received: int | None = None

    @contextlib.contextmanager
    def capture_signals(self) -> Iterator[None]:
        if threading.current_thread() is not threading.main_thread():
            yield
            return
        sigs = (signal.SIGINT, signal.SIGTERM)
        previous = {s: signal.signal(s, self.on_signal) for s in sigs}
        try:
            yield
        finally:
            for s, handler in previous.items():
                signal.signal(s, handler)

    def on_signal(self, sig: int, frame: Any) -> None:
        self.received = sig
        if self.should_exit:  # asked twice: don't wait for anything
            self.force_exit = True
        self.should_exit = True
        self.on_stop()


class EditorServer:
    """The editor served by uvicorn on a socket bound before serving.

    ``serve_forever()`` blocks until Ctrl-C or SIGTERM; as a context manager it
    serves on a background thread until the block ends. Either way, stopping
    cancels running routes and renders and removes the server's folder.
    """

    def __init__(self, app: FastAPI, sock: socket.socket, token: str | None = None) -> None:
        self.app = app
        self.socket = sock
        self.token = token
        self._server = _SignalServer(app, self._stopping)
        self._thread: threading.Thread | None = None

    def _stopping(self) -> None:
        # At once, from the signal: a route or render in a worker thread gives up now
        # instead of holding the shutdown for its whole run.
        self.app.state.stopping.set()
        self.app.state.jobs.closing.set()

    @property
    def host(self) -> str:
        return self.socket.getsockname()[0]

    @property
    def port(self) -> int:
        return int(self.socket.getsockname()[1])

    @property
    def url(self) -> str:
        """Where a browser on this machine finds the editor (with its token, if any)."""
        host = self.host
        if self.everywhere:  # loopback is among every interface
            host = "127.0.0.1" if host == "0.0.0.0" else "::1"
        shown = f"[{host}]" if ":" in host else host
        query = f"?token={self.token}" if self.token else ""
        return f"http://{shown}:{self.port}/{query}"

    @property
    def base_url(self) -> str:
        """:attr:`url` without the token."""
        return self.url.split("?", 1)[0]

    @property
    def everywhere(self) -> bool:
        """Whether the server listens on every interface (``--host 0.0.0.0`` or ``::``)."""
        return self.host in ("0.0.0.0", "::")

    @property
    def received_signal(self) -> int | None:
        """The signal that stopped :meth:`serve_forever`, if one did."""
        return self._server.received

    def serve_forever(self) -> None:
        try:
            self._server.run(sockets=[self.socket])
        finally:
            self.socket.close()
            shutdown_app(self.app)

    def stop(self) -> None:
        self._stopping()
        self._server.should_exit = True

    def wait_for_workers(self, timeout: float) -> bool:
        """Wait up to ``timeout`` s for request threads still running; True if none is."""
        deadline = time.monotonic() + timeout
        for t in threading.enumerate():
            if t is threading.current_thread() or t.daemon:
                continue
            t.join(max(0.0, deadline - time.monotonic()))
        return not any(
            t.is_alive() and not t.daemon and t is not threading.current_thread()
            for t in threading.enumerate()
        )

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
    file: str | FilePath | None = None,
    host: str = DEFAULT_HOST,
    port: int = DEFAULT_PORT,
    *,
    allow_hosts: Iterable[str] = (),
    token: str | None = None,
    limits: ServerLimits | None = None,
) -> EditorServer:
    """The editor on ``host:port`` (``port`` 0: a free one), bound but not yet serving.

    ``allow_hosts`` are further ``Host`` names to answer (``"*"``: any);
    ``token``, when given, is required of every request (see
    :mod:`quadwalk.edit.guard`) and is part of :attr:`EditorServer.url`.
    """
    policy = AccessPolicy.for_listen(host, allow_hosts, token)
    app = create_app(load_initial(file), policy=policy, limits=limits)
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
    except (socket.gaierror, OSError) as e:
        shutdown_app(app)
        hint = "" if isinstance(e, socket.gaierror) else " (try --port)"
        raise InputError(f"cannot listen on {host}:{port}: {e.strerror or e}{hint}") from None
    return EditorServer(app, sock, token)


@contextlib.contextmanager
def serving(
    file: str | FilePath | None = None, host: str = DEFAULT_HOST, *, token: str | None = None
) -> Iterator[str]:
    """Serve the editor on a free port of ``host`` for the block; yields its URL."""
    with make_server(file, host, 0, token=token) as server:
        yield server.url


def run_until_stopped(server: EditorServer, grace: float = SHUTDOWN_GRACE_SECONDS) -> int:
    """Serve until Ctrl-C or SIGTERM, then end the process's work within ``grace`` s.

    Request threads are not daemons (the interpreter would wait for them at
    exit); one still running after the grace period ends the process at once,
    its folder already removed. Returns the exit status: 0.
    """
    server.serve_forever()
    if not server.wait_for_workers(grace):
        log.warning("a request was still running at shutdown: stopping anyway")
        for stream in (sys.stdout, sys.stderr):
            with contextlib.suppress(Exception):
                stream.flush()
        os._exit(0)
    return 0


__all__ = [
    "DEFAULT_HOST",
    "DEFAULT_PORT",
    "MAX_BODY",
    "STATIC",
    "WALK_FPS",
    "EditorServer",
    "WalkSpec",
    "create_app",
    "error_body",
    "make_server",
    "run_until_stopped",
    "serving",
    "shutdown_app",
    "walk_spec",
]
