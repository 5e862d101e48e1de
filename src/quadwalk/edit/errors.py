"""The editor API's error bodies: what a message names, and the errors of HTTP alone.

Every refusal, whatever raised it, answers ``{"error", "field", "circles",
"tangents", "segments", "obstacles"}`` so that the page can mark in red what a
message names. They come from the error's data (:class:`quadwalk.errors.InputError`
carries its field and the objects it names), never from its text.
"""

from __future__ import annotations

from typing import Any

from quadwalk.errors import InputError


class BodyTooLargeError(Exception):
    """A request body over the server's limit (413)."""

    def __init__(self, size: int | None, limit: int) -> None:
        got = f"{size} bytes; " if size else ""
        super().__init__(f"request body too large ({got}the limit is {limit} bytes)")


class BusyError(Exception):
    """The server has no room for this job now (429); ``retry_after`` in seconds."""

    def __init__(self, message: str, retry_after: float) -> None:
        super().__init__(message)
        self.retry_after = max(1, min(3600, round(retry_after)))


class GoneError(LookupError):
    """A thing that existed and was deleted on purpose (410), e.g. a fetched video."""


def error_body(error: InputError | str) -> dict[str, Any]:
    """The API's answer to ``error``: its message and, from its data, what it names.

    ``field`` is the field at fault in the API's words (a JSON path such as
    ``"circles[2].radius"``), ``circles`` and ``obstacles`` are 1-based as the
    messages number them (C3 is 3), ``tangents`` 0-based into the graph's
    ``tangents``, ``segments`` the paper's labels. Plain text (an HTTP error)
    names nothing.
    """
    if not isinstance(error, InputError):
        return {"error": str(error), "field": None} | {k: [] for k in _KINDS.values()}
    named: dict[str, list[Any]] = {k: [] for k in _KINDS.values()}
    for ref in error.objects:
        key = _KINDS.get(ref.kind)
        if key is None:  # a point: the field says which
            continue
        v: Any = ref.label if ref.kind == "segment" else ref.index + (ref.kind != "tangent")
        if v not in named[key]:
            named[key].append(v)
    return {
        "error": error.text(),
        "field": error.field_path(),
        "circles": sorted(named["circles"]),
        "tangents": sorted(named["tangents"]),
        "segments": named["segments"],
        "obstacles": sorted(named["obstacles"]),
    }


#: Ref kinds as the error body's lists.
_KINDS = {
    "circle": "circles",
    "tangent": "tangents",
    "segment": "segments",
    "obstacle": "obstacles",
}


__all__ = ["BodyTooLargeError", "BusyError", "GoneError", "InputError", "error_body"]
