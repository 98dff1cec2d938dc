"""The evolved Pavlovian net that ships with the package."""

from __future__ import annotations

import numpy as np

from controllers.agent import Agent, BrainConfig, agent_rngs
from controllers.evolution import EvolutionConfig, FitnessEvaluator
from controllers.pavlovian import load_genome, shipped_weights_path
from scenarios.studies.pavlovian import held_out


def test_shipped_genome_loads_and_reproduces_its_fitness() -> None:
    genome, hidden, meta = load_genome(shipped_weights_path())
    assert hidden == (10,)
    assert meta["population"] == 500 and meta["generations"] == 15000
    assert "robotsim evolve" in meta["command"]
    cfg = EvolutionConfig(hidden_layers=hidden, seed=meta["seed"], map=meta["map"])
    assert cfg.digest == meta["digest"]
    assert FitnessEvaluator(cfg)(genome[None, :])[0] == meta["fitness"]


def test_pavlovian_system_loads_shipped_weights_by_default() -> None:
    agent = Agent(BrainConfig(), agent_rngs(np.random.SeedSequence(0)))
    assert agent.pavlovian is not None
    assert np.array_equal(agent.pavlovian.genome(), load_genome(shipped_weights_path())[0])


def test_shipped_net_beats_random_on_held_out_starts() -> None:
    genome, hidden, meta = load_genome(shipped_weights_path())
    res = held_out(genome, hidden, EvolutionConfig(hidden_layers=hidden, seed=meta["seed"]), n=1000)
    # Measured: net -3.48 mean fear per step on 1000 held-out starts, random -4.31.
    assert res["pavlovian"]["mean_fear_per_step"] - res["random"]["mean_fear_per_step"] > 0.5
    assert res["pavlovian"]["fitness"] - res["random"]["fitness"] > 1.5
