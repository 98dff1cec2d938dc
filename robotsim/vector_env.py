"""The native vector env: ``gymnasium.make_vec("robotsim/PredatorAvoidance-v0", num_envs=N)``.

:class:`HexVectorEnv` runs ``N`` hex-world episodes as the rows of one
:class:`~robotsim.batch.BatchHexWorld`, so a step of all ``N`` sub-envs is one numba
kernel call instead of ``N`` trips through Python and the wrapper stack of
:class:`gymnasium.vector.SyncVectorEnv`. It returns exactly what ``SyncVectorEnv``
over ``N`` ``gymnasium.make(...)`` envs returns for the same seeds and actions
(observations, rewards, terminations, truncations, infos with their ``_key`` masks,
autoreset); ``tests/test_vector_env.py`` compares the two step for step.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import error, spaces
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from robotsim import ENV_ID
from robotsim import areas as A
from robotsim.batch import BatchHexWorld, BatchObservation
from robotsim.hexworld import HexWorld, WorldConfig, start_problem, world_tables
from robotsim.percept import Termination
from robotsim.physics import chipmunk
from robotsim.physics.vector_env import MAX_ENVS as PHYSICS_MAX_ENVS
from robotsim.physics.vector_env import PhysicsVectorEnv
from robotsim.render import render_rgb
from robotsim.vectors import SubEnvSeeds, batched_infos, check_reset_mask, check_settings, seed_list

#: ``info["reason"]`` of each termination code, as the single env's ``Percept.reason.label``.
_LABELS = np.array([Termination(c).label for c in range(len(Termination))], dtype=object)
_INFO_KEYS = ("distance", "fear", "reason", "prey_tile", "predator_tile")
#: Most sub-envs of a hex vector env (a row is ~100 bytes; 2^20 rows are ~100 MB).
MAX_HEX_ENVS = 2**20


class HexVectorEnv(SubEnvSeeds, VectorEnv[dict[str, np.ndarray], np.ndarray, np.ndarray]):  # type: ignore[misc]
    """``num_envs`` copies of the hex-world ``PredatorAvoidanceEnv``, stepped in one kernel.

    **Description**

    The same task as :class:`~robotsim.env.PredatorAvoidanceEnv` with
    ``backend="hex"``: a prey escaping a predator on the paper's hex grid, the fear
    felt as the predator comes closer as reward. Every sub-env is one row of a
    :class:`~robotsim.batch.BatchHexWorld`; the rules, the starts, the observations,
    the rewards and the infos are those of ``gymnasium.make("robotsim/PredatorAvoidance-v0")``
    (the time limit included), bit for bit, so this is a drop-in, much faster
    replacement for ``gymnasium.make_vec(..., vectorization_mode="sync")``.

    **Action Space**

    ``MultiDiscrete([9] * num_envs)``: per sub-env the Moore cell of its prey's area
    to head for (see the single env). ``step`` takes an integer array of shape
    ``(num_envs,)`` (a list works too); another shape or dtype, or a value outside
    0..8 in any row, raises ``ValueError`` before any sub-env moves. Actions of
    sub-envs that are being autoreset are checked but otherwise ignored.

    **Observation Space**

    ``Dict(state=MultiDiscrete([1176] * num_envs), neighbourhood=Box(0, 1, (num_envs, 27), int8))``,
    the single env's ``Dict(state=Discrete(1176), neighbourhood=MultiBinary(27))``
    batched as ``SyncVectorEnv`` batches it: ``obs["state"]`` int64 ``(num_envs,)``,
    ``obs["neighbourhood"]`` int8 ``(num_envs, 27)``; fresh arrays every call.

    **Rewards, Episode End and Infos**

    Per sub-env as in the single env: the fear at the new distance; terminated on
    escape; truncated after ``max_episode_steps`` steps, exactly as Gymnasium's
    ``TimeLimit`` wrapper truncates (both can be true on the same step). Infos are
    batched as ``SyncVectorEnv`` batches them: ``distance``, ``fear`` (float64),
    ``reason`` (object array of labels), ``prey_tile``, ``predator_tile`` (int64),
    each with its boolean mask ``_distance``, ``_fear``, ... of the sub-envs that
    reported it.

    **Autoreset**

    ``metadata["autoreset_mode"]`` is the ``autoreset_mode`` argument, with the
    semantics of ``SyncVectorEnv`` (https://farama.org/Vector-Autoreset-Mode):

    * ``AutoresetMode.NEXT_STEP`` (default): a sub-env that ended on step ``t`` is
      reset by step ``t + 1``, which ignores its action and returns its first
      observation and reset info with reward 0, terminated and truncated false.
    * ``AutoresetMode.SAME_STEP``: it is reset within step ``t``; the observation is
      the new episode's first, and ``infos["final_obs"]`` (object array of the
      single-env observation dicts) and ``infos["final_info"]`` (batched infos)
      hold the last ones, with masks ``_final_obs`` and ``_final_info``.
    * ``AutoresetMode.DISABLED``: nothing is reset; ``reset(options={"reset_mask": m})``
      restarts the sub-envs where ``m`` is true; stepping an ended sub-env raises.

    **Seeding**

    Every sub-env has its own ``np.random.Generator`` (``np_random`` is their tuple),
    used only to draw starts, exactly as the single env's ``HexWorld.reset`` draws
    them. ``reset(seed=s)`` seeds sub-env ``i`` with ``s + i``; a list seeds each
    sub-env with its entry (``None``: keep its generator), as ``SyncVectorEnv`` does.
    Autoresets continue each sub-env's generator.

    **Arguments**

    * ``num_envs``: number of sub-envs (``make_vec`` passes it).
    * ``backend``: only ``"hex"``; anything else raises ``ValueError`` (the physics
      world's native vector env is :class:`robotsim.physics.vector_env.PhysicsVectorEnv`,
      which ``make_vec(..., backend="physics")`` returns).
    * ``map``, ``world``: as for the single env (a built-in map name or TOML path,
      a :class:`~robotsim.hexworld.WorldConfig`; ``world.max_steps`` is ignored:
      the time limit is ``max_episode_steps``).
    * ``action``, ``observation``, ``physics``: only their hex defaults (``"area"``,
      ``"discrete"``, ``None``); anything else raises ``ValueError``.
    * ``render_mode``: ``None`` or ``"rgb_array"`` (``render()`` returns one frame
      per sub-env, as ``SyncVectorEnv`` does).
    * ``max_episode_steps``: the time limit (``make_vec`` passes the registration's
      200 unless given); ``None`` for none.
    * ``autoreset_mode``: an :class:`~gymnasium.vector.AutoresetMode` or its value string.

    ``reset(options=...)`` knows ``reset_mask`` (bool array of shape ``(num_envs,)``:
    reset only those sub-envs, as in ``SyncVectorEnv``), ``start`` (a
    ``(prey, predator)`` tile pair for every reset sub-env, as the single env's
    option, or one pair per sub-env as an array of shape ``(num_envs, 2)``; each must
    be a start the world would draw) and ``check_start`` (``False``: any two free
    tiles).
    """

    metadata: dict[str, Any] = {  # noqa: RUF012
        "render_modes": ["rgb_array"],
        "render_fps": 8,
        "autoreset_mode": AutoresetMode.NEXT_STEP,
    }

    def __init__(
        self,
        num_envs: int = 1,
        backend: str = "hex",
        map: str | None = None,
        world: WorldConfig | None = None,
        render_mode: str | None = None,
        physics: Any = None,
        action: str = "area",
        observation: str = "discrete",
        max_episode_steps: int | None = 200,
        autoreset_mode: AutoresetMode | str = AutoresetMode.NEXT_STEP,
    ) -> None:
        if (
            isinstance(num_envs, bool)
            or not isinstance(num_envs, int | np.integer)
            or not 1 <= num_envs <= MAX_HEX_ENVS
        ):
            raise ValueError(f"num_envs must be an integer in 1..{MAX_HEX_ENVS}, got {num_envs!r}")
        if backend != "hex":
            raise ValueError(
                f"HexVectorEnv supports backend='hex' only, got backend={backend!r}; "
                "gymnasium.make_vec(..., backend='physics') gives the physics world's "
                "(robotsim.physics.vector_env.PhysicsVectorEnv)"
            )
        for name, value, only in (
            ("action", action, "area"),
            ("observation", observation, "discrete"),
        ):
            if value != only:
                raise ValueError(
                    f"HexVectorEnv supports {name}={only!r} only (the hex world's), got {name}={value!r}"
                )
        if physics is not None:
            raise ValueError("HexVectorEnv takes no physics=... (it is the hex world)")
        mode = check_settings(render_mode, self.metadata["render_modes"], max_episode_steps,
                              autoreset_mode)  # fmt: skip

        cfg = world or WorldConfig()
        # As in the single env: time limits belong to max_episode_steps, not the world.
        cfg = dataclasses.replace(cfg, max_steps=0)
        if map is not None:
            cfg = dataclasses.replace(cfg, map=map)
        self.world_config = cfg
        self.num_envs = int(num_envs)
        self.max_episode_steps = None if max_episode_steps is None else int(max_episode_steps)
        self.autoreset_mode = mode
        self.render_mode = render_mode
        # Instance metadata, as SyncVectorEnv: the class dict stays untouched.
        self.metadata = {**type(self).metadata, "autoreset_mode": mode}

        self.single_observation_space = spaces.Dict(
            {
                "state": spaces.Discrete(A.N_STATES),
                "neighbourhood": spaces.MultiBinary(A.NEIGHBOURHOOD_SIZE),
            }
        )
        self.single_action_space = spaces.Discrete(A.N_ACTIONS)
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)

        # Placeholder tiles (the first valid start) until the first reset draws real ones.
        t = self._tables = world_tables(cfg.grid, cfg.start_max_distance, cfg.predator_wins_area)
        prey = int(t.start_prey[0])
        predator = int(np.flatnonzero(t.start_ok[prey])[0])
        self._world = BatchHexWorld(cfg, np.tile([prey, predator], (self.num_envs, 1)))
        self._init_seeds()
        self._autoreset = np.zeros(self.num_envs, dtype=np.bool_)
        """Sub-envs whose episode ended on the last step (reset by the next, NEXT_STEP)."""
        self._never_reset = np.ones(self.num_envs, dtype=np.bool_)
        self._needs_reset = True  # any(_never_reset), kept as a bool for step's fast path

    # -- Gymnasium API -------------------------------------------------------------------------
    def reset(
        self,
        *,
        seed: int | Sequence[int | None] | None = None,
        options: dict[str, Any] | None = None,
    ) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
        """Reset all sub-envs (or those of ``options["reset_mask"]``); see the class docstring."""
        n = self.num_envs
        seeds = seed_list(seed, n)
        opts = dict(options or {})
        mask = opts.pop("reset_mask", None)
        start = opts.pop("start", None)
        check = opts.pop("check_start", True)
        if opts:
            raise ValueError(
                f"unknown reset option {sorted(opts)[0]!r} (known: reset_mask, start, check_start)"
            )
        if not isinstance(check, bool):
            raise ValueError(f"reset option check_start must be True or False, got {check!r}")
        if mask is None:
            rows = np.arange(n)
        else:
            check_reset_mask(mask, n)
            rows = np.flatnonzero(mask)
        self._seed_rows(seeds, rows)
        if start is None:
            self._restart(rows)
        else:
            self._world.restart(rows, self._explicit_starts(start, rows, check))
        self._autoreset[rows] = False
        self._never_reset[rows] = False
        self._needs_reset = bool(self._never_reset.any())
        o = self._world.observe()
        return self._obs(o), self._infos(o, None if mask is None else mask.copy())

    def step(
        self, actions: Any
    ) -> tuple[dict[str, np.ndarray], np.ndarray, np.ndarray, np.ndarray, dict[str, Any]]:
        """Step every sub-env (autoresetting the ended ones as ``autoreset_mode`` says)."""
        if self._needs_reset:
            raise error.ResetNeeded(
                f"call reset() before step(): sub-envs {np.flatnonzero(self._never_reset).tolist()} "
                "were never reset"
            )
        a = self._check_actions(actions)
        world = self._world
        mode = self.autoreset_mode
        ended = self._autoreset
        rows = starts = None
        if ended.any():
            if mode is AutoresetMode.NEXT_STEP:
                # Those sub-envs are reset instead of stepped (their actions are ignored).
                rows = np.flatnonzero(ended)
                starts = self._draw_starts(rows)
            elif mode is AutoresetMode.DISABLED:
                raise RuntimeError(
                    f"sub-envs {np.flatnonzero(ended).tolist()} have ended and autoreset is "
                    "disabled; reset them first with reset(options={'reset_mask': ...})"
                )
        reward, o = world.advance(a, rows, starts, validate=False)
        reward = reward.copy()  # the world's buffer: the next step overwrites it
        terminated = world.reason != 0  # the world has no step limit: non-zero is an escape
        if self.max_episode_steps is None:
            truncated = np.zeros(self.num_envs, dtype=np.bool_)
        else:
            truncated = world.steps >= self.max_episode_steps  # as TimeLimit: elapsed >= limit
        done = terminated | truncated
        if mode is AutoresetMode.SAME_STEP and done.any():
            rows = np.flatnonzero(done)
            final_obs = np.full(self.num_envs, None, dtype=object)
            for i in rows.tolist():
                final_obs[i] = {
                    "state": o.state[i],  # an np.int64, as the single env's
                    "neighbourhood": o.neighbourhood[i].copy(),
                }
            final_info = self._infos(o, done)
            self._restart(rows)
            o = world.observe()
            infos = {
                "final_obs": final_obs,
                "_final_obs": done.copy(),
                "final_info": final_info,
                "_final_info": done.copy(),
                **self._infos(o, None),
            }
            self._autoreset = np.zeros(self.num_envs, dtype=np.bool_)
        else:
            infos = self._infos(o, None)
            self._autoreset = done
        return self._obs(o), reward, terminated, truncated, infos

    def render(self) -> tuple[np.ndarray, ...] | None:
        """One ``rgb_array`` frame per sub-env (``None`` without a render mode)."""
        if self.render_mode is None:
            return None

        w = self._world
        o = w.observe()
        frames = []
        for i in range(self.num_envs):
            # A HexWorld standing where row i stands: what the single env would render.
            view = HexWorld(self.world_config, np.random.default_rng(0))
            view.prey, view.predator = int(w.prey[i]), int(w.predator[i])
            view.steps, view.reason = int(w.steps[i]), Termination(int(w.reason[i]))
            view.percept = view.tables.percept(
                view.prey,
                view.predator,
                float(o.fear[i]),
                float(o.distance[i]),
                view.reason,
                view.steps,
            )
            frames.append(render_rgb(view))
        return tuple(frames)

    @property
    def world(self) -> BatchHexWorld:
        """The batch world holding every sub-env as a row (read it, don't step it)."""
        return self._world

    # -- helpers -------------------------------------------------------------------------------
    def _draw_starts(self, rows: np.ndarray) -> np.ndarray:
        """New random starts for ``rows``, each from its sub-env's generator."""
        draw = self._world.draw_start
        return np.array([draw(self._rng(i)) for i in rows.tolist()], dtype=np.int64)

    def _restart(self, rows: np.ndarray) -> None:
        self._world.restart(rows, self._draw_starts(rows), validate=False)

    def _explicit_starts(self, start: Any, rows: np.ndarray, check: bool = True) -> np.ndarray:
        """``options["start"]`` as one (prey, predator) pair per reset row (``check``: each
        a start the single env would draw, see :func:`~robotsim.hexworld.start_problem`)."""
        s = np.asarray(start)
        if not np.issubdtype(s.dtype, np.integer) or s.shape not in ((2,), (self.num_envs, 2)):
            raise ValueError(
                f"reset option start must be a (prey, predator) pair of tiles or an integer "
                f"array of shape ({self.num_envs}, 2), got {s.dtype} {s.shape}"
            )
        pairs = np.broadcast_to(s, (self.num_envs, 2))[rows].astype(np.int64)
        cfg = self.world_config
        for prey, predator in pairs.tolist():
            where = f"reset option start ({prey}, {predator})"
            why = start_problem(cfg.grid, self._tables, cfg.start_max_distance, (prey, predator), True)
            if why is not None:  # no option places robots there
                raise ValueError(f"{where}: {why}")
            if check and (why := start_problem(cfg.grid, self._tables, cfg.start_max_distance, (prey, predator))):
                raise ValueError(
                    f"{where}: not a start this world draws: {why} "
                    "(options={'check_start': False} places the robots there anyway)"
                )
        return pairs

    def _check_actions(self, actions: Any) -> np.ndarray:
        a = actions if isinstance(actions, np.ndarray) else np.asarray(actions)
        if a.shape != (self.num_envs,) or a.dtype.kind not in "iu":
            raise ValueError(
                f"actions must be an integer array of shape ({self.num_envs},) with values "
                f"in 0..8 (one Moore cell per sub-env), got {a.dtype} {a.shape}"
            )
        return a  # the range 0..8 is checked by the kernel, before anything moves

    @staticmethod
    def _obs(o: BatchObservation) -> dict[str, np.ndarray]:
        return {"state": o.state, "neighbourhood": o.neighbourhood}

    def _infos(self, o: BatchObservation, mask: np.ndarray | None) -> dict[str, Any]:
        """The infos as ``SyncVectorEnv`` batches them: one array and one mask per key.

        ``mask``: the sub-envs that report (``None``: all); elsewhere the arrays hold
        what SyncVectorEnv leaves there (0, or ``None`` for the labels).
        """
        w = self._world
        values = (o.distance, o.fear, _LABELS[w.reason], w.prey.copy(), w.predator.copy())
        return batched_infos(dict(zip(_INFO_KEYS, values, strict=True)), mask, self.num_envs)


__all__ = ["HexVectorEnv", "make_vector_env"]


def make_vector_env(num_envs: int = 1, backend: str = "hex", **kwargs: Any) -> VectorEnv:
    """The registered ``vector_entry_point``: :class:`HexVectorEnv` for the hex world,
    :class:`robotsim.physics.vector_env.PhysicsVectorEnv` for ``backend="physics"``
    (both native: all sub-envs stepped in one compiled call)."""
    if backend not in ("hex", "physics"):
        raise ValueError(f"unknown backend {backend!r}; choose one of hex, physics")
    if backend == "physics":
        if chipmunk.AVAILABLE:
            return PhysicsVectorEnv(num_envs=num_envs, **kwargs)
        # no direct Chipmunk calls on this platform: single envs, one after the other
        if isinstance(num_envs, bool) or not isinstance(num_envs, int | np.integer) or not (
            1 <= num_envs <= PHYSICS_MAX_ENVS
        ):
            raise ValueError(f"num_envs must be an integer in 1..{PHYSICS_MAX_ENVS}, got {num_envs!r}")
        autoreset = kwargs.pop("autoreset_mode", AutoresetMode.NEXT_STEP)
        return gym.vector.SyncVectorEnv(
            [lambda: gym.make(ENV_ID, backend="physics", **kwargs) for _ in range(int(num_envs))],
            autoreset_mode=autoreset,
        )
    return HexVectorEnv(num_envs=num_envs, backend=backend, **kwargs)
