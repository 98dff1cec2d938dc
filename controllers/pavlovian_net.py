"""The Pavlovian net itself (torch): 27 -> H sigmoid -> 9, weights from a genome.

Kept apart from :mod:`controllers.pavlovian` (genomes and their files, numpy only) so
that importing the brain's configuration does not import torch.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import torch

from controllers.base import Transition
from controllers.pavlovian import WeightsError, genome_length, genome_to_layers, layers_to_genome
from robotsim.areas import NEIGHBOURHOOD_SIZE
from robotsim.percept import Percept


class PavlovianNet(torch.nn.Module):
    """Feed-forward net 27 -> H sigmoid -> 9 whose argmax is the innate response (Sec. III-B).

    Its weights are fixed (evolved once, then frozen): ``observe`` does nothing.
    """

    def __init__(self, genome: np.ndarray, hidden: Sequence[int] = (10,)) -> None:
        super().__init__()
        self.hidden = tuple(int(h) for h in hidden)
        if not np.isfinite(np.asarray(genome, dtype=np.float64)).all():
            raise WeightsError("PavlovianNet: the genome holds NaN or infinite values")
        layers = genome_to_layers(genome, self.hidden)
        lins: list[torch.nn.Linear] = []
        for w, b in layers:
            lin = torch.nn.Linear(w.shape[1], w.shape[0], dtype=torch.float64)
            with torch.no_grad():
                lin.weight.copy_(torch.from_numpy(w))
                lin.bias.copy_(torch.from_numpy(b))
            lin.requires_grad_(False)
            lins.append(lin)
        self._lins = lins
        self.linears = torch.nn.ModuleList(lins)
        self._memo: dict[bytes, int] = {}

    @classmethod
    def random(
        cls, rng: np.random.Generator, hidden: Sequence[int] = (10,), scale: float = 0.1
    ) -> PavlovianNet:
        """A net with genes drawn from U[-scale, scale] (the GA's initial population)."""
        return cls(rng.uniform(-scale, scale, genome_length(hidden)), hidden)

    def genome(self) -> np.ndarray:
        """The weights as a genome (the paper's order)."""
        layers = tuple(
            (lin.weight.detach().numpy().copy(), lin.bias.detach().numpy().copy())
            for lin in self._lins
        )
        return layers_to_genome(layers)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        """The 9 output activations for inputs ``x`` (sigmoid hidden layers, linear output)."""
        for lin in self._lins[:-1]:
            x = torch.sigmoid(lin(x))
        out: torch.Tensor = self._lins[-1](x)
        return out

    def scores(self, neighbourhood: np.ndarray) -> np.ndarray:
        """The 9 output activations for one or many 27-value inputs."""
        with torch.no_grad():
            x = torch.as_tensor(np.asarray(neighbourhood, dtype=np.float64))
            return self.forward(x).numpy()

    def act(self, percept: Percept) -> int:
        """The most strongly activated output neuron (the first on ties)."""
        key = percept.neighbourhood.tobytes()
        action = self._memo.get(key)
        if action is None:
            action = int(np.argmax(self.scores(percept.neighbourhood)))
            self._memo[key] = action
        return action

    def observe(self, transition: Transition) -> None:
        """The net is frozen after evolution: it learns nothing."""
        return None

    def policy_table(self, neighbourhood_table: np.ndarray) -> np.ndarray:
        """The action for every (prey area, predator area) of a map: int64 ``(49 * 49,)``.

        On a static map the net's input depends on these two areas only, so this
        table is the whole policy.
        """
        x = neighbourhood_table.reshape(-1, NEIGHBOURHOOD_SIZE)
        return np.argmax(self.scores(x), axis=1).astype(np.int64)
