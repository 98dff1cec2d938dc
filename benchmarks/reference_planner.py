"""A straightforward transcription of the paper's Sec. III-D, kept as the speed baseline.

Plain Python: a dict of deques of the last L (next state, reward) per (state,
action), K rollouts of M steps per first action, epsilon-greedy on the mean of
the history. Not used by the simulator; ``benchmarks/brain.py`` times it against
the numba planner on the same memory.
"""

from __future__ import annotations

import random
from collections import deque


class ReferencePlanner:
    def __init__(
        self,
        memory: int = 4,
        k: int = 10,
        m: int = 5,
        eps_m: float = 0.1,
        eps_g: float = 0.1,
        gamma_m: float = 0.99,
        seed: int = 0,
    ) -> None:
        self.history: dict[tuple[int, int], deque[tuple[int, float]]] = {}
        self.memory, self.k, self.m = memory, k, m
        self.eps_m, self.eps_g, self.gamma_m = eps_m, eps_g, gamma_m
        self.rng = random.Random(seed)  # the baseline's own generator, seeded

    def record(self, s: int, a: int, s2: int, r: float) -> None:
        self.history.setdefault((s, a), deque(maxlen=self.memory)).append((s2, r))

    def expected_reward(self, s: int, a: int) -> float:
        h = self.history.get((s, a))
        if not h:
            return 0.0
        return sum(r for _, r in h) / len(h)

    def simulate(self, s: int, a: int) -> float:
        total = 0.0
        for i in range(self.m):
            if i > 0:
                if self.rng.random() < self.eps_m:
                    a = self.rng.randrange(9)
                else:
                    values = [self.expected_reward(s, b) for b in range(9)]
                    best = max(values)
                    a = self.rng.choice([b for b in range(9) if values[b] == best])
            h = self.history.get((s, a))
            if not h:
                break
            s2, r = self.rng.choice(list(h))
            total += self.gamma_m**i * r
            if s2 < 0:
                break
            s = s2
        return total

    def act(self, s: int) -> int:
        values = [sum(self.simulate(s, a) for _ in range(self.k)) / self.k for a in range(9)]
        if self.rng.random() < self.eps_g:
            return self.rng.randrange(9)
        best = max(values)
        return self.rng.choice([a for a in range(9) if values[a] == best])
