"""Edit stage: the browser editor behind ``quadwalk edit``.

It owns the web app and nothing about geometry or motion: a small HTTP API
(:mod:`quadwalk.edit.server`, FastAPI served by uvicorn) that validates JSON
requests at the edge and hands them to the library (path graphs and their paths, the walk, its glTF
and its metrics), and a static page (``static/``: a 2D top-view editor of the
path graph beside a three.js view of the walking dog, with three.js vendored
so that the page works offline).
"""

from quadwalk.edit.server import (
    DEFAULT_HOST,
    DEFAULT_PORT,
    EditorServer,
    create_app,
    make_server,
    serving,
)

__all__ = ["DEFAULT_HOST", "DEFAULT_PORT", "EditorServer", "create_app", "make_server", "serving"]
