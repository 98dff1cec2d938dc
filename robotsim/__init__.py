"""robotsim: a prey robot escaping a predator, on the paper's hex grid and in pymunk physics.

The world side of the project: maps, hex tiles, 7x7 areas, the percept, the worlds
and the Gymnasium env (registered as ``robotsim/PredatorAvoidance-v0``).
"""

from robotsim.jitcache import configure as _configure_jit_cache

_configure_jit_cache()  # before any compiled function is defined (robotsim/jitcache.py)

from gymnasium.envs.registration import register, registry

from robotsim.areas import N_ACTIONS, N_STATES, NEIGHBOURHOOD_SIZE, Category
from robotsim.config import ConfigError
from robotsim.hexgrid import HexGrid, hex_grid
from robotsim.hexworld import HexWorld, WorldConfig, build_world
from robotsim.maps import Map, MapError, builtin_maps, load_map
from robotsim.percept import Percept, Termination

__all__ = [
    "NEIGHBOURHOOD_SIZE",
    "N_ACTIONS",
    "N_STATES",
    "Category",
    "ConfigError",
    "HexGrid",
    "HexWorld",
    "Map",
    "MapError",
    "Percept",
    "Termination",
    "WorldConfig",
    "build_world",
    "builtin_maps",
    "hex_grid",
    "load_map",
]

ENV_ID = "robotsim/PredatorAvoidance-v0"


def _register() -> None:
    if ENV_ID not in registry:
        register(
            id=ENV_ID,
            entry_point="robotsim.env:PredatorAvoidanceEnv",
            vector_entry_point="robotsim.vector_env:make_vector_env",
            max_episode_steps=200,
        )


_register()
