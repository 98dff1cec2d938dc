"""The multi-agent side: a PettingZoo ``ParallelEnv`` of the prey against predators that
may be played by policies, on the hex grid and on the robots.

``robotsim.multi.parallel_env(backend="hex", predators=1)``: see :mod:`robotsim.multi.env`.
"""

from robotsim.multi.env import PREY, PredatorPreyEnv, parallel_env, predator_name
from robotsim.multi.hex import HEX_MOVES, MAX_PREDATORS, MultiHexWorld
from robotsim.multi.robots import MultiPhysicsWorld

__all__ = [
    "HEX_MOVES",
    "MAX_PREDATORS",
    "PREY",
    "MultiHexWorld",
    "MultiPhysicsWorld",
    "PredatorPreyEnv",
    "parallel_env",
    "predator_name",
]
