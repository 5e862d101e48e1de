"""Gait stage: gait patterns, the speed profile and gait phase along the path,
the contact schedule, footholds and swing trajectories.

It owns *where and when the feet go*: given a path, a speed profile and a gait
it answers, for every frame, the body's arc length and phase, each foot's
contact flag and its world position — footholds fixed for the whole stance
(zero slide by construction) and smooth swing arcs between them.
"""

from quadwalk.gait.patterns import GAITS, Gait, get_gait, stride_length
from quadwalk.gait.schedule import SpeedProfile, Timeline, speed_profile

__all__ = [
    "GAITS",
    "Gait",
    "SpeedProfile",
    "Timeline",
    "get_gait",
    "speed_profile",
    "stride_length",
]
