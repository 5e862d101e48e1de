"""Path + gait + body -> Animation: the one place where the stages meet.

:func:`walk` makes one dog walk a path graph; :func:`walk_many` makes a batch
of dogs (different paths, speeds, gaits, sizes) in one call, planning each
dog's timeline and footholds on its own path and then posing all frames of
all dogs with one compiled kernel (torso, leg IK, rotations).

Conventions: world x-y is the ground, z up, metres, seconds, radians. The
root joint sits on the ground under the body centre, exactly on the path at
arc length ``s`` (paper eq. 3: on an arc, ``MP = Rot(theta_k) R + CC``), its
rotation is the heading followed by the lean (a roll about the ground line
under the body, so the feet stay planted). Shoulders and pelvis ride the path
ahead of and behind the centre, so the spine bends with the curve; the head
aims at a point further ahead on the path, so it turns first.
The package is split by concern: :mod:`~quadwalk.animate.plan` (timeline,
footholds, path samples), :mod:`~quadwalk.animate.posing` (joint rotations, by
:mod:`quadwalk.kernels`), :mod:`~quadwalk.animate.reach` (reach checks and
the dog's speed and turning limits) and :mod:`~quadwalk.animate.paths`
(synthetic probe paths); their public names are importable from here.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from quadwalk.animate.plan import (
    CLEARANCE,
    FOOTPRINT_X,
    FOOTPRINT_Y,
    HEAD_AIM,
    TAIL_LAG,
    Plan,
    gait_level,
    plan_walk,
    root_position,
)
from quadwalk.animate.posing import NECK_SHARE, TAIL_PITCH, TAIL_WAG, animation, pose
from quadwalk.animate.reach import (
    MAX_EASED_LEAN,
    check_reach,
    eased_for_arcs,
    leg_extension,
    max_arc_speed,
    max_speed,
    min_turning_radius,
    spine_bend,
)
from quadwalk.animation import Animation
from quadwalk.budget import Budget, resolve
from quadwalk.compiled import kernels
from quadwalk.errors import InputError
from quadwalk.gait.patterns import Gait
from quadwalk.path.graph import PathGraph, build_path
from quadwalk.path.segments import Path

# The standing start's constants live with the argument checks (which size the
# walk from them); they are the motion model's, so they are named here too.
from quadwalk.walkspec import (
    ACCELERATION,
    HIP_HEIGHT,
    STANDING_SPEED,
    ReachError,
    WalkSpec,
    walk_spec,
)

__all__ = [
    "ACCELERATION",
    "CLEARANCE",
    "FOOTPRINT_X",
    "FOOTPRINT_Y",
    "HEAD_AIM",
    "HIP_HEIGHT",
    "MAX_EASED_LEAN",
    "NECK_SHARE",
    "STANDING_SPEED",
    "TAIL_LAG",
    "TAIL_PITCH",
    "TAIL_WAG",
    "Plan",
    "ReachError",
    "WalkSpec",
    "animation",
    "check_reach",
    "eased_for_arcs",
    "gait_level",
    "leg_extension",
    "max_arc_speed",
    "max_speed",
    "min_turning_radius",
    "plan_walk",
    "pose",
    "root_position",
    "spine_bend",
    "walk",
    "walk_many",
]


def walk(
    graph: PathGraph | Path,
    *,
    speed: float | Sequence[tuple[float, float]] | Callable[[np.ndarray], np.ndarray] = 1.0,
    gait: str | Gait = "auto",
    fps: float = 60.0,
    laps: float = 1.0,
    size: float = 1.0,
    start_stop: bool | None = None,
    budget: Budget | None = None,
    ease_arcs: bool = False,
) -> Animation:
    """Make one dog walk a path graph.

    Parameters
    ----------
    graph : PathGraph or Path
    speed : float, list of (s, V) knots, TimeProfile, or callable V(s)
        Body speed, m/s; a profile in arc length (metres : m/s) or in time
        (:class:`~quadwalk.gait.speed.TimeProfile`). Changes of speed beyond
        what a dog can do (0.6 g) are refused, naming the knots.
    gait : "auto", one of :data:`~quadwalk.gait.patterns.GAITS`, or a Gait
        ``auto`` (the default) chooses walk, trot, canter or gallop along
        the walk by speed (:mod:`quadwalk.gait.select`).
    fps : float
        Frames per second.
    laps : float
        Closed graphs: how many times round.
    size : float
        Dog size, 1 = Labrador (withers 0.57 m).
    start_stop : bool or None
        Start standing, speed up, slow down and stand at the end of the path;
        the default does so for open paths (closed loops run continuously).
    budget : Budget or None
        Frames and memory the walk may take (:mod:`quadwalk.budget`); default
        ``Budget.from_env()``: 1e6 frames / 2 GB unless ``QUADWALK_MAX_FRAMES``
        or ``QUADWALK_MAX_MEMORY`` say otherwise.
    ease_arcs : bool
        Take an arc too tight for the asked speed at the fastest speed the
        dog can, slowing before it and speeding up after it
        (:func:`~quadwalk.gait.speed.eased`), instead of refusing the path.

    Raises
    ------
    InputError
        Bad parameters (fps outside 1..1000, size outside 0.05..20, ...);
        :class:`~quadwalk.budget.BudgetError` when the walk would exceed the
        budget, and :class:`ReachError` when the path is too tight or the
        speed too high for the dog's legs, before anything is generated.
    """
    return walk_many(
        [
            {
                "graph": graph,
                "speed": speed,
                "gait": gait,
                "fps": fps,
                "laps": laps,
                "size": size,
                "start_stop": start_stop,
                "ease_arcs": ease_arcs,
            }
        ],
        budget=budget,
    )[0]


def walk_many(dogs: Sequence[dict[str, Any]], *, budget: Budget | None = None) -> list[Animation]:
    """Make a batch of dogs walk, posing all their frames in one array pass.

    Parameters
    ----------
    dogs : sequence of dict
        Each with ``graph`` (PathGraph or Path) and optionally ``speed``,
        ``gait``, ``fps``, ``laps``, ``size``, ``start_stop``, ``ease_arcs`` as
        for :func:`walk`.
    budget : Budget or None
        As for :func:`walk`, for all the dogs together (they are posed at once).
    """
    budget = resolve(budget)
    specs = []
    for i, d in enumerate(dogs):
        g = d["graph"]
        path = build_path(g) if isinstance(g, PathGraph) else g
        try:
            speed = d.get("speed", 1.0)
            if d.get("ease_arcs"):
                speed = eased_for_arcs(
                    path, speed, d.get("gait", "auto"), d.get("size", 1.0), d.get("laps", 1.0)
                )
            spec = walk_spec(
                path,
                speed=speed,
                gait=d.get("gait", "auto"),
                fps=d.get("fps", 60.0),
                laps=d.get("laps", 1.0),
                size=d.get("size", 1.0),
                start_stop=d.get("start_stop"),
                budget=budget,
            )
        except InputError as e:
            raise (e.prefixed(f"dog {i + 1}: ") if len(dogs) > 1 else e) from None
        specs.append((g, path, spec))
    if len(specs) > 1:
        budget.check(
            f"{len(specs)} dogs",
            sum(sp.frames for _, _, sp in specs),
            sum(sp.memory for _, _, sp in specs),
            "together",
            verb="the walks would be",
        )
    # Load the compiled kernels before planning if the batch is big enough to pay for them.
    kernels(sum(sp.frames for _, _, sp in specs))
    plans = []
    for i, (g, path, spec) in enumerate(specs):
        try:
            plans.append(plan_walk(path, spec, g if isinstance(g, PathGraph) else None))
        except InputError as e:
            raise (e.prefixed(f"dog {i + 1}: ") if len(dogs) > 1 else e) from None
    # Reach is checked on the same batch pose that generates the motion, and
    # nothing is returned when any dog fails it.
    Qs, ratios = pose(plans)
    for i, (plan, ratio) in enumerate(zip(plans, ratios, strict=True)):
        try:
            check_reach(plan, ratio)
        except ReachError as e:
            raise (e.prefixed(f"dog {i + 1}: ") if len(dogs) > 1 else e) from None
    return [animation(p, Q, {"size": p.skeleton.size}) for p, Q in zip(plans, Qs, strict=True)]
