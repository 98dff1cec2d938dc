"""One seed, one brain: every command splits a run's seed the same way
(:func:`scenarios.engines.play.split_seed`), so they train the same brain from it."""

from __future__ import annotations

import numpy as np

from controllers.agent import table_arrays
from scenarios.engines.play import split_seed
from scenarios.train import TrainConfig, make_agent, train
from scenarios.video.config import VideoConfig
from scenarios.video.episodes import train_brain


def test_video_and_train_with_the_same_seed_train_the_same_brain() -> None:
    cfg = VideoConfig(world="hex", seed=5, train_episodes=120)
    (brain,) = cfg.brains
    video = table_arrays(train_brain(cfg, brain.config, progress=False))
    trained = table_arrays(train(TrainConfig(brain=brain.config, episodes=120, seed=5)).agent)
    assert video.keys() == trained.keys()
    for name in video:
        assert np.array_equal(video[name], trained[name]), name
    other = table_arrays(train(TrainConfig(brain=brain.config, episodes=120, seed=6)).agent)
    assert not np.array_equal(other["v"], trained["v"])  # the test can tell brains apart


def test_the_split_is_world_first_then_brain() -> None:
    world_ss, agent_ss = split_seed(9)
    _, rng = make_agent(TrainConfig(seed=9))
    assert rng.bit_generator.state == np.random.default_rng(world_ss).bit_generator.state
    extra = split_seed(9, extra=1)
    assert extra[0].spawn_key == world_ss.spawn_key and extra[1].spawn_key == agent_ss.spawn_key
