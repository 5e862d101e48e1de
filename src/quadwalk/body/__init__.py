"""Body stage: the dog's skeleton and proportions, rotations on arrays, leg
inverse kinematics and the torso (lean, bob, spine, head and tail).

It owns everything about the dog's shape and how its joints turn: given world
foot targets and a body path it answers every joint's rotation. It knows
nothing of path graphs or gaits beyond the arrays it is handed.
"""

from quadwalk.body.skeleton import LEGS, Skeleton, dog_skeleton

__all__ = ["LEGS", "Skeleton", "dog_skeleton"]
