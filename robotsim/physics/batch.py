"""PhysicsBatch: many physics worlds, each its own Chipmunk space, stepped in one call.

The worlds are ordinary :class:`~robotsim.physics.world.PhysicsWorld` objects (a reset
builds a row's space and robots and draws its start in Python, once per episode); what
a step changes lives in their :class:`~robotsim.physics.kernel.KernelState`, and the
batch holds those arrays stacked, one row per world, with each world's state a view of
its row. :meth:`PhysicsBatch.step` then runs :func:`robotsim.physics.step.advance_all`:
every row's step (the control periods, the physics, the percept) and observation in
one compiled call, the rows spread over the CPU's cores. A row's numbers are those of
its world stepped alone (``PhysicsWorld.step`` / ``step_wheels``), bit for bit, for
any number of threads: the rows share nothing. The native physics vector env
(:class:`robotsim.physics.vector_env.PhysicsVectorEnv`) is built on it.
"""

from __future__ import annotations

from typing import Any

import numba
import numpy as np

from robotsim import areas as A
from robotsim.hexworld import WorldConfig
from robotsim.interrupts import critical
from robotsim.physics import kernel as K
from robotsim.physics import step as S
from robotsim.physics.config import PhysicsConfig
from robotsim.physics.world import PhysicsWorld


class PhysicsBatch:
    """``len(rngs)`` worlds of one config, stepped together (see the module docstring).

    ``rngs``: each world's generator of starts (its noise generator is its child, as
    for a lone world). ``observation``: what :meth:`step` and :meth:`observe` compute
    besides the percept: ``"discrete"`` (the state index and neighbourhood bits),
    ``"pose"`` or ``"vector"`` (the Gymnasium env's observations). ``threads``: how many
    of numba's threads step the rows (see
    :class:`~robotsim.physics.vector_env.PhysicsVectorEnv`).
    """

    def __init__(
        self,
        config: WorldConfig,
        physics: PhysicsConfig,
        rngs: list[np.random.Generator],
        observation: str = "discrete",
        threads: int | None = 1,
    ) -> None:
        self.threads = threads
        """numba threads stepping the rows (``None``: ``numba.get_num_threads()``)."""
        if not rngs:
            raise ValueError("a PhysicsBatch needs at least one world")
        self.worlds = [PhysicsWorld(config, physics, rng) for rng in rngs]
        if self.worlds[0].python_loop:
            raise RuntimeError(
                "PhysicsBatch needs Chipmunk's direct calls, which this platform does not "
                "have (robotsim.physics.chipmunk.AVAILABLE is False)"
            )
        self.kind = {"discrete": S.OBS_DISCRETE, "pose": S.OBS_POSE, "vector": S.OBS_VECTOR}[observation]
        self._stack()

    def _stack(self) -> None:
        """Stack the worlds' state arrays and make each world's state a view of its row."""
        n = len(self.worlds)
        self.arrays = {f: np.stack([getattr(w.state, f) for w in self.worlds]) for f in K.STATE_FIELDS}
        for i, w in enumerate(self.worlds):
            for f in K.STATE_FIELDS:
                setattr(w.state, f, self.arrays[f][i])
        self.handles = np.zeros((n, 5), dtype=np.uintp)
        self.params = numba.typed.List()
        self.rngs = numba.typed.List()
        self.live = np.zeros(n, dtype=np.bool_)
        """Rows that have been reset at least once (only those can step)."""
        self.maps, self.rules = self.worlds[0].compiled_tables
        m = self.maps
        self._out = (
            np.zeros(n, dtype=np.int64),
            np.zeros((n, A.NEIGHBOURHOOD_SIZE), dtype=np.int8),
            np.zeros((n, len(m.lo) if self.kind == S.OBS_VECTOR else 0), dtype=np.float32),
            np.zeros((n, 6 if self.kind == S.OBS_POSE else 0)),
            np.zeros((n, len(m.beams))),
        )
        self._commands = np.zeros((n, 2))
        self._actions = np.zeros(n, dtype=np.int64)

    def __len__(self) -> int:
        return len(self.worlds)

    # Pickled as its worlds (each pickles its own state); the stacking is redone.
    def __getstate__(self) -> dict[str, Any]:
        return {"worlds": self.worlds, "kind": self.kind, "live": self.live, "threads": self.threads}

    def __setstate__(self, state: dict[str, Any]) -> None:
        self.worlds, self.kind = state["worlds"], state["kind"]
        self.threads = state.get("threads", 1)
        self._stack()
        for i in np.flatnonzero(state["live"]).tolist():
            self._adopt(i)

    def _adopt(self, i: int) -> None:
        """Take row ``i``'s episode from its world after a reset (bodies, parameters,
        generators); the state arrays are its row already."""
        w = self.worlds[i]
        st = w.state
        for f in K.STATE_FIELDS:  # a reset writes in place; anything rebound is copied back
            row = self.arrays[f][i]
            if getattr(st, f) is not row:
                row[...] = getattr(st, f)
                setattr(st, f, row)
        self.handles[i] = w.kernel_handles
        params = w.kernel_params
        if len(self.params) < len(self.worlds):  # the first resets fill the lists in order
            while len(self.params) <= i:
                self.params.append(params)
                self.rngs.append(w.noise_rng)
                self.rngs.append(w.fault_rng)
        self.params[i] = params
        self.rngs[2 * i] = w.noise_rng
        self.rngs[2 * i + 1] = w.fault_rng
        self.live[i] = True

    def reset(self, i: int, start: tuple[int, int] | None = None) -> None:
        """Start a new episode in row ``i`` (its world's
        :meth:`~robotsim.physics.world.PhysicsWorld.reset`)."""
        self.worlds[i].reset(start)
        self._adopt(i)

    def outputs(self) -> tuple[np.ndarray, ...]:
        """The observation buffers (state, neighbourhood, vector, pose; one row per
        world), overwritten by every :meth:`step` and :meth:`observe`."""
        return self._out[:4]

    def observe(self, rows: np.ndarray) -> None:
        """Compute the observations of ``rows`` (e.g. after their reset) into :meth:`outputs`."""
        self._call(rows, False, 0)

    def step(
        self, rows: np.ndarray, actions: np.ndarray | None = None,
        commands: np.ndarray | None = None, ticks: int = 1,
    ) -> None:  # fmt: skip
        """Step ``rows`` (each live and running): by area ``actions`` (int64, one per world,
        0..8), or with ``commands`` (float64 ``(n, 2)`` wheel speeds, rad/s) held for
        ``ticks`` control periods; then compute their observations. Arguments are not
        checked here (the vector env checks them)."""
        if actions is not None:
            a = actions
        else:
            a = np.full(len(self.worlds), -1, dtype=np.int64)
            assert commands is not None
            self._commands[:] = commands
        self._call(rows, True, ticks, a)

    def _call(self, rows: np.ndarray, stepping: bool, ticks: int, actions: Any = None) -> None:
        threads = numba.get_num_threads() if self.threads is None else self.threads
        if len(rows) < 2 or threads < 2:  # the serial loop (a parallel launch costs more)
            self._run(S.advance_rows, rows, stepping, ticks, actions)
            return
        before = numba.get_num_threads()
        numba.set_num_threads(threads)
        try:
            self._run(S.advance_all, rows, stepping, ticks, actions)
        finally:
            numba.set_num_threads(before)

    def _run(self, run: Any, rows: np.ndarray, stepping: bool, ticks: int, actions: Any) -> None:
        arr = self.arrays
        with critical:  # an interrupt waits until the kernel (and its loading) is done
            run(
                self.handles, S.FUNCTIONS, self.params, *(arr[f] for f in K.STATE_FIELDS),
                self.rngs, self.maps, self.rules, self._actions if actions is None else actions,
                self._commands, ticks, rows, stepping, self.kind, *self._out,
            )  # fmt: skip
