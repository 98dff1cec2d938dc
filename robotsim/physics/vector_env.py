"""The native physics vector env: ``gymnasium.make_vec(..., backend="physics")``.

:class:`PhysicsVectorEnv` runs ``N`` physics-world episodes, each its own Chipmunk
space, as the rows of one :class:`~robotsim.physics.batch.PhysicsBatch`: a step of all
``N`` sub-envs is one compiled call (the rows spread over the CPU's cores) instead of
``N`` trips through Python, the env and Gymnasium's wrapper stack. It returns exactly
what :class:`gymnasium.vector.SyncVectorEnv` over ``N`` ``gymnasium.make(...,
backend="physics", ...)`` envs returns for the same seeds and actions (observations,
rewards, terminations, truncations, infos with their ``_key`` masks, autoreset);
``tests/test_physics_vector_env.py`` compares the two step for step, noise and faults on.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numba
import numpy as np
from gymnasium import error
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from robotsim import areas as A
from robotsim.env import PredatorAvoidanceEnv
from robotsim.percept import Termination
from robotsim.physics import kernel as K
from robotsim.physics.batch import PhysicsBatch
from robotsim.render import render_rgb
from robotsim.vectors import SubEnvSeeds, batched_infos, check_reset_mask, check_settings, seed_list

#: ``info["reason"]`` of each termination code, as the single env's ``Percept.reason.label``.
_LABELS = np.array([Termination(c).label for c in range(len(Termination))], dtype=object)
#: The most sub-envs one vector env holds (each is a Chipmunk space and two robots).
MAX_ENVS = 65536


class PhysicsVectorEnv(SubEnvSeeds, VectorEnv[Any, np.ndarray, np.ndarray]):  # type: ignore[misc]
    """``num_envs`` copies of the physics-world ``PredatorAvoidanceEnv``, stepped in one call.

    **Description**

    The task of :class:`~robotsim.env.PredatorAvoidanceEnv` with ``backend="physics"``:
    a prey robot escaping a predator robot, the fear felt as the predator comes closer
    as reward. Every sub-env is a world of a :class:`~robotsim.physics.batch.PhysicsBatch`;
    the rules, starts, observations, rewards, infos and random draws are those of
    ``gymnasium.make("robotsim/PredatorAvoidance-v0", backend="physics", ...)`` with the
    same arguments (its time limit included), bit for bit: a drop-in, much faster
    replacement for ``gymnasium.make_vec(..., vectorization_mode="sync")``.

    **Spaces**

    The single env's, batched as ``SyncVectorEnv`` batches them: area actions
    ``MultiDiscrete([9] * num_envs)`` (an integer array of shape ``(num_envs,)``), wheel
    actions ``Box(-1, 1, (num_envs, 2), float32)`` (real numbers, clipped to -1..1 as
    the single env clips them); observations ``Dict(state, neighbourhood[, pose])`` of
    ``(num_envs,)`` int64, ``(num_envs, 27)`` int8 and ``(num_envs, 6)`` float64, or the
    ``vector`` observation as float32 ``(num_envs, 6 + 27 + beams)``; fresh arrays every
    call. A batch of the wrong shape or dtype, a NaN or infinite wheel speed, or an area
    action outside 0..8 raises ``ValueError`` before any sub-env moves.

    **Rewards, episode end, infos, autoreset, seeding**

    As :class:`robotsim.vector_env.HexVectorEnv` (see there): the fear per step;
    terminated on escape, truncated after ``max_episode_steps`` steps; infos
    ``distance``, ``fear``, ``reason``, ``prey_tile``, ``predator_tile``,
    ``contact_time``, ``touch_time`` (and ``episode_draws``, ``active_faults`` where the
    config draws or schedules them), each with its ``_key`` mask; the three
    :class:`~gymnasium.vector.AutoresetMode` s; ``reset(seed=s)`` seeds sub-env ``i``
    with ``s + i`` (a list: one seed each). Reset options: ``reset_mask``, ``start``
    (one ``(prey, predator)`` tile pair, or one per sub-env as ``(num_envs, 2)``) and
    ``check_start``.

    **Arguments**

    ``num_envs`` (1..65536), ``threads`` (below), and those of the single env with
    ``backend="physics"``:
    ``map``, ``world``, ``physics``, ``action``, ``observation``, ``hold_time``,
    ``render_mode`` (``None`` or ``"rgb_array"``: ``render()`` returns one frame per
    sub-env), ``max_episode_steps`` (``make_vec`` passes the registration's 200 unless
    given; ``None`` for none) and ``autoreset_mode``.

    **Threads**

    ``threads`` (default 1): how many of numba's threads step the rows (``None``: as many
    as ``numba.get_num_threads()`` says). The numbers do not depend on it. One thread is
    the default because it is never slow: numba's OpenMP threads wait for work by
    spinning, so on a machine that is busy with other work, or beside torch training in
    the same process, more threads can be several times slower than one; with
    ``OMP_WAIT_POLICY=PASSIVE`` in the environment (set before the process starts) they
    wait without spinning, and on an idle machine 2 threads gave 1.5x one
    (``docs/benchmarks.md``).
    """

    metadata: dict[str, Any] = {  # noqa: RUF012
        "render_modes": ["rgb_array"],
        "render_fps": 8,
        "autoreset_mode": AutoresetMode.NEXT_STEP,
    }

    def __init__(
        self,
        num_envs: int = 1,
        backend: str = "physics",
        map: str | None = None,
        world: Any = None,
        render_mode: str | None = None,
        physics: Any = None,
        action: str = "area",
        observation: str = "discrete",
        hold_time: float | None = None,
        max_episode_steps: int | None = 200,
        autoreset_mode: AutoresetMode | str = AutoresetMode.NEXT_STEP,
        threads: int | None = 1,
    ) -> None:
        if isinstance(num_envs, bool) or not isinstance(num_envs, int | np.integer) or not 1 <= num_envs <= MAX_ENVS:
            raise ValueError(f"num_envs must be an integer in 1..{MAX_ENVS}, got {num_envs!r}")
        most = int(numba.config.NUMBA_NUM_THREADS)  # type: ignore[attr-defined]
        if threads is not None and (
            isinstance(threads, bool) or not isinstance(threads, int | np.integer) or not 1 <= threads <= most
        ):
            raise ValueError(
                f"threads must be an integer in 1..{most} (numba's threads) or None, got {threads!r}"
            )
        if backend != "physics":
            raise ValueError(
                f"PhysicsVectorEnv is the physics world's; got backend={backend!r} "
                "(the hex world's native vector env is robotsim.vector_env.HexVectorEnv)"
            )
        mode = check_settings(render_mode, self.metadata["render_modes"], max_episode_steps,
                              autoreset_mode)  # fmt: skip
        # The single env checks every other argument, in its own words, and defines the spaces.
        single = PredatorAvoidanceEnv(
            backend="physics", map=map, world=world, physics=physics, action=action,
            observation=observation, hold_time=hold_time,
        )  # fmt: skip
        self._single = single
        self.world_config = single.world_config
        self.physics_config = single.physics_config
        self.action_mode, self.observation_mode = action, observation
        self.hold_ticks = single.hold_ticks
        self.num_envs = int(num_envs)
        self.max_episode_steps = None if max_episode_steps is None else int(max_episode_steps)
        self.autoreset_mode = mode
        self.render_mode = render_mode
        self.metadata = {**type(self).metadata, "autoreset_mode": mode}
        self.single_observation_space = single.observation_space
        self.single_action_space = single.action_space
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)

        self._init_seeds()
        # The worlds get their generators at their first reset (placeholders until then).
        self._batch = PhysicsBatch(
            self.world_config, self.physics_config,
            [np.random.default_rng(0) for _ in range(self.num_envs)], observation,
            threads=threads,
        )  # fmt: skip
        self._closed = False
        self._all = np.arange(self.num_envs)
        self._autoreset = np.zeros(self.num_envs, dtype=np.bool_)
        self._never_reset = np.ones(self.num_envs, dtype=np.bool_)
        self._needs_reset = True
        ph = self.physics_config
        self._extras = bool(ph.disturbed or ph.faults)  # episode_draws / active_faults infos
        self._wheel_limit = ph.prey.max_wheel_speed

    # -- Gymnasium API -------------------------------------------------------------------------
    def reset(
        self,
        *,
        seed: int | Sequence[int | None] | None = None,
        options: dict[str, Any] | None = None,
    ) -> tuple[Any, dict[str, Any]]:
        """Reset all sub-envs (or those of ``options["reset_mask"]``); see the class docstring."""
        if self._closed:
            raise RuntimeError("the vector env is closed; make a new one")
        seeds = seed_list(seed, self.num_envs)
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
            rows = self._all
        else:
            check_reset_mask(mask, self.num_envs)
            rows = np.flatnonzero(mask)
        starts = None if start is None else self._explicit_starts(start, rows, check)
        self._seed_rows(seeds, rows)
        for j, i in enumerate(rows.tolist()):
            self._reset_row(i, None if starts is None else (int(starts[j, 0]), int(starts[j, 1])))
        self._batch.observe(rows)
        self._autoreset[rows] = False
        self._never_reset[rows] = False
        self._needs_reset = bool(self._never_reset.any())
        return self._obs(), self._infos(None if mask is None else mask.copy())

    def step(self, actions: Any) -> tuple[Any, np.ndarray, np.ndarray, np.ndarray, dict[str, Any]]:
        """Step every sub-env (autoresetting the ended ones as ``autoreset_mode`` says)."""
        if self._closed:
            raise RuntimeError("the vector env is closed; make a new one")
        if self._needs_reset:
            raise error.ResetNeeded(
                f"call reset() before step(): sub-envs {np.flatnonzero(self._never_reset).tolist()} "
                "were never reset"
            )
        area, wheels = self._check_actions(actions)
        batch, mode, n = self._batch, self.autoreset_mode, self.num_envs
        ended = self._autoreset
        if ended.any() and mode is AutoresetMode.DISABLED:
            raise RuntimeError(
                f"sub-envs {np.flatnonzero(ended).tolist()} have ended and autoreset is "
                "disabled; reset them first with reset(options={'reset_mask': ...})"
            )
        rows = self._all
        restarted = np.zeros(n, dtype=np.bool_)
        if ended.any():  # NEXT_STEP: those sub-envs are reset instead of stepped
            restarted = ended.copy()
            rows = np.flatnonzero(~ended)
            for i in np.flatnonzero(ended).tolist():
                self._reset_row(i, None)
            batch.observe(np.flatnonzero(ended))
        if len(rows):
            batch.step(rows, area, wheels, self.hold_ticks)
        meta = batch.arrays["meta"]
        seen = batch.arrays["seen"]
        reward = np.where(restarted, 0.0, seen[:, K.S_REWARD])
        terminated = (meta[:, K.M_REASON] != 0) & ~restarted
        if self.max_episode_steps is None:
            truncated = np.zeros(n, dtype=np.bool_)
        else:  # as TimeLimit: elapsed >= limit
            truncated = (meta[:, K.M_STEPS] >= self.max_episode_steps) & ~restarted
        done = terminated | truncated
        if mode is AutoresetMode.SAME_STEP and done.any():
            ends = np.flatnonzero(done)
            final_obs = np.full(n, None, dtype=object)
            obs = self._obs()
            for i in ends.tolist():
                final_obs[i] = self._single_obs(obs, i)
            final_info = self._infos(done)
            for i in ends.tolist():
                self._reset_row(i, None)
            batch.observe(ends)
            infos = {
                "final_obs": final_obs,
                "_final_obs": done.copy(),
                "final_info": final_info,
                "_final_info": done.copy(),
                **self._infos(None),
            }
            self._autoreset = np.zeros(n, dtype=np.bool_)
        else:
            infos = self._infos(None)
            self._autoreset = done
        return self._obs(), reward, terminated, truncated, infos

    def render(self) -> tuple[np.ndarray, ...] | None:
        """One ``rgb_array`` frame per sub-env (``None`` without a render mode)."""
        if self.render_mode is None:
            return None
        if self._needs_reset:
            raise error.ResetNeeded(
                "Cannot call render() before reset(): sub-envs "
                f"{np.flatnonzero(self._never_reset).tolist()} were never reset"
            )
        return tuple(render_rgb(w) for w in self._batch.worlds)

    def close_extras(self, **kwargs: Any) -> None:
        """Mark the env closed (a later step raises)."""
        self._closed = True

    @property
    def worlds(self) -> list[Any]:
        """The sub-envs' :class:`~robotsim.physics.world.PhysicsWorld` s (read them, don't step them)."""
        return self._batch.worlds

    # -- helpers -------------------------------------------------------------------------------
    def _reset_row(self, i: int, start: tuple[int, int] | None) -> None:
        """Sub-env ``i``'s reset, as the single env's: its world draws from its generator."""
        w = self._batch.worlds[i]
        w.rng = self._rng(i)
        self._batch.reset(i, start)

    def _explicit_starts(self, start: Any, rows: np.ndarray, check: bool) -> np.ndarray:
        s = np.asarray(start)
        if not np.issubdtype(s.dtype, np.integer) or s.shape not in ((2,), (self.num_envs, 2)):
            raise ValueError(
                f"reset option start must be a (prey, predator) pair of tiles or an integer "
                f"array of shape ({self.num_envs}, 2), got {s.dtype} {s.shape}"
            )
        pairs = np.broadcast_to(s, (self.num_envs, 2))[rows].astype(np.int64)
        w = self._batch.worlds[0]
        for prey, predator in pairs.tolist():
            where = f"reset option start ({prey}, {predator})"
            if (why := w.start_problem((prey, predator), placement_only=True)) is not None:
                raise ValueError(f"{where}: {why}")
            if check and (why := w.start_problem((prey, predator))) is not None:
                raise ValueError(
                    f"{where}: not a start this world draws: {why} "
                    "(options={'check_start': False} places the robots there anyway)"
                )
        return pairs

    def _check_actions(self, actions: Any) -> tuple[np.ndarray | None, np.ndarray | None]:
        a = actions if isinstance(actions, np.ndarray) else np.asarray(actions)
        n = self.num_envs
        if self.action_mode == "area":
            if a.shape != (n,) or a.dtype.kind not in "iu":
                raise ValueError(
                    f"actions must be an integer array of shape ({n},) with values in 0..8 "
                    f"(one Moore cell per sub-env), got {a.dtype} {a.shape}"
                )
            bad = np.flatnonzero((a < 0) | (a >= A.N_ACTIONS))
            if len(bad):
                raise ValueError(
                    f"actions must be in 0..8, got {int(a[bad[0]])} for sub-env {int(bad[0])}"
                )
            return a.astype(np.int64), None
        if a.shape != (n, 2) or a.dtype.kind not in "fiu":
            raise ValueError(
                f"wheel actions must be a real array of shape ({n}, 2) (left, right, -1..1 of "
                f"the wheel-speed limit), got {a.dtype} {a.shape}"
            )
        w = a.astype(np.float64)
        if not np.isfinite(w).all():
            i = int(np.flatnonzero(~np.isfinite(w).all(axis=1))[0])
            raise ValueError(f"wheel actions must be finite, got {w[i].tolist()} for sub-env {i}")
        return None, np.clip(w, -1.0, 1.0) * self._wheel_limit

    def _obs(self) -> Any:
        state, nbh, vec, pose = self._batch.outputs()
        if self.observation_mode == "vector":
            return vec.copy()
        out = {"state": state.copy(), "neighbourhood": nbh.copy()}
        if self.observation_mode == "pose":
            out["pose"] = pose.copy()
        return out

    def _single_obs(self, obs: Any, i: int) -> Any:
        """Sub-env ``i``'s observation as the single env gives it (for ``final_obs``)."""
        if self.observation_mode == "vector":
            return obs[i].copy()
        return {k: (v[i] if k == "state" else v[i].copy()) for k, v in obs.items()}

    def _infos(self, mask: np.ndarray | None) -> dict[str, Any]:
        """The infos as ``SyncVectorEnv`` batches them: one array and one mask per key."""
        b = self._batch
        meta, seen, acc = b.arrays["meta"], b.arrays["seen"], b.arrays["acc"]
        values = {
            "distance": seen[:, K.S_DISTANCE].copy(),
            "fear": seen[:, K.S_REWARD].copy(),
            "reason": _LABELS[meta[:, K.M_REASON]],
            "prey_tile": meta[:, K.M_PREY_TILE].copy(),
            "predator_tile": meta[:, K.M_PRED_TILE].copy(),
            "contact_time": acc[:, K.ACC_CONTACT].copy(),
            "touch_time": acc[:, K.ACC_TOUCH].copy(),
        }
        infos = batched_infos(values, mask, self.num_envs)
        if self._extras:  # what each episode drew, the faults acting now: as SyncVectorEnv adds them
            rows = range(self.num_envs) if mask is None else np.flatnonzero(mask).tolist()
            for i in rows:
                w = b.worlds[i]
                extra: dict[str, Any] = {}
                if w.episode_draws:
                    extra["episode_draws"] = dict(w.episode_draws)
                if w.physics.faults:
                    extra["active_faults"] = w.active_faults()
                infos = self._add_info(infos, extra, i)
        return infos


__all__ = ["MAX_ENVS", "PhysicsVectorEnv"]
