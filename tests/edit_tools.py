"""Shared by the editor's API tests: the documents they post and the test client."""

from __future__ import annotations

import json

from fastapi.testclient import TestClient

from quadwalk.cli import example_file
from quadwalk.edit.server import create_app

#: The test client's base URL: the editor answers only loopback host names.
LOCAL = "http://127.0.0.1"


def fig2() -> dict:
    return json.loads(example_file("fig2").read_text())


def short_open() -> dict:
    """Two circles 3 m apart: a few seconds of walking."""
    circles = [{"center": [0, 0], "radius": 1}, {"center": [3, 0], "radius": 1}]
    return {"circles": circles, "tangents": ["external"]}


def local_client(**kwargs: object) -> TestClient:
    """A test client of a fresh app whose server errors come back as responses (never
    raised), so that a 500 fails an assertion."""
    return TestClient(create_app(**kwargs), base_url=LOCAL, raise_server_exceptions=False)
