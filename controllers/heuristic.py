"""A hand-written escape policy: the baseline that any learned prey should match.

For each of the 9 actions it looks one decision ahead with the world's own move
rules (two prey moves toward the target, then the predator's move), and picks the
action that hides the prey from the predator or, failing that, ends farthest from
it. It reads only the tiles in the :class:`~robotsim.percept.Percept` and the
static map, so it drives either world.
"""

from __future__ import annotations

from controllers.base import Transition
from robotsim import areas as A
from robotsim.hexworld import WorldConfig, world_tables
from robotsim.percept import Percept

_PAD = A.AREAS_PER_SIDE + 2


class EscapeHeuristic:
    """Head for the neighbour area that breaks line of sight, else the farthest one."""

    def __init__(self, config: WorldConfig | None = None) -> None:
        self.config = config = config or WorldConfig()
        grid = config.grid
        self.tables = world_tables(grid, config.start_max_distance, config.predator_wins_area)
        self._moves = 2 if config.schedule == "paper" else 1

    def act(self, percept: Percept) -> int:
        """The action whose simulated move (the world's own rules, exact tiles) ends
        farthest from the predator, hiding first."""
        t = self.tables
        n = t.n_tiles
        best_action, best_score = 4, -1.0
        for action in range(A.N_ACTIONS):
            target = t.py_target[percept.prey_area * 9 + action]
            prey = percept.prey_tile
            for _ in range(self._moves):
                nxt = t.py_prey_step[prey * 81 + target]
                prey = prey if nxt == percept.predator_tile else nxt
            predator = t.py_chase[percept.predator_tile * n + prey]
            dx = t.py_cx[prey] - t.py_cx[predator]
            dy = t.py_cy[prey] - t.py_cy[predator]
            score = dx * dx + dy * dy
            if not t.py_los[prey * n + predator]:
                score += 1e6  # hidden: the best outcome there is
            if score > best_score:
                best_action, best_score = action, score
        return best_action

    def observe(self, transition: Transition) -> None:
        """The heuristic does not learn."""
        return None
