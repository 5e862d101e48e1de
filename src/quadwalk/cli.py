"""The command line: parse, call the library, report errors.

Every user error is one line on stderr and exit status 2; nothing here
computes motion or geometry itself. A walk's arguments are checked and sized
against the work budget (:mod:`quadwalk.budget`) before the motion code is
even imported, so a refusal takes milliseconds. SIGTERM unwinds like Ctrl-C
(the atomic writers remove their temporary files) and exits with 143.
"""

from __future__ import annotations

import argparse
import csv
import json
import os
import re
import signal
import sys
import threading
from collections.abc import Sequence
from pathlib import Path as FilePath
from typing import Any

import numpy as np

from quadwalk.budget import CLI_HINT, Budget, parse_frames, parse_memory
from quadwalk.errors import InputError, Name
from quadwalk.gait.patterns import GAITS
from quadwalk.path import Path, PathGraph, build_path, load_path_graph
from quadwalk.path.graph import SENSE_NAMES, sense_warnings
from quadwalk.path.io import example_file, path_segments_json  # noqa: F401  (also the CLI's)
from quadwalk.util import atomic_write, check_output_file


def read_path_file(file: FilePath) -> tuple[PathGraph, Path]:
    """Load a path graph file and build its path; every error names the file."""
    graph = load_path_graph(file)
    try:
        return graph, build_path(graph)
    except InputError as e:
        raise e.prefixed(f"{file}: ") from None


def path_summary(graph: PathGraph, path: Path) -> str:
    """Human summary: one line per segment and the total length."""
    kind = "closed" if graph.closed else "open"
    lines = [
        f"path graph: {len(graph.circles)} circles, {kind}, tangents "
        + " ".join(t[:3] for t in graph.tangents)
    ]
    lines.append(f"{'seg':>4}  {'kind':4}  {'length':>8}  {'start':>18}  {'end':>18}  detail")
    for j, label in enumerate(path.labels):
        x0, y0 = path.start[j]
        x1, y1 = path.end[j]
        if path.is_arc[j]:
            c = path.circle[j] + 1
            sense = SENSE_NAMES[int(np.sign(path.curvature[j]))]
            detail = f"C{c} r={path.radius[j]:g} {sense} sweep={np.degrees(path.sweep[j]):+.1f}°"
        else:
            detail = f"heading {np.degrees(path.heading0[j]):.1f}°"
        lines.append(
            f"{label:>4}  {'arc' if path.is_arc[j] else 'line':4}  {path.length[j]:8.3f}  "
            f"({x0:7.3f}, {y0:7.3f})  ({x1:7.3f}, {y1:7.3f})  {detail}"
        )
    lines.append(f"total length {path.total_length:.3f} m")
    lines += [f"warning: {w}" for w in sense_warnings(graph, path)]
    return "\n".join(lines)


MAX_SAMPLES = 10_000_000  # rows of --samples; beyond this a step is a typo


def write_samples(path: Path, out: FilePath, step: float) -> int:
    """Write ``s,x,y,heading,curvature,label`` rows every ``step`` metres."""
    if not (step > 0 and np.isfinite(step)):
        raise InputError(Name("step", "--step"), f" must be a positive number, got {step}")
    L = path.total_length
    if L / step > MAX_SAMPLES:
        raise InputError(
            Name("step", "--step"), f" {step:g} would write {L / step:.3g} samples of a "
            f"{L:.3g} m path (at most {MAX_SAMPLES:.0e}); use a larger step"
        )  # fmt: skip
    s = np.arange(0.0, L, step)
    s = np.append(s, L) if (s.size == 0 or s[-1] < L) and not path.closed else s
    pts = path.evaluate(s)
    labels = np.asarray(path.labels)[pts.segment]
    with atomic_write(out, "w") as f:
        w = csv.writer(f, lineterminator="\n")
        w.writerow(["s", "x", "y", "heading", "curvature", "label"])
        for row in zip(
            s,
            pts.position[:, 0],
            pts.position[:, 1],
            pts.heading,
            pts.curvature,
            labels,
            strict=True,
        ):
            w.writerow(
                [
                    f"{row[0]:.6f}",
                    f"{row[1]:.9f}",
                    f"{row[2]:.9f}",
                    f"{row[3]:.9f}",
                    f"{row[4]:.9f}",
                    row[5],
                ]
            )
    return len(s)


def plot_path_file(graph: PathGraph, path: Path, out: FilePath) -> None:
    from quadwalk.render.plots import new_figure, plot_path_graph, save_figure

    fig, ax = new_figure()
    plot_path_graph(graph, path, ax)
    save_figure(fig, out)


def cmd_path(args: argparse.Namespace) -> int:
    graph, path = read_path_file(args.file)
    if args.plot:
        plot_path_file(graph, path, args.plot)
    if args.samples:
        n = write_samples(path, args.samples, args.step)
        print(f"wrote {n} samples to {args.samples}", file=sys.stderr)
    if args.json:
        doc = {
            "length": path.total_length,
            "closed": graph.closed,
            "segments": path_segments_json(path),
            "warnings": sense_warnings(graph, path),
        }
        print(json.dumps(doc, indent=2))
    else:
        print(path_summary(graph, path))
        if args.plot:
            print(f"wrote {args.plot}")
    return 0


def parse_speed(text: str) -> Any:
    """``--speed``: a number of m/s, or knots separated by commas: ``s:V`` in arc length
    (metres) or ``Ts:V`` in time (seconds, e.g. ``0s:0.8,10s:3``)."""
    from quadwalk.gait.speed import TimeProfile

    try:
        if ":" not in text:
            return float(text)
        knots = [part.split(":") for part in text.split(",")]
        in_time = [a.strip().endswith("s") for a, _ in knots]
        if any(in_time) and not all(in_time):
            raise argparse.ArgumentTypeError(
                f"speed knots are all in metres (s:V) or all in seconds (Ts:V), got {text!r}"
            )
        if all(in_time):
            t = tuple(float(a.strip()[:-1]) for a, _ in knots)
            return TimeProfile(t, tuple(float(b) for _, b in knots))
        return [(float(a), float(b)) for a, b in knots]
    except InputError as e:
        raise argparse.ArgumentTypeError(str(e)) from None
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"expected a speed in m/s, s:V knots like 0:0.8,20:1.2 (metres), or Ts:V knots "
            f"like 0s:0.8,10s:3 (seconds), got {text!r}"
        ) from None


def cli_budget(args: argparse.Namespace) -> Budget:
    """The budget of ``--max-frames``/``--max-memory``, else the environment's."""
    return Budget.from_env(hint=CLI_HINT).with_limits(
        getattr(args, "max_frames", None), getattr(args, "max_memory", None)
    )


#: How the walk's refusals call its arguments on the command line.
WALK_FLAGS = {"speed": "--speed", "fps": "--fps", "laps": "--laps", "size": "--size"}


def cmd_walk(args: argparse.Namespace) -> int:
    from quadwalk.walkspec import walk_spec

    if getattr(args, "rig", None) is not None:  # issue 11: drive the user's rig
        from quadwalk.rig.cli import walk_rig

        graph, _ = read_path_file(args.file)
        return walk_rig(args, graph, cli_budget(args), WALK_FLAGS | {"path": str(args.file)})
    if getattr(args, "rig_map", None) is not None:
        raise InputError("--rig-map needs --rig RIG.glb")
    out = check_output_file(args.output, ".npz")
    if out.suffix.lower() != ".npz":
        raise InputError(f"{out}: the animation is written as .npz, got {out.suffix!r}")
    graph, path = read_path_file(args.file)
    budget = cli_budget(args)
    kwargs = {
        "speed": args.speed,
        "gait": args.gait,
        "fps": args.fps,
        "laps": args.laps,
        "size": args.size,
        "start_stop": args.start_stop,
    }
    # Refuse before importing the motion code (a second of imports); an arc taken too
    # fast is only known once eased, so --ease-arcs skips the speed's early refusal.
    walk_spec(path, **kwargs, budget=budget, names=WALK_FLAGS | {"path": str(args.file)},
              refuse_too_fast=not args.ease_arcs)  # fmt: skip

    from quadwalk.animate import walk
    from quadwalk.animation import save_animation

    anim = walk(graph, **kwargs, budget=budget, ease_arcs=args.ease_arcs)
    save_animation(anim, out)
    print(
        f"wrote {out}: {anim.n_frames} frames at {anim.fps:g} fps, "
        f"{anim.time[-1]:.2f} s, {anim.s[-1] - anim.s[0]:.2f} m, gait {anim.gait}"
    )
    for w in sense_warnings(graph, path):
        print(f"warning: {w}", file=sys.stderr)
    return 0


def cmd_check(args: argparse.Namespace) -> int:
    from quadwalk.animation import load_animation
    from quadwalk.metrics import check

    report = check(load_animation(args.file, budget=cli_budget(args)))
    if args.json:
        print(json.dumps(report.to_dict(), indent=2, default=float))
    else:
        print(report.table())
    return 0 if report.ok else 1


def cmd_export(args: argparse.Namespace) -> int:
    from quadwalk.animation import load_animation

    out = check_output_file(args.output, ".glb or .bvh")
    kind = out.suffix.lower()
    if kind not in (".glb", ".bvh"):
        raise InputError(f"{out}: unknown output type {out.suffix!r} (use .glb or .bvh)")
    if kind == ".glb" and (args.units not in (None, "m") or args.up not in (None, "y")):
        raise InputError(
            "glTF is always metres and Y-up: --units/--up apply to .bvh only",
            field="units" if args.units not in (None, "m") else "up",
        )
    anim = load_animation(args.file, budget=cli_budget(args))
    if kind == ".glb":
        from quadwalk.export.gltf import export_gltf

        export_gltf(anim, out)
    else:
        from quadwalk.export.bvh import export_bvh

        export_bvh(anim, out, units=args.units or "m", up=args.up or "z")
    print(f"wrote {out}: {anim.n_frames} frames at {anim.fps:g} fps")
    return 0


def cmd_demo(args: argparse.Namespace) -> int:
    import time

    from quadwalk.demo import run_demo

    t0 = time.perf_counter()
    res = run_demo(args.out)
    print(f"\nmotion metrics (quadwalk check {args.out / 'fig2.npz'}):")
    print(res.report.table())
    steps = ", ".join(f"{k} {v:.1f}" for k, v in res.seconds.items() if v >= 0.5)
    print(f"demo finished in {time.perf_counter() - t0:.1f} s ({steps} s); outputs in {args.out}/")
    return 0


def load_render_input(file: FilePath, fps: float | None, budget: Budget | None = None) -> Any:
    """An Animation from an .npz, or walked from a path graph .json, within ``budget``."""
    if file.suffix.lower() == ".json":
        from quadwalk.walkspec import walk_spec

        graph, path = read_path_file(file)
        fps = max(60.0, fps or 0.0)
        walk_spec(path, fps=fps, budget=budget, names=WALK_FLAGS | {"path": str(file)})

        from quadwalk.animate import walk

        return walk(graph, fps=fps, budget=budget)
    if file.suffix.lower() != ".npz":
        raise InputError(f"{file}: expected an animation .npz or a path graph .json")
    from quadwalk.animation import load_animation

    return load_animation(file, budget=budget)


def cmd_render(args: argparse.Namespace) -> int:
    from quadwalk.render.gl import parse_size
    from quadwalk.render.video import RENDER_FORMATS, check_video_fps, output_format, render_file

    # Refuse a bad output, size or frame rate before any work.
    out = check_output_file(args.output, ", ".join(RENDER_FORMATS))
    output_format(out)
    size = None if args.size is None else parse_size(args.size)
    if args.fps is not None:
        check_video_fps(args.fps)
    if args.seconds is not None and not (np.isfinite(args.seconds) and args.seconds > 0):
        raise InputError(f"--seconds must be a number > 0, got {args.seconds:g}")
    anim = load_render_input(args.file, args.fps, cli_budget(args))
    r = render_file(anim, out, size=size, camera=args.camera, fps=args.fps, frame=args.frame,
                    seconds=args.seconds)  # fmt: skip
    print(
        f"wrote {out}: {r.frames} frame{'s' if r.frames != 1 else ''} {r.size[0]}x{r.size[1]}"
        f"{f' at {r.fps:g} fps' if r.frames > 1 else ''}, {args.camera} camera, "
        f"{r.seconds:.1f} s"
    )
    return 0


def cmd_plot(args: argparse.Namespace) -> int:
    from quadwalk.render.plots import plot_animation

    anim = load_render_input(args.file, None, cli_budget(args))
    plot_animation(anim, args.kind, args.output)
    print(f"wrote {args.output} ({args.kind})")
    return 0


def cmd_route(args: argparse.Namespace) -> int:
    from quadwalk.path import save_path_graph
    from quadwalk.route.obstacles import load_obstacles
    from quadwalk.route.plan import parse_point, plan_route

    need_heading = None if args.corners else True
    start = parse_point(args.start, "--start", heading=need_heading)
    goal = parse_point(args.goal, "--goal", heading=need_heading)
    via = [parse_point(v, f"--via #{i}", heading=False) for i, v in enumerate(args.via, 1)]
    for name in ("half_width", "clearance"):
        v = getattr(args, name)
        if not (np.isfinite(v) and v >= 0):
            raise InputError(
                Name(name, f"--{name.replace('_', '-')}"), f" must be a finite number >= 0, got {v}"
            )
    obstacles = load_obstacles(args.obstacles) if args.obstacles else None
    plan = plan_route(
        start,
        goal,
        args.min_radius,
        via=via,
        corners=args.corners,
        obstacles=obstacles,
        margin=args.half_width + args.clearance,
        n_headings=args.headings,
    )
    path = build_path(plan.graph)
    if args.out:
        save_path_graph(plan.graph, args.out)
    if args.plot:
        from quadwalk.route.plot import save_route_plot

        save_route_plot(plan, args.plot, obstacles)
    print(f"route ({plan.mode}): {plan.detail}; length {plan.length:.6f} m")
    print(path_summary(plan.graph, path))
    for f in (args.out, args.plot):
        if f:
            print(f"wrote {f}")
    return 0


def cmd_edit(args: argparse.Namespace) -> int:
    from quadwalk.edit.guard import new_token
    from quadwalk.edit.server import make_server, run_until_stopped

    token = None if args.no_token else new_token()
    server = make_server(
        args.file, host=args.host, port=args.port, allow_hosts=args.allow_host, token=token
    )
    where = " (listening on every interface)" if server.everywhere else ""
    query = f"?token={token}" if token else ""
    print(
        f"quadwalk editor on {server.url}{where} (Ctrl-C stops it; "
        f"API docs {server.base_url}docs{query})",
        flush=True,
    )
    return run_until_stopped(server)


# --- blender-addon (issue 11) ---
def cmd_blender_addon(args: argparse.Namespace) -> int:
    from quadwalk.blender import write_addon

    out = write_addon(args.output, args.wheel)
    print(
        f"wrote {out}: install in Blender 4.2+ (Edit > Preferences > Add-ons > Install from Disk)"
    )
    return 0


# ----------------------------------------------------------------- batch and crowd
# (`quadwalk batch`, `quadwalk crowd`: many walks at once; see docs/batch.md)


def cmd_batch(args: argparse.Namespace) -> int:
    from quadwalk.batch.run import run_batch
    from quadwalk.batch.spec import load_spec

    spec = load_spec(args.spec)
    workers = args.workers if args.workers is not None else (os.cpu_count() or 1)
    r = run_batch(
        spec,
        args.output,
        workers=workers,
        engine=args.engine,
        address=args.address,
        progress=not args.quiet,
    )
    kept = f", {r.shards_kept} found complete" if r.shards_kept else ""
    print(
        f"wrote {r.items} items in {r.shards_made + r.shards_kept} shards to {r.out} "
        f"({r.shards_made} made{kept}; {r.ok} meet every hard limit) in {r.seconds:.1f} s; "
        f"manifest {r.manifest}"
    )
    return 0


def cmd_crowd(args: argparse.Namespace) -> int:
    from quadwalk.batch.crowd import check_crowd_output, load_scene, walk_crowd, write_crowd
    from quadwalk.render.gl import parse_size

    for out in args.output:  # every output refused before any work
        check_crowd_output(out)
    parse_size(args.size)
    scene = load_scene(args.scene)
    crowd = walk_crowd(scene, budget=cli_budget(args))
    for out in args.output:
        print(write_crowd(crowd, out, size=args.size, fps=args.fps, camera=args.camera))
    c = crowd.closest
    if c is None:
        print("one dog: no closest approach")
    else:
        print(
            f"closest approach: {c.distance:.3f} m between dog{c.dogs[0]} and dog{c.dogs[1]} "
            f"at {c.time:.2f} s"
        )
    return 0


def add_batch_parsers(sub: Any, limits: argparse.ArgumentParser) -> None:
    """The `batch` and `crowd` subcommands."""
    b = sub.add_parser(
        "batch", help="make a data set of many walks from a spec, on every core or on Ray"
    )
    b.add_argument("spec", type=FilePath, help='spec JSON, e.g. {"count": 12, "seed": 7}')
    b.add_argument("-o", "--output", required=True, type=FilePath, metavar="DIR")
    b.add_argument(
        "--workers", type=int, help="worker processes (default: every core); 1: in this process"
    )
    b.add_argument(
        "--engine", choices=["local", "ray"], default="local",
        help="local processes (default) or Ray (pip install 'quadwalk[ray]')",
    )  # fmt: skip
    b.add_argument("--address", help="--engine ray: an existing Ray cluster (default: a local Ray)")
    b.add_argument("--quiet", action="store_true", help="no progress on stderr")
    b.set_defaults(func=cmd_batch)

    c = sub.add_parser(
        "crowd", parents=[limits], help="walk several dogs in one scene: one glTF, one video"
    )
    c.add_argument("scene", type=FilePath, help="scene JSON: a list of dogs (docs/batch.md)")
    c.add_argument(
        "-o", "--output", required=True, type=FilePath, action="append",
        metavar="OUT.glb|OUT.mp4|OUT.gif|OUT.png", help="repeatable",
    )  # fmt: skip
    c.add_argument("--size", default="1280x720", help="video WxH pixels (default 1280x720)")
    c.add_argument("--fps", type=float, help="video frame rate (default 30)")
    c.add_argument(
        "--camera", choices=["fixed", "follow", "top"], default="fixed",
        help="fixed: the whole scene (default); follow: the dogs, closer; top: from above",
    )  # fmt: skip
    c.set_defaults(func=cmd_crowd)


# ----------------------------------------------------------------- end of batch and crowd


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="quadwalk",
        description="Walk a procedural 3D dog along a path graph: numbered circles on the "
        "ground joined by common internal or external tangents.",
    )
    from quadwalk import __version__

    p.add_argument("--version", action="version", version=f"quadwalk {__version__}")
    sub = p.add_subparsers(dest="command", required=True)
    limits = argparse.ArgumentParser(add_help=False)
    lg = limits.add_argument_group("work budget (refuse bigger jobs before starting them)")
    lg.add_argument(
        "--max-frames",
        type=_option(parse_frames),
        metavar="N",
        help="frames of one walk or animation file (default $QUADWALK_MAX_FRAMES or 1e6: "
        "4.6 h at 60 fps)",
    )
    lg.add_argument(
        "--max-memory",
        type=_option(parse_memory),
        metavar="SIZE",
        help="estimated peak memory, e.g. 2G, 500M (default $QUADWALK_MAX_MEMORY or 2G)",
    )

    d = sub.add_parser("demo", help="run the main job on the bundled Fig. 2 path graph")
    d.add_argument(
        "--out",
        default="quadwalk-demo",
        type=FilePath,
        help="output directory (default ./quadwalk-demo)",
    )
    d.set_defaults(func=cmd_demo)

    w = sub.add_parser(
        "walk", parents=[limits], help="walk the dog along a path graph, write an .npz"
    )
    w.add_argument("file", type=FilePath, help="path graph JSON")
    w.add_argument("-o", "--output", required=True, type=FilePath, metavar="OUT.npz")
    w.add_argument(
        "--speed",
        type=parse_speed,
        default=1.0,
        metavar="V|s:V,...|Ts:V,...",
        help="body speed, m/s (default 1), or a profile of knots linear between them: "
        "arc length (m) : speed, e.g. 0:0.8,20:3, or time (s) : speed, e.g. 0s:0.8,10s:3",
    )
    w.add_argument(
        "--ease-arcs",
        action="store_true",
        help="take arcs too tight for the speed as fast as the dog can, slowing before and "
        "speeding up after them, instead of refusing the path",
    )
    w.add_argument(
        "--gait",
        default="auto",
        choices=["auto", *GAITS],
        help="auto (default: chosen by speed, walk -> trot -> canter -> gallop, with smooth "
        "changes), or one gait throughout",
    )
    w.add_argument(
        "--fps", type=float, default=60.0, help="frames per second, 1..1000 (default 60)"
    )
    w.add_argument("--laps", type=float, default=1.0, help="laps of a closed graph")
    w.add_argument(
        "--size", type=float, default=1.0, help="dog size, 0.05..20 (1 = Labrador, the default)"
    )
    w.add_argument(
        "--start-stop",
        action=argparse.BooleanOptionalAction,
        default=None,
        help="start standing and stop at the end (default: on open paths)",
    )
    w.add_argument(
        "--rig",
        type=FilePath,
        metavar="RIG.glb",
        help="drive this skinned glTF quadruped instead of the default dog; -o OUT.glb "
        "(.gltf, .npz, .bvh) writes it back with one new clip (docs/rigs.md)",
    )
    w.add_argument(
        "--rig-map",
        type=FilePath,
        metavar="MAP.json",
        help='name the rig\'s chains by hand: {"LF": [bones...], "spine": [...], ...}',
    )
    w.set_defaults(func=cmd_walk)

    c = sub.add_parser(
        "check", parents=[limits], help="measure an animation; exit 1 if a hard limit breaks"
    )
    c.add_argument("file", type=FilePath, help="animation .npz")
    c.add_argument("--json", action="store_true", help="machine-readable output")
    c.set_defaults(func=cmd_check)

    q = sub.add_parser("path", help="summarise, plot or sample a path graph file")
    q.add_argument("file", type=FilePath, help="path graph JSON")
    q.add_argument("--json", action="store_true", help="print the segments as JSON")
    q.add_argument("--plot", type=FilePath, metavar="OUT", help="draw the graph (png/svg/pdf)")
    q.add_argument("--samples", type=FilePath, metavar="OUT.csv", help="write samples as CSV")
    q.add_argument("--step", type=float, default=0.01, help="sample spacing, metres")
    q.set_defaults(func=cmd_path)

    r = sub.add_parser(
        "route",
        help="generate a path graph: pose to pose, through waypoints, around obstacles",
    )
    r.add_argument("--start", required=True, metavar="X,Y,HEADING_DEG", help="start pose")
    r.add_argument("--goal", required=True, metavar="X,Y,HEADING_DEG", help="goal pose")
    r.add_argument(
        "--min-radius", required=True, type=float, metavar="R", help="turning radius, metres"
    )
    r.add_argument(
        "--via", action="append", default=[], metavar="X,Y", help="waypoint (repeatable)"
    )
    r.add_argument(
        "--corners",
        action="store_true",
        help="keep the polyline start-via-goal and round each corner with radius R",
    )
    r.add_argument("--obstacles", type=FilePath, metavar="FILE", help="obstacle JSON")
    r.add_argument(
        "--half-width", type=float, default=0.15, help="dog half-width, metres (default 0.15)"
    )
    r.add_argument(
        "--clearance", type=float, default=0.05, help="extra clearance, metres (default 0.05)"
    )
    r.add_argument(
        "--headings", type=int, default=72, help="heading grid per waypoint (default 72: 5°)"
    )
    r.add_argument("-o", "--out", type=FilePath, metavar="OUT.json", help="write the path graph")
    r.add_argument("--plot", type=FilePath, metavar="OUT.png", help="draw the route")
    r.set_defaults(func=cmd_route)

    e = sub.add_parser(
        "export", parents=[limits], help="write an animation as glTF (.glb) or BVH (.bvh)"
    )
    e.add_argument("file", type=FilePath, help="animation .npz (quadwalk walk -o ...)")
    e.add_argument("-o", "--output", required=True, type=FilePath, metavar="OUT.glb|OUT.bvh")
    e.add_argument("--units", choices=["m", "cm"], help="BVH length unit (default m)")
    e.add_argument("--up", choices=["z", "y"], help="BVH up axis (default z, as quadwalk)")
    e.set_defaults(func=cmd_export)

    from quadwalk.render.camera import CAMERAS
    from quadwalk.render.plots import PLOT_KINDS

    v = sub.add_parser(
        "render",
        parents=[limits],
        help="render an animation (or a path graph) to MP4/GIF/PNG",
    )
    v.add_argument("file", type=FilePath, help="animation .npz, or a path graph .json to walk")
    v.add_argument("-o", "--output", required=True, type=FilePath, metavar="OUT.mp4|gif|png")
    v.add_argument("--camera", choices=CAMERAS, default="follow", help="default follow")
    v.add_argument("--size", help="WxH pixels (default 1280x720; a GIF 640x360)")
    v.add_argument("--fps", type=float, help="video frame rate (default 30 MP4, 15 GIF)")
    v.add_argument("--frame", type=int, help="PNG: animation frame (default the middle)")
    v.add_argument(
        "--seconds", type=float, help="video: only the first SECONDS of the walk (default all)"
    )
    v.set_defaults(func=cmd_render)

    pl = sub.add_parser(
        "plot",
        parents=[limits],
        help="plot an animation: path, footprints, gait, lean, stride, stick",
    )
    pl.add_argument("file", type=FilePath, help="animation .npz, or a path graph .json to walk")
    pl.add_argument("--kind", choices=PLOT_KINDS, default="path", help="default path")
    pl.add_argument("-o", "--output", required=True, type=FilePath, metavar="OUT.png|svg|pdf")
    pl.set_defaults(func=cmd_plot)
    ed = sub.add_parser("edit", help="the browser editor: design a path graph, watch the dog walk")
    ed.add_argument("file", nargs="?", type=FilePath, help="path graph JSON to open (default fig2)")
    ed.add_argument("--host", default="127.0.0.1", help="interface to bind (default 127.0.0.1)")
    ed.add_argument("--port", type=int, default=8000, help="TCP port (default 8000; 0: any free)")
    ed.add_argument(
        "--allow-host",
        action="append",
        default=[],
        metavar="NAME",
        help="also answer requests for this Host name (repeatable; '*': any). Only the "
        "loopback names and --host are answered otherwise (DNS rebinding)",
    )
    ed.add_argument(
        "--no-token",
        action="store_true",
        help="serve without the random token the printed URL carries (anyone who can reach "
        "the port may then use the editor)",
    )
    # The server stops itself on SIGTERM (and removes its folder).
    ed.set_defaults(func=cmd_edit, own_signals=True)
    add_batch_parsers(sub, limits)  # batch and crowd

    # --- blender-addon (issue 11) ---
    ba = sub.add_parser(
        "blender-addon",
        help="write the Blender add-on (4.2+): bake a walk onto an armature in Blender",
    )
    ba.add_argument(
        "-o",
        "--output",
        default=FilePath("quadwalk_blender.zip"),
        type=FilePath,
        metavar="OUT.zip",
        help="default quadwalk_blender.zip",
    )
    ba.add_argument(
        "--wheel",
        action="append",
        default=[],
        type=FilePath,
        metavar="FILE.whl",
        help="bundle this wheel (scipy, pygltflib for Blender's Python) in the extension "
        "(repeatable; see docs/rigs.md)",
    )
    ba.set_defaults(func=cmd_blender_addon)
    return p


def _option(parse: Any) -> Any:
    """An argparse type from a parser raising InputError (argparse words the error)."""

    def convert(text: str) -> Any:
        try:
            return parse(text, Name("value", "the value"))
        except InputError as e:
            raise argparse.ArgumentTypeError(str(e)) from None

    return convert


class Terminated(KeyboardInterrupt):
    """SIGTERM, raised in the main thread like Ctrl-C's KeyboardInterrupt, so that
    every ``with`` block unwinds and the atomic writers remove their temporary
    files before the process ends."""


def _on_sigterm(signum: int, frame: Any) -> None:
    # A second SIGTERM while unwinding ends the process at once, as without us.
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    raise Terminated


def negative_values_attached(argv: Sequence[str]) -> list[str]:
    """``--start -2.5,-3,45`` as ``--start=-2.5,-3,45``: argparse takes a value that starts
    with a minus sign and is not a plain number for an option of its own, so negative
    coordinates and knots are attached to the option before them."""
    out: list[str] = []
    for tok in argv:
        value = re.match(r"^-(\d|\.\d)", tok) is not None
        if value and out and out[-1].startswith("--") and "=" not in out[-1]:
            out[-1] = f"{out[-1]}={tok}"
        else:
            out.append(tok)
    return out


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    argv = list(sys.argv[1:] if argv is None else argv)
    if not argv:  # bare `quadwalk`: its help
        parser.print_help()
        return 0
    args = parser.parse_args(negative_values_attached(argv))
    previous = None
    if (
        not getattr(args, "own_signals", False)
        and threading.current_thread() is threading.main_thread()
    ):
        previous = signal.signal(signal.SIGTERM, _on_sigterm)
    try:
        return int(args.func(args))
    except InputError as e:
        print(f"quadwalk: error: {e}", file=sys.stderr)
        return 2
    except Terminated:
        print("quadwalk: terminated", file=sys.stderr)
        return 128 + signal.SIGTERM
    except KeyboardInterrupt:
        print("quadwalk: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:
        # The reader (e.g. `| head`) went away: stop quietly, as Python's
        # documentation recommends, without a second error at exit.
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        return 1
    finally:
        if previous is not None:
            signal.signal(signal.SIGTERM, previous)


if __name__ == "__main__":
    sys.exit(main())
