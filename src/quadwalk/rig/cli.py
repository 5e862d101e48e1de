"""``quadwalk walk FILE --rig RIG.glb [--rig-map MAP.json] -o OUT.glb|.gltf|.npz|.bvh``.

Everything is checked — the output name, the rig, its chains, the path, the
walk for this rig's legs — before anything is written, and the output is
written atomically.
"""

from __future__ import annotations

import argparse

from quadwalk.budget import Budget
from quadwalk.errors import InputError
from quadwalk.path.graph import PathGraph
from quadwalk.util import check_output_file

KINDS = (".glb", ".gltf", ".npz", ".bvh")


def walk_rig(
    args: argparse.Namespace, graph: PathGraph, budget: Budget, names: dict[str, str]
) -> int:
    """Drive ``args.rig`` along ``graph`` (read from ``args.file``); see the module docstring."""
    from quadwalk.rig.chains import find_chains, load_rig_map
    from quadwalk.rig.drive import drive
    from quadwalk.rig.gltf import read_rig

    out = check_output_file(args.output, " or ".join(KINDS))
    kind = out.suffix.lower()
    if kind not in KINDS:
        raise InputError(f"{out}: unknown output type {out.suffix!r} (use {', '.join(KINDS)})")
    if args.size != 1.0:
        raise InputError("--size applies to the default dog; a --rig walks at its own size")
    rig_kind = args.rig.suffix.lower()
    if rig_kind not in (".glb", ".gltf"):
        raise InputError(f"{args.rig}: a rig is a skinned .glb or .gltf file, got {rig_kind!r}")
    if kind in (".glb", ".gltf") and kind != rig_kind:
        raise InputError(f"{out}: a {rig_kind} rig is written back as {rig_kind}")
    rig_map = None if args.rig_map is None else load_rig_map(args.rig_map)
    forward = None if rig_map is None else rig_map.get("forward")
    if forward is not None and not isinstance(forward, str):
        raise InputError(f'{args.rig_map}: forward must be an axis like "z" or "-x"')
    rig = read_rig(args.rig, forward=forward)
    chains = find_chains(rig, rig_map, where=str(args.rig_map))
    motion = drive(
        rig,
        chains,
        graph,
        speed=args.speed,
        gait=args.gait,
        fps=args.fps,
        laps=args.laps,
        start_stop=args.start_stop,
        budget=budget,
        names=names,
        ease_arcs=args.ease_arcs,
    )
    if kind in (".glb", ".gltf"):
        from quadwalk.rig.gltf import write_gltf_clip

        write_gltf_clip(args.rig, motion, out)
    else:
        from quadwalk.rig.convert import motion_to_animation

        anim = motion_to_animation(motion)
        if kind == ".npz":
            from quadwalk.animation import save_animation

            save_animation(anim, out)
        else:
            from quadwalk.export.bvh import export_bvh

            export_bvh(anim, out)
    F = len(motion.time)
    print(
        f"wrote {out}: {rig.source} ({len(rig)} bones, hip height "
        f"{motion.geometry.proportions.hip_height:.3g} m), {F} frames at {args.fps:g} fps, "
        f"{motion.time[-1]:.2f} s"
    )
    legs = ", ".join(
        f"{leg.name} {rig.names[leg.top]}..{rig.names[leg.foot]} ({len(leg.bones) - 1} segments)"
        for leg in chains.legs
    )
    n = {k: len(getattr(chains, k)) for k in ("spine", "neck", "tail")}
    print(f"chains: {legs}; spine {n['spine']}, neck {n['neck']}, tail {n['tail']} bones")
    return 0
