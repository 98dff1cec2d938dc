"""The arms race: the prey brain against PPO predators that learn, round by round
(``robotsim arms-race``; :mod:`scenarios.arms.config` says what a race runs)."""
