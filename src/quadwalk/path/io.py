"""The path graph JSON format: reading with clear errors, writing atomically.

::

    {"circles": [{"center": [0.0, 0.0], "radius": 1.5, "sense": "cw"}, ...],
     "tangents": ["external", "internal", ...],
     "closed": true,
     "first_sense": "cw",
     "start_angle": 90.0, "end_angle": -45.0}

Lengths in metres, angles in degrees (the user's edge; radians inside).
``tangents`` may be omitted when every circle gives its ``sense``; when both
are given they must agree. See the README for the full description.
"""

from __future__ import annotations

import json
import math
import sys
from collections.abc import Mapping
from importlib import resources
from pathlib import Path as FilePath
from typing import Any

import numpy as np

from quadwalk.errors import FieldKey, InputError, circle_ref
from quadwalk.path.graph import CCW, CW, SENSE_NAMES, Circle, PathGraph, senses_from_tangents
from quadwalk.path.segments import Path
from quadwalk.util import atomic_write, parse_json, read_text
from quadwalk.validate import is_number

_KEYS = {"circles", "tangents", "closed", "first_sense", "start_angle", "end_angle", "name"}
_CIRCLE_KEYS = {"center", "radius", "sense"}
_SENSES = {"cw": CW, "ccw": CCW}


def _number(value: Any, where: str, field: FieldKey | None = None, objects: Any = ()) -> float:
    """``value`` as a finite float; InputError naming ``where`` (``field``: its key)."""
    field = field or (where,)
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise InputError(f"{where} must be a number, got {json.dumps(value)}", field=field,
                         objects=objects)  # fmt: skip
    if not is_number(value, sys.float_info.max):  # compared: float() of 10**400 overflows
        got = "an integer beyond 1e308" if isinstance(value, int) else value
        raise InputError(f"{where} must be a finite number, got {got}", field=field,
                         objects=objects)  # fmt: skip
    return float(value)


def _sense(value: Any, where: str, field: FieldKey | None = None, objects: Any = ()) -> int:
    if not isinstance(value, str) or value not in _SENSES:  # lists and objects are unhashable
        raise InputError(f"{where} must be 'cw' or 'ccw', got {json.dumps(value)}",
                         field=field or (where,), objects=objects)  # fmt: skip
    return _SENSES[value]


def path_graph_from_dict(data: Any) -> PathGraph:
    """Validate a decoded JSON document and build the :class:`PathGraph`.

    Raises
    ------
    InputError
        Naming the field or circle that is wrong and why.
    """
    if not isinstance(data, Mapping):
        raise InputError("the document must be a JSON object with a 'circles' field")
    unknown = sorted(set(data) - _KEYS)
    if unknown:
        raise InputError(
            f"unknown field {unknown[0]!r} (known: {', '.join(sorted(_KEYS))})", field=unknown[0]
        )
    if "circles" not in data:
        raise InputError("missing field 'circles'", field="circles")
    raw = data["circles"]
    if not isinstance(raw, list):
        raise InputError("'circles' must be a list of objects", field="circles")
    if len(raw) < 2:
        raise InputError(f"a path graph needs at least two circles, got {len(raw)}")
    closed = data.get("closed", False)
    if not isinstance(closed, bool):
        raise InputError(f"'closed' must be true or false, got {json.dumps(closed)}",
                         field="closed")  # fmt: skip

    centers, radii, given = [], [], []
    for i, c in enumerate(raw, 1):
        name, at, ref = f"C{i}", ("circles", i - 1), (circle_ref(i - 1),)
        if not isinstance(c, Mapping):
            raise InputError(f"{name}: must be an object with 'center' and 'radius'", field=at,
                             objects=ref)  # fmt: skip
        bad = sorted(set(c) - _CIRCLE_KEYS)
        if bad:
            raise InputError(f"{name}: unknown field {bad[0]!r}", field=at, objects=ref)
        for key in ("center", "radius"):
            if key not in c:
                raise InputError(f"{name}: missing field {key!r}", field=at, objects=ref)
        ctr, where = c["center"], (*at, "center")
        if not isinstance(ctr, list) or len(ctr) != 2:
            raise InputError(f"{name}: center must be [x, y], got {json.dumps(ctr)}",
                             field=where, objects=ref)  # fmt: skip
        centers.append((_number(ctr[0], f"{name}: center x", where, ref),
                        _number(ctr[1], f"{name}: center y", where, ref)))  # fmt: skip
        r = _number(c["radius"], f"{name}: radius", (*at, "radius"), ref)
        if r <= 0:
            raise InputError(f"{name}: radius must be > 0, got {r:g}", field=(*at, "radius"),
                             objects=ref)  # fmt: skip
        radii.append(r)
        sense = (*at, "sense")
        given.append(_sense(c["sense"], f"{name}: sense", sense, ref) if "sense" in c else None)

    n = len(raw)
    if "tangents" in data:
        tangents = data["tangents"]
        if not isinstance(tangents, list):
            raise InputError("'tangents' must be a list of 'external'/'internal'", field="tangents")
        if "first_sense" in data:
            first = _sense(data["first_sense"], "first_sense")
            if given[0] is not None and given[0] != first:
                raise InputError(
                    f"C1: sense {SENSE_NAMES[given[0]]!r} contradicts first_sense "
                    f"{SENSE_NAMES[first]!r}", field=("circles", 0, "sense"),
                    objects=(circle_ref(0),),
                )  # fmt: skip
        else:
            first = given[0] if given[0] is not None else CW
        senses = senses_from_tangents(first, tangents, n, closed)
        for i, (g, s) in enumerate(zip(given, senses, strict=True), 1):
            if g is not None and g != s:
                raise InputError(
                    f"C{i}: sense {SENSE_NAMES[g]!r} contradicts the tangents, which make it "
                    f"{SENSE_NAMES[s]!r} (C1 is {SENSE_NAMES[first]!r}; internal tangents flip it)",
                    field=("circles", i - 1, "sense"),
                    objects=(circle_ref(i - 1),),
                )
    else:
        missing = [i for i, g in enumerate(given, 1) if g is None]
        if missing:
            raise InputError(
                f"missing field 'tangents' (needed unless every circle gives 'sense'; "
                f"C{missing[0]} has none)", field="tangents", objects=(circle_ref(missing[0] - 1),)
            )  # fmt: skip
        senses = given
        if "first_sense" in data and _sense(data["first_sense"], "first_sense") != senses[0]:
            raise InputError(
                f"C1: sense {SENSE_NAMES[senses[0]]!r} contradicts first_sense "
                f"{data['first_sense']!r}", field=("circles", 0, "sense"), objects=(circle_ref(0),)
            )  # fmt: skip

    angles = {}
    for key in ("start_angle", "end_angle"):
        if key in data:
            if closed:
                raise InputError(f"{key} applies to open graphs only ('closed' is true)", field=key)
            angles[key] = math.radians(_number(data[key], key))
    circles = tuple(Circle(c, r, s) for c, r, s in zip(centers, radii, senses, strict=True))
    return PathGraph(circles, closed, angles.get("start_angle"), angles.get("end_angle"))


def path_graph_to_dict(graph: PathGraph) -> dict[str, Any]:
    """The JSON document for a graph (senses explicit, angles in degrees)."""
    doc: dict[str, Any] = {
        "circles": [
            {"center": list(c.center), "radius": c.radius, "sense": SENSE_NAMES[c.sense]}
            for c in graph.circles
        ],
        "tangents": list(graph.tangents),
        "closed": graph.closed,
        "first_sense": SENSE_NAMES[graph.circles[0].sense],
    }
    if graph.start_angle is not None:
        doc["start_angle"] = math.degrees(graph.start_angle)
    if graph.end_angle is not None:
        doc["end_angle"] = math.degrees(graph.end_angle)
    return doc


def parse_path_graph(text: str) -> PathGraph:
    """Parse path graph JSON text; malformed JSON reports line and column."""
    return path_graph_from_dict(parse_json(text))


def load_path_graph(file: str | FilePath) -> PathGraph:
    """Read a path graph JSON file. Errors are prefixed with the file name."""
    text = read_text(file)
    try:
        return parse_path_graph(text)
    except InputError as e:
        raise e.prefixed(f"{file}: ") from None


def save_path_graph(graph: PathGraph, file: str | FilePath) -> None:
    """Write a graph as JSON, atomically (a complete file or none)."""
    with atomic_write(file, "w") as f:
        json.dump(path_graph_to_dict(graph), f, indent=2)
        f.write("\n")


def example_file(name: str) -> FilePath:
    """Path of a bundled example graph, e.g. ``example_file("fig2")``."""
    return FilePath(str(resources.files("quadwalk") / "examples" / f"{name}.json"))


def path_segments_json(path: Path) -> list[dict[str, Any]]:
    """The ``segments`` list of ``quadwalk path --json``."""
    out = []
    for j, label in enumerate(path.labels):
        seg: dict[str, Any] = {
            "label": label,
            "kind": "arc" if path.is_arc[j] else "line",
            "start": path.start[j].tolist(),
            "end": path.end[j].tolist(),
            "length": float(path.length[j]),
            "start_heading": float(path.heading0[j]),
            "end_heading": float(path.heading1[j]),
        }
        if path.is_arc[j]:
            sense = int(np.sign(path.curvature[j]))
            seg |= {
                "center": path.center[j].tolist(),
                "radius": float(path.radius[j]),
                "sense": SENSE_NAMES[sense],
                "sweep": float(path.sweep[j]),
            }
        out.append(seg)
    return out
