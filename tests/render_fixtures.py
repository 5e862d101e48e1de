"""A synthetic Animation for the render tests: the dog's root runs along the
Fig. 2 path at constant speed, leaning into curves by eq. 5, legs swinging.

It is not a walk (feet skate); it only has to move every joint plausibly so
frames, videos and plots have something to show without the real generator.
"""

from __future__ import annotations

from pathlib import Path as FilePath

import numpy as np

from quadwalk.animation import Animation
from quadwalk.body.skeleton import LEGS, dog_skeleton
from quadwalk.body.transforms import quaternions_from_matrices, rot_x, rot_y, rot_z
from quadwalk.constants import G
from quadwalk.path import build_path, load_path_graph

ROOT = FilePath(__file__).resolve().parents[1]
FIG2 = ROOT / "examples" / "fig2.json"


def synthetic_animation(
    seconds: float = 4.0, fps: float = 30.0, speed: float = 1.0, s_start: float = 0.0
) -> Animation:
    """F = seconds * fps frames along Fig. 2 starting at arc length ``s_start``."""
    graph = load_path_graph(FIG2)
    path = build_path(graph)
    sk = dog_skeleton()
    F = round(seconds * fps)
    t = np.arange(F) / fps
    s = s_start + speed * t
    pts = path.evaluate(s)
    lean = np.arctan(speed**2 * pts.curvature / G)
    period = 0.6
    phase = t / period
    offsets = np.array([0.25, 0.75, 0.0, 0.5])  # LF RF LH RH, lateral sequence
    duty = 0.75

    J = len(sk)
    R = np.broadcast_to(np.eye(3), (F, J, 3, 3)).copy()
    # Root: heading about z, then lean about the forward axis (+ = toward +y).
    R[:, 0] = rot_z(pts.heading) @ rot_x(-lean)
    for k, leg in enumerate(LEGS):
        swing = 0.35 * np.sin(2 * np.pi * (phase + offsets[k]))
        top = sk.leg_joint(leg, "scapula" if leg[1] == "F" else "femur")
        R[:, top] = rot_y(swing)
        mid = sk.leg_joint(leg, "radius" if leg[1] == "F" else "tibia")
        bend = 0.3 * np.clip(np.sin(2 * np.pi * (phase + offsets[k] + 0.25)), 0, None)
        R[:, mid] = rot_y(bend if leg[1] == "F" else -bend)
    for j in range(J):
        if sk.names[j].startswith("tail"):
            R[:, j] = rot_z(0.15 * np.sin(2 * np.pi * phase)) @ rot_y(0.25)
    q = quaternions_from_matrices(R).astype(np.float32)
    root = np.zeros((F, 3))
    root[:, :2] = pts.position
    root[:, 2] = 0.03  # the rest legs are straight and reach below the ground
    contact = ((phase[:, None] + offsets[None, :]) % 1.0) < duty
    anim = Animation(
        skeleton=sk,
        fps=fps,
        time=t,
        s=s,
        curvature=pts.curvature,
        lean=lean,
        speed=np.full(F, speed),
        phase=phase,
        segment=pts.segment.astype(np.int32),
        segment_labels=tuple(path.labels),
        root_position=root,
        joint_rotation=q,
        foot_position=np.zeros((F, 4, 3)),
        contact=contact,
        duty_factor=duty,
        phase_offsets=offsets,
        gait="walk",
        path_json=FIG2.read_text(),
    )
    paws = anim.paw_position()
    object.__setattr__(anim, "foot_position", paws)
    return anim
