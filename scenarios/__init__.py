"""Experiments on the worlds: training runs, the paper's figures and their verdicts,
the readings study, robustness studies, CI suites, videos and the command line."""
