"""The physics world with a predator that may be played by a policy.

:class:`MultiPhysicsWorld` holds a :class:`~robotsim.physics.world.PhysicsWorld` and
gives it the predator's command before each decision:

* ``scripted``: the paper's chase (the world's own, at half the prey's top speed, keeping
  the standoff), so the world runs exactly as in the Gymnasium env;
* ``area`` actions (0..8, as the prey's): the predator drives one tile per decision
  (its chase's pace) toward the centre of that area of its Moore neighbourhood, the
  tile the hex world's obstacle-aware move would take, the prey's tile included;
* ``wheels`` actions: its left and right wheel speeds as fractions of its limit, held
  for the decision period.

A predator played by a policy keeps no standoff: it may drive into the prey, and a touch
(the bodies within ``robotsim.physics.kernel.CONTACT_GAP``) during the decision is a
capture when ``capture`` is on. One predator for now (``predators=1``); more on the
robots need the compiled control period to drive more than two robots.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from robotsim.hexworld import WorldConfig, as_action
from robotsim.percept import Percept, Termination
from robotsim.physics import PhysicsConfig, PhysicsWorld

PREDATOR_ACTIONS = ("area", "wheels")


class MultiPhysicsWorld:
    """A prey and one predator robot; the predator scripted or driven by actions."""

    def __init__(
        self, config: WorldConfig, physics: PhysicsConfig, rng: np.random.Generator,
        n_predators: int = 1, scripted: Sequence[bool] | None = None,
        predator_action: str = "area", capture: bool = True,
    ) -> None:  # fmt: skip
        if isinstance(n_predators, bool) or not isinstance(n_predators, int) or n_predators < 1:
            raise ValueError(f"predators must be a positive integer, got {n_predators!r}")
        if n_predators > 1:
            raise ValueError(
                f"predators={n_predators}: the robots take one predator for now (the compiled "
                "control period drives two robots); the hex world takes up to 4"
            )
        if predator_action not in PREDATOR_ACTIONS:
            raise ValueError(
                f"unknown predator_action {predator_action!r}; choose one of {', '.join(PREDATOR_ACTIONS)}"
            )
        self.k = 1
        self.scripted = tuple(bool(s) for s in (scripted or (True,)))
        self.predator_action = predator_action
        self.capture = capture
        self.world = PhysicsWorld(config, physics, rng)
        self.config = config
        if not self.scripted[0]:
            self.world.predator_control = "tile" if predator_action == "area" else "wheels"
        self.nearest = 0
        self._touch = 0.0

    @property
    def rng(self) -> np.random.Generator:
        """The generator of the starts (the physics world's; its noise draws from a child)."""
        return self.world.rng

    @rng.setter
    def rng(self, rng: np.random.Generator) -> None:
        self.world.rng = rng

    @property
    def tables(self) -> Any:
        """The map's hex tables at the robots' scale."""
        return self.world.tables

    @property
    def grid(self) -> Any:
        """The hex tiling the robots' poses are read on."""
        return self.world.grid

    @property
    def percept(self) -> Percept | None:
        """The prey's last percept (``None`` before the first reset)."""
        return self.world.percept

    @property
    def steps(self) -> int:
        """Decisions taken in this episode."""
        return self.world.steps

    @property
    def reason(self) -> Termination:
        """Why the episode ended (``Termination.NONE`` while it runs)."""
        return self.world.reason

    @property
    def prey(self) -> int:
        """The prey's tile as it senses it (-1 before the first reset)."""
        p = self.world.percept
        return -1 if p is None else p.prey_tile

    @property
    def predators(self) -> list[int]:
        """The predators' tiles by their own positions."""
        q = self.world.predator
        return [] if q is None else [self.grid.pose_to_tile(*q.pose()[:2])]

    def reset(self, start: Sequence[int] | None = None) -> Percept:
        """A random start, or ``start = (prey, predator)`` tiles (any two free tiles with
        room for the robots)."""
        if start is not None:
            tiles = list(start)
            if len(tiles) != 2:
                raise ValueError(f"start must be 2 tile indices (prey, then 1 predator), got {start!r}")
        self._touch = 0.0
        return self.world.reset(None if start is None else (tiles[0], tiles[1]))

    def step(self, prey_action: int, predator_actions: Sequence[Any] = ()) -> Percept:
        """One decision: the prey's area action and, for a predator played by a policy, its
        action (an area 0..8, or a wheels pair in [-1, 1])."""
        action = as_action(prey_action)
        moves = list(predator_actions)
        want = 0 if self.scripted[0] else 1
        if len(moves) != want:
            raise ValueError(f"{len(moves)} predator actions for {want} agent predators")
        w = self.world
        if want:
            self._command(moves[0])
        percept = w.step(action)
        if self.capture and w.touch_time > self._touch:  # a touch ends it, whatever else
            w.reason = Termination.CAPTURED
            caught = w.percept
            assert caught is not None
            percept = caught
        self._touch = w.touch_time
        return percept

    def percept_of(self, i: int) -> Percept:
        """The predator's percept: the tables read from its tile (as it senses its pose and
        the prey's), the prey's area in the place of the predator's; the prey's fear."""
        w = self.world
        assert w.prey is not None and w.predator is not None and i == 0
        noisy = w.physics.noise.pose_on != "prey"
        qx, qy, _ = w.sensed_pose(w.predator, noisy, prey_sensing=False)
        px, py, _ = w.sensed_pose(w.prey, noisy, prey_sensing=False)
        q, p = self.grid.pose_to_tile(qx, qy), self.grid.pose_to_tile(px, py)
        x, y, _ = w.prey.pose()
        ux, uy, _ = w.predator.pose()
        distance = math.hypot(x - ux, y - uy)
        return self.tables.percept(q, p, w.reward_of_distance(distance), distance, w.reason, w.steps)

    def distance_to(self, i: int) -> float:
        """Distance (m) between the body centres of the prey and predator ``i``."""
        p = self.world.percept
        return float("nan") if p is None else p.distance

    # -- internals -----------------------------------------------------------------------
    def _command(self, move: Any) -> None:
        w = self.world
        if self.predator_action == "area":
            a = as_action(move)
            if not 0 <= a < 9:
                raise ValueError(f"predator_0's action must be an integer in 0..8 (a Moore cell), got {move!r}")
            assert w.predator is not None
            t = self.tables
            here = self.grid.pose_to_tile(*w.predator.pose()[:2])
            target = t.py_target[t.py_tile_area[here] * 9 + a]
            w.predator_goal = int(t.py_prey_step[here * 81 + target])
            return
        raw = np.asarray(move)
        if raw.dtype.kind not in "fiu" or raw.shape != (2,):
            raise ValueError(
                f"predator_0's wheels action must be 2 real numbers in [-1, 1], got {move!r}"
            )
        left, right = float(raw[0]), float(raw[1])
        if not (math.isfinite(left) and math.isfinite(right)):
            raise ValueError(f"predator_0's wheels action must be finite, got {[left, right]}")
        top = w.physics.predator.max_wheel_speed
        w.state.command[2] = min(max(left, -1.0), 1.0) * top
        w.state.command[3] = min(max(right, -1.0), 1.0) * top
