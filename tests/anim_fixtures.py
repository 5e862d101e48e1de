"""A synthetic but nontrivial Animation for the export tests.

It does not depend on the walk generator: the root follows the bundled Fig. 2
path at 1 m/s with the path's heading and a lean into the curves; every other
joint swings sinusoidally about all three axes with its own frequency and
phase (legs mostly about y, the spine and tail about z), so every joint moves
on every frame. ``foot_position`` is the forward kinematics of the paws, as
the real walk's must be.
"""

from __future__ import annotations

from importlib import resources

import numpy as np

from quadwalk.animation import Animation
from quadwalk.body.skeleton import LEGS, dog_skeleton
from quadwalk.body.transforms import matrices_from_axis_angles, quaternions_from_matrices
from quadwalk.path import build_path, parse_path_graph


def fig2_json() -> str:
    """The bundled Fig. 2 path graph as JSON text."""
    return (resources.files("quadwalk") / "examples" / "fig2.json").read_text()


def synthetic_animation(
    n_frames: int = 90, fps: float = 60.0, size: float = 1.0, speed: float = 1.0
) -> Animation:
    """An animation with real motion in every joint, shape (F, J, ...), F = ``n_frames``."""
    sk = dog_skeleton(size)
    J = len(sk)
    path_json = fig2_json()
    path = build_path(parse_path_graph(path_json))
    t = np.arange(n_frames) / fps
    s = speed * t + 0.5
    pts = path.evaluate(s)
    lean = np.arctan(speed**2 * pts.curvature / 9.81)
    phase = 1.6 * t

    rng = np.random.default_rng(7)
    amp = np.zeros((J, 3))
    amp[:, :] = 0.08
    for j, name in enumerate(sk.names):
        if name[:2] in LEGS:
            amp[j] = (0.06, 0.45, 0.05)  # legs swing mostly about y (pitch)
        elif name.startswith(("spine", "tail")):
            amp[j] = (0.05, 0.08, 0.25)  # body and tail bend sideways
    freq = rng.uniform(0.8, 2.5, size=(J, 3))
    ph = rng.uniform(0.0, 2 * np.pi, size=(J, 3))
    ang = amp * np.sin(2 * np.pi * freq * t[:, None, None] + ph)  # (F, J, 3)
    Rx = matrices_from_axis_angles([1.0, 0.0, 0.0], ang[..., 0])
    Ry = matrices_from_axis_angles([0.0, 1.0, 0.0], ang[..., 1])
    Rz = matrices_from_axis_angles([0.0, 0.0, 1.0], ang[..., 2])
    local = Rz @ Ry @ Rx
    # Root: heading about z, then the lean (roll about the body's x).
    local[:, 0] = matrices_from_axis_angles([0.0, 0.0, 1.0], pts.heading) @ (
        matrices_from_axis_angles([1.0, 0.0, 0.0], -lean)
    )
    rot = quaternions_from_matrices(local).astype(np.float32)
    root = np.zeros((n_frames, 3))
    root[:, :2] = pts.position
    root[:, 2] = 0.04 * size + 0.01 * np.sin(2 * np.pi * 2 * t)

    def make(foot: np.ndarray) -> Animation:
        return Animation(
            skeleton=sk,
            fps=float(fps),
            time=t,
            s=s,
            curvature=pts.curvature,
            lean=lean,
            speed=np.full(n_frames, speed),
            phase=phase,
            segment=pts.segment.astype(np.int32),
            segment_labels=tuple(path.labels),
            root_position=root,
            joint_rotation=rot,
            foot_position=foot,
            contact=np.sin(2 * np.pi * (phase[:, None] + np.arange(4) / 4)) > -0.5,
            duty_factor=0.75,
            phase_offsets=np.array([0.25, 0.75, 0.0, 0.5]),
            gait="walk",
            path_json=path_json,
        )

    # The paws' forward kinematics is the foot position, as in a real walk.
    return make(make(np.zeros((n_frames, 4, 3))).paw_position())
