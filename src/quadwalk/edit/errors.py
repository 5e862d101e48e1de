"""The editor API's error bodies: what a message names, and the errors of HTTP alone.

Every refusal, whatever raised it, answers ``{"error", "field", "circles",
"tangents", "segments", "obstacles"}`` so that the page can mark in red what a
message names.
"""

from __future__ import annotations

import re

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


_CIRCLE_FIELD = re.compile(r"^C(\d+): (center|radius|sense)\b")
_LIST_FIELD = re.compile(r"^'?(tangents|points|speed)\[(\d+)\]")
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


__all__ = ["BodyTooLargeError", "BusyError", "GoneError", "InputError", "error_body"]
