"""The batch spec: what a data set asks for, checked key by key, with its defaults.

A spec is a JSON object; ``{"count": 12, "seed": 7}`` alone is valid and
every other key has a default (:data:`DEFAULTS`, documented in docs/batch.md).
Ranges are ``[lo, hi]`` (or one number for a fixed value); choices are lists
drawn from uniformly. Every error names the key path and why, e.g.
``spec.speed.max: must be > 0 m/s, got -1`` or ``spec.sped: unknown key (did
you mean 'speed'?)``.

Units are SI (metres, m/s, seconds); there are no angles in a spec.
"""

from __future__ import annotations

import copy
import difflib
import json
import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

from quadwalk.errors import InputError
from quadwalk.gait.patterns import GAITS
from quadwalk.render.gl import CAMERAS
from quadwalk.walkspec import FPS_RANGE, SIZE_RANGE

#: Path graph kinds an item can be drawn from.
PATH_KINDS = ("random", "route", "example")
#: The bundled path graph examples an item may walk.
EXAMPLES = ("fig2", "figure8", "open")
RENDER_FORMATS = ("png", "mp4")
MAX_COUNT = 1_000_000

#: Every key and its default. ``count`` and ``seed`` have none (they are required).
DEFAULTS: dict[str, Any] = {
    "shard_size": 4,
    "paths": {"random": 1.0, "route": 1.0, "example": 1.0},
    "random": {"circles": [3, 6], "radius": [0.8, 2.5], "spread": [4.0, 9.0]},
    "route": {"waypoints": [0, 2], "obstacles": [0, 6], "extent": 10.0, "min_radius": [0.8, 2.0]},
    "examples": list(EXAMPLES),
    "speed": {"min": 0.5, "max": 4.0, "knots": [1, 3]},
    "gaits": ["auto"],
    "size": [0.7, 1.3],
    "laps": [1.0, 2.0],
    "fps": [30.0],
    "ease_arcs": True,
    "max_frames": 20_000,
    "attempts": 20,
    "render": None,
}
RENDER_DEFAULTS: dict[str, Any] = {
    "width": 320,
    "height": 240,
    "every": 10,
    "camera": "follow",
    "format": "png",
}


class SpecError(InputError):
    """A bad batch spec; the message names the key path (``spec.speed.max: ...``)."""


@dataclass(frozen=True)
class BatchSpec:
    """A checked spec: ``doc`` is the whole spec with every default filled in
    (plain JSON types), so it can be written out and compared."""

    doc: dict[str, Any]

    def __getitem__(self, key: str) -> Any:
        return self.doc[key]

    @property
    def count(self) -> int:
        return int(self.doc["count"])

    @property
    def seed(self) -> int:
        return int(self.doc["seed"])

    @property
    def shard_size(self) -> int:
        return int(self.doc["shard_size"])

    @property
    def n_shards(self) -> int:
        return -(-self.count // self.shard_size)

    def shard_items(self, shard: int) -> range:
        """Item indices of ``shard``: a fixed group, whatever the workers."""
        a = shard * self.shard_size
        return range(a, min(a + self.shard_size, self.count))

    def to_json(self) -> str:
        return json.dumps(self.doc, indent=2, sort_keys=True) + "\n"


def _fail(where: str, why: str) -> SpecError:
    return SpecError(f"{where}: {why}")


def _show(v: Any) -> str:
    return json.dumps(v) if not isinstance(v, float) else f"{v:g}"


def _unknown(where: str, key: str, known: list[str]) -> SpecError:
    near = difflib.get_close_matches(key, known, n=1)
    hint = f" (did you mean {near[0]!r}?)" if near else f" (known: {', '.join(known)})"
    return _fail(f"{where}.{key}", f"unknown key{hint}")


def _number(v: Any, where: str, *, integer: bool = False) -> float:
    if isinstance(v, bool) or not isinstance(v, int | float):
        want = "an integer" if integer else "a number"
        raise _fail(where, f"must be {want}, got {_show(v)}")
    if integer and not (isinstance(v, int) or float(v).is_integer()):
        raise _fail(where, f"must be an integer, got {_show(v)}")
    try:
        x = float(v)
    except OverflowError:
        raise _fail(where, "must be a finite number, got an integer beyond 1e308") from None
    if not math.isfinite(x):
        raise _fail(where, f"must be a finite number, got {v}")
    return x


def _bounded(
    v: Any, where: str, lo: float, hi: float, unit: str = "", *, integer: bool = False,
    open_lo: bool = False,
) -> float:  # fmt: skip
    x = _number(v, where, integer=integer)
    u = f" {unit}" if unit else ""
    if open_lo and not x > lo:
        raise _fail(where, f"must be > {lo:g}{u}, got {_show(v)}")
    if not lo <= x <= hi:
        raise _fail(where, f"must be {lo:g}..{hi:g}{u}, got {_show(v)}")
    return int(x) if integer else x


def _range(
    v: Any, where: str, lo: float, hi: float, unit: str = "", *, integer: bool = False,
    open_lo: bool = False,
) -> list[float]:  # fmt: skip
    """``[lo, hi]`` (or one number: a fixed value) within the bounds."""
    if isinstance(v, int | float) and not isinstance(v, bool):
        v = [v, v]
    if not isinstance(v, list) or len(v) != 2:
        raise _fail(where, f"must be [low, high] or one number, got {_show(v)}")
    a = _bounded(v[0], f"{where}[0]", lo, hi, unit, integer=integer, open_lo=open_lo)
    b = _bounded(v[1], f"{where}[1]", lo, hi, unit, integer=integer, open_lo=open_lo)
    if a > b:
        raise _fail(where, f"low {a:g} is above high {b:g}")
    return [a, b]


def _choices(v: Any, where: str, item: Callable[[Any, str], Any]) -> list[Any]:
    if not isinstance(v, list) or not v:
        raise _fail(where, f"must be a non-empty list, got {_show(v)}")
    return [item(x, f"{where}[{i}]") for i, x in enumerate(v)]


def _one_of(options: tuple[str, ...]) -> Callable[[Any, str], str]:
    def check(v: Any, where: str) -> str:
        if not isinstance(v, str) or v not in options:
            near = difflib.get_close_matches(str(v), options, n=1)
            hint = f" (did you mean {near[0]!r}?)" if near else ""
            raise _fail(where, f"must be one of {', '.join(options)}, got {_show(v)}{hint}")
        return v

    return check


def _object(v: Any, where: str, known: Mapping[str, Any]) -> dict[str, Any]:
    """``v`` as a dict over ``known``'s keys, defaults filled in; unknown keys refused."""
    if not isinstance(v, dict):
        raise _fail(where, f"must be an object, got {_show(v)}")
    for k in v:
        if k not in known:
            raise _unknown(where, str(k), list(known))
    return {k: copy.deepcopy(v.get(k, d)) for k, d in known.items()}


def _bool(v: Any, where: str) -> bool:
    if not isinstance(v, bool):
        raise _fail(where, f"must be true or false, got {_show(v)}")
    return v


def parse_spec(doc: Any) -> BatchSpec:
    """Check a decoded spec and fill in the defaults.

    Raises
    ------
    SpecError
        Naming the first bad key path and why.
    """
    top = _object(doc, "spec", {"count": None, "seed": None, **DEFAULTS})
    for k in ("count", "seed"):
        if top[k] is None:
            raise _fail(f"spec.{k}", "is required")
    out: dict[str, Any] = {}
    out["count"] = _bounded(top["count"], "spec.count", 1, MAX_COUNT, integer=True)
    out["seed"] = _bounded(top["seed"], "spec.seed", 0, 2**63 - 1, integer=True)
    out["shard_size"] = _bounded(top["shard_size"], "spec.shard_size", 1, 10_000, integer=True)

    w = _object(top["paths"], "spec.paths", {k: 0.0 for k in PATH_KINDS})
    paths = {k: _bounded(w[k], f"spec.paths.{k}", 0, 1e6) for k in PATH_KINDS}
    if sum(paths.values()) <= 0:
        raise _fail("spec.paths", "at least one kind needs a weight > 0")
    out["paths"] = paths

    r = _object(top["random"], "spec.random", DEFAULTS["random"])
    out["random"] = {
        "circles": _range(r["circles"], "spec.random.circles", 2, 50, integer=True),
        "radius": _range(r["radius"], "spec.random.radius", 0, 100, "m", open_lo=True),
        "spread": _range(r["spread"], "spec.random.spread", 0, 1000, "m", open_lo=True),
    }
    q = _object(top["route"], "spec.route", DEFAULTS["route"])
    out["route"] = {
        "waypoints": _range(q["waypoints"], "spec.route.waypoints", 0, 20, integer=True),
        "obstacles": _range(q["obstacles"], "spec.route.obstacles", 0, 100, integer=True),
        "extent": _bounded(q["extent"], "spec.route.extent", 2, 1000, "m"),
        "min_radius": _range(q["min_radius"], "spec.route.min_radius", 0, 100, "m", open_lo=True),
    }
    out["examples"] = _choices(top["examples"], "spec.examples", _one_of(EXAMPLES))

    s = _object(top["speed"], "spec.speed", DEFAULTS["speed"])
    vmin = _bounded(s["min"], "spec.speed.min", 0, 20, "m/s", open_lo=True)
    vmax = _bounded(s["max"], "spec.speed.max", 0, 20, "m/s", open_lo=True)
    if vmin > vmax:
        raise _fail("spec.speed", f"min {vmin:g} m/s is above max {vmax:g} m/s")
    knots = _range(s["knots"], "spec.speed.knots", 1, 20, integer=True)
    out["speed"] = {"min": vmin, "max": vmax, "knots": knots}
    out["gaits"] = _choices(top["gaits"], "spec.gaits", _one_of(("auto", *GAITS)))
    out["size"] = _range(top["size"], "spec.size", *SIZE_RANGE)
    out["laps"] = _range(top["laps"], "spec.laps", 0, 1000, open_lo=True)
    out["fps"] = _choices(
        top["fps"], "spec.fps", lambda v, at: _bounded(v, at, *FPS_RANGE, "frames per second")
    )
    out["ease_arcs"] = _bool(top["ease_arcs"], "spec.ease_arcs")
    out["max_frames"] = _bounded(top["max_frames"], "spec.max_frames", 2, 1e6, integer=True)
    out["attempts"] = _bounded(top["attempts"], "spec.attempts", 1, 1000, integer=True)
    out["render"] = None if top["render"] is None else _render(top["render"])
    return BatchSpec(out)


def _render(v: Any) -> dict[str, Any]:
    r = _object(v, "spec.render", RENDER_DEFAULTS)
    out = {
        "width": _bounded(r["width"], "spec.render.width", 16, 4096, "pixels", integer=True),
        "height": _bounded(r["height"], "spec.render.height", 16, 4096, "pixels", integer=True),
        "every": _bounded(r["every"], "spec.render.every", 1, 1e6, "frames", integer=True),
        "camera": _one_of(CAMERAS)(r["camera"], "spec.render.camera"),
        "format": _one_of(RENDER_FORMATS)(r["format"], "spec.render.format"),
    }
    if out["format"] == "mp4" and (out["width"] % 2 or out["height"] % 2):
        raise _fail("spec.render", "mp4 needs an even width and height")
    return out


def load_spec(file: Any) -> BatchSpec:
    """Read and check a spec file; every error names the file and the key."""
    from quadwalk.util import parse_json, read_text

    text = read_text(file)  # its errors name the file already
    try:
        return parse_spec(parse_json(text))
    except InputError as e:
        raise e.prefixed(f"{file}: ") from None
