"""One item of a data set: its parameters drawn from (seed, index) alone, and its walk.

An item's random generator is ``numpy.random.default_rng([seed, index])``, so
what an item is never depends on which worker makes it or when. A draw the
library refuses (circles that overlap, an arc too tight, a route with no way
through, a walk over ``max_frames``) is drawn again from the same generator,
up to ``attempts`` times; the manifest says how many it took.

Drawn values are rounded (speeds to mm/s, sizes and laps to 1e-3, lengths to
mm) so the manifest's parameters, given to ``quadwalk walk``, make the same walk.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from quadwalk.batch.spec import PATH_KINDS, BatchSpec
from quadwalk.errors import InputError


@dataclass(frozen=True)
class ItemPlan:
    """What item ``index`` walks: the path graph (JSON document), how, and the draw
    that made it (``attempt`` counts from 1)."""

    index: int
    graph: dict[str, Any]
    params: dict[str, Any]
    attempt: int


def _r(x: float, step: float = 1e-3) -> float:
    return float(round(round(x / step) * step, 9))


def random_graph(rng: np.random.Generator, cfg: dict[str, Any]) -> dict[str, Any]:
    """A closed loop of circles round a centre, each turning either way.

    Centres sit at sorted angles round the origin at ``spread`` metres (each
    70-100% of it), radii are drawn from ``radius`` but kept under 45% of the
    distance to the neighbouring centres, so most draws have their tangents.
    """
    n = int(rng.integers(cfg["circles"][0], cfg["circles"][1] + 1))
    spread = rng.uniform(*cfg["spread"])
    base = 2 * np.pi * np.arange(n) / n
    ang = base + rng.uniform(-0.3, 0.3, n) * 2 * np.pi / n
    rad = spread * rng.uniform(0.7, 1.0, n)
    c = np.column_stack([rad * np.cos(ang), rad * np.sin(ang)])
    gap = np.linalg.norm(c - np.roll(c, 1, axis=0), axis=1)
    near = np.minimum(gap, np.roll(gap, -1))
    r = np.minimum(rng.uniform(*cfg["radius"], n), 0.45 * near)
    # Mostly with the loop's own turn; sometimes against it (an S through the loop).
    sense = np.where(rng.uniform(size=n) < 0.75, "ccw", "cw")
    return {
        "circles": [
            {"center": [_r(x), _r(y)], "radius": _r(max(float(ri), 0.05)), "sense": str(s)}
            for (x, y), ri, s in zip(c, r, sense, strict=True)
        ],
        "closed": True,
    }


def route_graph(rng: np.random.Generator, cfg: dict[str, Any]) -> dict[str, Any]:
    """A route across a square field of ``extent`` metres (half width): start on its
    west side, goal on its east side, through waypoints, round circle obstacles."""
    from quadwalk.path.io import path_graph_to_dict
    from quadwalk.route.obstacles import Obstacles
    from quadwalk.route.plan import plan_route

    E = cfg["extent"]
    radius = _r(rng.uniform(*cfg["min_radius"]))
    start = (-E, _r(rng.uniform(-E, E) * 0.5), _r(rng.uniform(-1.0, 1.0), 1e-4))
    goal = (E, _r(rng.uniform(-E, E) * 0.5), _r(rng.uniform(-1.0, 1.0), 1e-4))
    nv = int(rng.integers(cfg["waypoints"][0], cfg["waypoints"][1] + 1))
    via = [[_r(x), _r(y)] for x, y in rng.uniform(-0.7 * E, 0.7 * E, (nv, 2))]
    no = int(rng.integers(cfg["obstacles"][0], cfg["obstacles"][1] + 1))
    keep = np.array([start[:2], goal[:2], *via]).reshape(-1, 2)
    centres, radii = [], []
    for _ in range(no):
        c = rng.uniform(-0.8 * E, 0.8 * E, 2)
        rr = rng.uniform(0.3, 1.0)
        if np.min(np.linalg.norm(keep - c, axis=1)) > rr + radius + 0.5:
            centres.append([_r(c[0]), _r(c[1])])
            radii.append(_r(rr))
    obstacles = Obstacles(np.array(centres).reshape(-1, 2), np.array(radii)) if radii else None
    plan = plan_route(start, goal, radius, via=via, obstacles=obstacles, margin=0.2)
    doc = path_graph_to_dict(plan.graph)
    doc["name"] = (
        f"route from {start} to {goal}, radius {radius:g} m, {nv} waypoints, {len(radii)} obstacles"
    )
    return doc


def example_graph(rng: np.random.Generator, names: list[str]) -> dict[str, Any]:
    from quadwalk.path.io import example_file
    from quadwalk.util import parse_json, read_text

    name = names[int(rng.integers(len(names)))]
    doc = parse_json(read_text(example_file(name)))
    doc["name"] = f"example {name}"
    return doc


def _speed(
    rng: np.random.Generator, spec: BatchSpec, gait: str, size: float, distance: float
) -> float | list[list[float]]:
    """A constant speed or ``[s, V]`` knots spread over the walk, within the spec's
    range and the gait's own (Froude similarity: speeds scale with sqrt(size))."""
    from quadwalk.constants import G
    from quadwalk.gait.patterns import GAITS
    from quadwalk.walkspec import HIP_HEIGHT, fastest

    lo, hi = spec["speed"]["min"], spec["speed"]["max"]
    if gait != "auto":
        g = GAITS[gait]
        lo = max(lo, 1.05 * math.sqrt(g.min_froude * G * HIP_HEIGHT * size))
        hi = min(hi, 0.95 * (fastest(gait, size) or hi))
        if lo > hi:
            raise InputError(f"no speed of the spec's range suits a {gait} of size {size:g}")
    k = int(rng.integers(spec["speed"]["knots"][0], spec["speed"]["knots"][1] + 1))
    v = [_r(x) for x in rng.uniform(lo, hi, k)]
    if k == 1:
        return v[0]
    s = np.linspace(0.0, 0.9 * distance, k)
    return [[_r(a), b] for a, b in zip(s, v, strict=True)]


def draw(spec: BatchSpec, index: int, rng: np.random.Generator, attempt: int) -> ItemPlan:
    """One draw of item ``index``'s path graph and walk parameters (may be refused)."""
    from quadwalk.path import build_path
    from quadwalk.path.io import path_graph_from_dict

    w = np.array([spec["paths"][k] for k in PATH_KINDS])
    kind = PATH_KINDS[int(rng.choice(len(w), p=w / w.sum()))]
    if kind == "random":
        doc = random_graph(rng, spec["random"])
    elif kind == "route":
        doc = route_graph(rng, spec["route"])
    else:
        doc = example_graph(rng, spec["examples"])
    graph = path_graph_from_dict(doc)
    path = build_path(graph)
    gait = spec["gaits"][int(rng.integers(len(spec["gaits"])))]
    size = _r(rng.uniform(*spec["size"]))
    laps = _r(rng.uniform(*spec["laps"]), 0.01) if graph.closed else 1.0
    fps = float(spec["fps"][int(rng.integers(len(spec["fps"])))])
    distance = path.total_length * laps
    speed = _speed(rng, spec, gait, size, distance)
    params = {
        "kind": kind,
        "gait": gait,
        "speed": speed,
        "size": size,
        "laps": laps,
        "fps": fps,
        "ease_arcs": bool(spec["ease_arcs"]),
        "path_length": _r(path.total_length),
    }
    return ItemPlan(index, doc, params, attempt)


def walk_item(spec: BatchSpec, index: int) -> tuple[ItemPlan, Any]:
    """Item ``index``'s plan and Animation: drawn, and drawn again while refused.

    Raises
    ------
    InputError
        When every one of the spec's ``attempts`` draws is refused (naming the
        item and the last refusal).
    """
    from quadwalk.animate import walk
    from quadwalk.budget import Budget
    from quadwalk.path.io import path_graph_from_dict

    rng = np.random.default_rng([spec.seed, index])
    budget = Budget(max_frames=spec["max_frames"])
    last = ""
    for attempt in range(1, spec["attempts"] + 1):
        try:
            plan = draw(spec, index, rng, attempt)
            p = plan.params
            knots = isinstance(p["speed"], list)
            anim = walk(
                path_graph_from_dict(plan.graph),
                speed=[tuple(k) for k in p["speed"]] if knots else p["speed"],
                gait=p["gait"],
                fps=p["fps"],
                laps=p["laps"],
                size=p["size"],
                ease_arcs=p["ease_arcs"],
                budget=budget,
            )
        except InputError as e:
            last = str(e)
            continue
        return plan, anim
    raise InputError(
        f"item {index}: every one of {spec['attempts']} draws was refused (spec.attempts); "
        f"the last: {last}"
    )
