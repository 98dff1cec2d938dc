"""The ``robotsim`` command line."""

from __future__ import annotations

import argparse
import contextlib
import math
import os
import signal
import sys
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any, NoReturn

from controllers.agent import BrainConfig, PavlovianConfig
from controllers.arbitration import ArbitratorConfig
from controllers.evolution import EvolutionConfig
from robotsim.config import ConfigError
from robotsim.files import check_writable, folder_lock
from robotsim.hexworld import WorldConfig
from robotsim.interrupts import defer
from robotsim.maps import MapError
from robotsim.physics.presets import PRESETS
from robotsim.progress import log_interval
from robotsim.version import commit, version
from scenarios.arms.config import ArmsRaceConfig
from scenarios.commands import (
    check_address,
    cmd_agreement,
    cmd_arms_race,
    cmd_assess,
    cmd_check,
    cmd_demo,
    cmd_depth,
    cmd_evolve,
    cmd_example_config,
    cmd_map_list,
    cmd_map_show,
    cmd_paper,
    cmd_readings,
    cmd_reliability,
    cmd_robustness,
    cmd_sweep,
    cmd_train,
    cmd_video,
    cmd_view,
    default_out,
)
from scenarios.engines.multi import PredatorConfig
from scenarios.flags import config_option, flag_error, options_of
from scenarios.paper.readings import READINGS
from scenarios.runs.backends import RunsFailed, ray_session
from scenarios.studies.sweep import SweepConfig
from scenarios.train import TrainConfig
from scenarios.video.config import VideoConfig

Handler = Callable[[argparse.Namespace], int]


class _HelpFormatter(argparse.RawDescriptionHelpFormatter):
    """Help that shows each flag's default (where it has one worth showing)."""

    def _get_help_string(self, action: argparse.Action) -> str:
        text = action.help or ""
        default = action.default
        if (
            "%(default)" not in text
            and action.option_strings
            and default is not None
            and default is not False
            and default != argparse.SUPPRESS
            and "default" not in text
        ):
            text += " (default: %(default)s)"
        return text


class _Parser(argparse.ArgumentParser):
    """argparse with one-line errors: ``robotsim train: error: argument --episodes: ...``,
    and defaults in every ``--help``."""

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        kwargs.setdefault("formatter_class", _HelpFormatter)
        kwargs.setdefault("allow_abbrev", False)  # --episode is an error, not --episodes
        super().__init__(*args, **kwargs)

    def error(self, message: str) -> NoReturn:
        self.exit(2, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


def _int_in(low: int, high: int) -> Callable[[str], int]:
    """An argparse type: an integer in ``low..high``."""

    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"must be an integer, got {text!r}") from None
        if not low <= value <= high:
            raise argparse.ArgumentTypeError(f"must be in {low}..{high:,}, got {value}")
        return value

    return parse


def _float_in(low: float, high: float) -> Callable[[str], float]:
    """An argparse type: a finite number in ``low..high``."""

    def parse(text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"must be a number, got {text!r}") from None
        if not math.isfinite(value) or not low <= value <= high:
            raise argparse.ArgumentTypeError(f"must be a number in {low:g}..{high:g}, got {text}")
        return value

    return parse


_SEED = _int_in(0, 2**63 - 1)


_EPISODES = _int_in(1, 10**7)  # robotsim.config.MAX_EPISODES


_WORKERS = _int_in(1, 1024)


_SEEDS = _int_in(2, 100)  # a 95% interval needs two


def _WINDOWS(text: str) -> tuple[int, ...]:
    """An argparse type: comma-separated decision counts, each in 1..100,000."""
    one = _int_in(1, 100_000)
    return tuple(one(part.strip()) for part in text.split(","))


def version_text() -> str:
    """``robotsim 0.1.0`` plus ``(commit abc1234)`` when run from a git checkout."""

    c = commit()
    return f"robotsim {version()}" + (f" (commit {c})" if c else "")


#: Each subcommand's examples and the formats of the files its flags read (its --help
#: ends with them; a test checks every subcommand has one).
EXAMPLES: dict[str, str] = {
    "map list": "robotsim map list",
    "map show": "robotsim map show forest --out forest.png --size 800\n"
    "robotsim map show my_map.toml --out mine.png   # a map file: docs/using.md, 'Maps are TOML files'",
    "train": "robotsim train --systems pav,mf,mb --map paper --episodes 3000 --seed 0 --out results/run\n"
    "robotsim train --config scenarios/examples/train.toml --episodes 500 --out results/run2\n"
    "robotsim example-config train > train.toml   # every key, its default and meaning\n"
    "--config: a TrainConfig TOML (scenarios/examples/train.toml in a checkout); a run writes\n"
    "the config it used to OUT/config.toml.",
    "evolve": "robotsim evolve --population 500 --generations 15000 --seed 0 --out results/ga\n"
    "robotsim evolve --out results/ga --resume          # continue after an interrupt",
    "assess-pavlovian": "robotsim assess-pavlovian\n"
    "robotsim assess-pavlovian --weights results/ga/best_genome.npz --out assess.json",
    "depth-study": "robotsim depth-study --population 100 --generations 300 --out results/depth",
    "video": "robotsim video --world physics --map paper --episodes 3 --seed 0 --out escape.mp4\n"
    "robotsim video --select escapes --best 2 --title 'Escape by hiding' --out talk.mp4\n"
    "robotsim video --compare pav,mf,mb mf --select contrast --out planner.mp4   # 1920x1080 grid\n"
    "robotsim video --compare ocd healthy --reversal --select contrast --best 1 --max-steps 20 --pool 80 --out ocd.mp4   # Fig. 8\n"
    "robotsim video --world hex --tables results/run/tables.npz --gif escape.gif --out escape.mp4\n"
    "robotsim video --select escapes --best 1 --still last.png --out escape.mp4   # a slide too\n"
    "robotsim video --arbitrator reliability --systems mf,mb --out lee.mp4   # P_MB in the HUD\n"
    "robotsim example-config style > style.toml   # every style key, its default and meaning\n"
    "robotsim video --style style.toml --size 1920x1080 --out talk.mp4",
    "view": "robotsim view --world physics --select escapes   # space pauses, right steps, +/- speed\n"
    "robotsim view --compare ocd healthy --reversal --select contrast --size 1280x720 --speed 2\n"
    "xvfb-run robotsim view --episodes 1   # on a server without a display",
    "paper": "robotsim paper --out results/paper          # the whole reproduction (make paper)\n"
    "robotsim paper --quick --out results/quick    # a smoke run, not the paper's scale\n"
    "robotsim paper --only fig4,table1 --out results/paper\n"
    "robotsim paper --world physics --out results/physics   # the claims on the robots",
    "readings": "robotsim readings --out results/paper     # beside make paper's runs\n"
    "robotsim readings --quick --only 'cap 200' --out results/readings-quick",
    "reliability": "robotsim reliability --out results/paper   # beside make paper's runs\n"
    "robotsim reliability --quick --out results/reliability-quick",
    "check": "robotsim check                               # the packaged CI suite\n"
    "robotsim check my_suite.toml --junit results/ci.xml\n"
    "robotsim check my_suite.toml --save-baseline base.json   # keep every run's metrics\n"
    "robotsim check my_suite.toml --baseline base.json --junit results/ci.xml   # fail regressions\n"
    "robotsim example-config suite > suite.toml   # every key of a scenario, every metric\n"
    "SUITE: a suite TOML; a scenario's brain, task and physics tables are those of train --config.",
    "robustness": "robotsim robustness --quick --out results/paper/robustness   # the default study\n"
    "robotsim robustness --config degradation --out results/paper/degradation   # a shipped study\n"
    "robotsim example-config study > study.toml   # every key of a study, annotated\n"
    "robotsim robustness --config study.toml --out results/study\n"
    "robotsim robustness --config degradation --backend ray --address auto --out results/deg\n"
    "STUDY: a study TOML (docs/studies.md) or a shipped study's name:\n"
    "early_advantage (the default), degradation, compensator.",
    "arms-race": "robotsim arms-race --quick --out results/arms-race-quick   # 2 seeds, 2 rounds, both worlds\n"
    "robotsim arms-race --worlds hex --out results/arms-race   # 5 seeds, 3 rounds on the grid\n"
    "robotsim arms-race --predator-reward capture --rounds 5 --out results/arms-race-capture\n"
    "robotsim arms-race --backend ray --address auto --out results/arms-race",
    "agreement": "robotsim agreement --quick --out results/agreement\n"
    "robotsim agreement --map forest --seed 1 --out results/agreement-forest\n"
    "robotsim agreement --pace --out results/pace",
    "demo": "robotsim demo --episodes 200 --out results/demo",
    "sweep": "robotsim sweep --param kappa_modb_pos --values 1,2,3,5,10,30 --out results/sweep-kappa\n"
    "robotsim sweep --arbitrator reliability --param b_alpha --values 2,5,10,20 --out results/sweep-b\n"
    "robotsim sweep --param kappa_modb_pos --values 1,10 --param planner.memory --values 2,4,8 "
    "--change neutral --quick --out results/sweep-grid",
    "example-config": "robotsim example-config train > train.toml\nrobotsim example-config suite",
}


def _add_examples(parser: argparse.ArgumentParser, name: str) -> None:
    parser.epilog = "examples:\n" + "\n".join(f"  {line}" for line in EXAMPLES[name].splitlines())


def _subparsers(
    parser: argparse.ArgumentParser, prefix: str = ""
) -> dict[str, argparse.ArgumentParser]:
    """Every (nested) subcommand's parser by its name, e.g. ``map show``."""
    found = {}
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for name, sub in action.choices.items():
                full = f"{prefix}{name}"
                nested = _subparsers(sub, f"{full} ")
                found.update(nested or {full: sub})
    return found


def _video_flags(p_vid: argparse.ArgumentParser) -> None:
    """The flags ``robotsim video`` and ``robotsim view`` share."""
    for flag, name in (("--world", "world"), ("--systems", "systems"), ("--arbitrator", "arbitrator"),
                       ("--map", "map"), ("--train-episodes", "train_episodes"), ("--tables", "tables"),
                       ("--episodes", "episodes"), ("--select", "select"), ("--best", "best"),
                       ("--pool", "pool"), ("--title", "title"),
                       ("--clear-distance", "clear_distance")):  # fmt: skip
        config_option(p_vid, flag, VideoConfig, name)
    config_option(p_vid, "--compare", VideoConfig, "compare", nargs="+", metavar="BRAIN")
    for flag, name in (("--reversal", "reversal"), ("--reversal-episodes", "reversal_episodes"),
                       ("--max-steps", "max_steps"), ("--seed", "seed"), ("--fps", "fps"),
                       ("--slow-motion", "slow_motion"), ("--hex-pace", "hex_pace"),
                       ("--freeze", "freeze"), ("--title-seconds", "title_seconds"),
                       ("--outcome-seconds", "outcome_seconds"), ("--crf", "crf")):  # fmt: skip
        config_option(p_vid, flag, VideoConfig, name)
    config_option(p_vid, "--show", VideoConfig, "show", metavar="LAYERS",
                  help="the brain at work, comma-separated: planner (its imagined rollouts), "
                  "policy (the actor's move probabilities), percept (the 3x3 areas it sees), "
                  "switches (a note when control passes), sight (the line of sight throughout)")  # fmt: skip
    p_vid.add_argument("--camera", choices=["map", "follow"],
                       help="map: the whole arena (default); follow: closer (the style's zoom, 2.5x), "
                       "following the prey, for single-brain clips")  # fmt: skip
    p_vid.add_argument("--hud", choices=["full", "simple"],
                       help="the HUD: full (default) or simple, for lay audiences (who is in control, "
                       "fear, a clock; no equations)")  # fmt: skip
    p_vid.add_argument("--size", help="frame size WxH, e.g. 1280x720 (default 640x640; "
                       "1920x1080 with --compare or --fault-compare)")  # fmt: skip
    p_vid.add_argument("--style", help="the look: a preset (dark, light) or a RenderStyle TOML file")
    _robot_flag(p_vid)
    p_vid.add_argument(
        "--fault", action="append", metavar="SPEC",
        help="a scheduled fault of the prey, its FaultConfig keys as key=value pairs, e.g. "
        "kind=wheel_authority,magnitude=0.7,onset=3,wheel=left (an onset range: onset=2..5; "
        "trigger=close: from when the predator closes in); repeat for more",
    )  # fmt: skip
    config_option(p_vid, "--fault-compare", VideoConfig, "fault_compare")
    config_option(p_vid, "--predator", PredatorConfig, "policy", metavar="chase|brain|random|PATH.zip")
    config_option(p_vid, "--predators", PredatorConfig, "count")


def _robot_flag(p: argparse.ArgumentParser) -> None:
    """``--robot NAME``: a real robot's preset for the physics world."""
    p.add_argument(
        "--robot", choices=sorted(PRESETS), default=None,
        help="a real robot for the physics world (its size, wheels, speed, sensor, with the "
        "arena scaled to it: docs/robustness.md); implies --world physics",
    )  # fmt: skip


def _add_store_flags(p: argparse.ArgumentParser) -> None:
    """``--backend``, ``--address``, ``--workers`` and ``--out`` of a study whose runs go
    through the run store in a paper folder (``readings``, ``reliability``)."""
    p.add_argument("--backend", choices=["local", "ray"], default="local", help="where runs execute")
    p.add_argument("--address", help="Ray cluster address (with --backend ray)")
    p.add_argument("--workers", type=_WORKERS, help="worker processes (default: all cores)")
    p.add_argument(
        "--out", help="output folder (default: results/paper, with --quick results/quick; "
        "reruns reuse finished runs)"
    )


def build_parser() -> argparse.ArgumentParser:
    """The ``robotsim`` argument parser: every subcommand, its flags, defaults and examples."""
    parser = _Parser(
        prog="robotsim",
        description="A prey robot escaping a predator with a three-system brain.",
        epilog="examples:\n"
        "  robotsim paper --out results/paper     # the paper's experiments, with a report\n"
        "  robotsim video --out escape.mp4        # an escape video of the robots\n"
        "  robotsim check                         # the packaged CI suite\n"
        "  robotsim example-config train          # every key of a train config\n"
        "Each subcommand's --help has its own examples.",
    )
    parser.add_argument("--version", action="version", version=version_text(),
                        help="print the version (and the commit, in a checkout) and exit")  # fmt: skip
    sub = parser.add_subparsers(dest="command", required=True)

    p_map = sub.add_parser("map", help="list or draw the built-in maps")
    map_sub = p_map.add_subparsers(dest="map_command", required=True)
    map_sub.add_parser("list", help="list the built-in maps").set_defaults(func=cmd_map_list)
    p_show = map_sub.add_parser("show", help="draw a map to a PNG")
    p_show.add_argument("name", help="built-in map name or map TOML path")
    p_show.add_argument("--out", required=True, help="PNG file to write")
    p_show.add_argument("--size", type=_int_in(64, 8192), default=640, help="image side in pixels")
    p_show.set_defaults(func=cmd_map_show)

    p_train = sub.add_parser("train", help="let a prey learn and write a tidy CSV and its tables")
    p_train.add_argument("--config", help="TrainConfig TOML (flags below override it)")
    config_option(p_train, "--systems", BrainConfig, "systems", metavar="SYSTEMS",
                  help="comma-separated subset of pav,mf,mb")  # fmt: skip
    config_option(p_train, "--arbitrator", ArbitratorConfig, "kind",
                  help="the paper's arbitrator or the reliability-based one (Lee et al. 2014; "
                  "[brain.arbitrator.reliability] in --config)")  # fmt: skip
    config_option(p_train, "--map", WorldConfig, "map", help="built-in map or map TOML")
    config_option(p_train, "--world", TrainConfig, "backend")
    config_option(p_train, "--episodes", TrainConfig, "episodes")
    config_option(p_train, "--max-steps", WorldConfig, "max_steps")
    config_option(p_train, "--seed", TrainConfig, "seed")
    config_option(p_train, "--pavlovian", PavlovianConfig, "weights")
    config_option(p_train, "--predator", PredatorConfig, "policy", metavar="chase|brain|random|PATH.zip")
    config_option(p_train, "--predators", PredatorConfig, "count")
    _robot_flag(p_train)
    p_train.add_argument("--out", required=True, help="output folder")
    p_train.set_defaults(func=cmd_train)

    p_evo = sub.add_parser(
        "evolve", help="evolve the Pavlovian net with the paper's genetic algorithm"
    )
    config_option(p_evo, "--population", EvolutionConfig, "population",
                  help="individuals (paper: 500; more than the 4 elites)")  # fmt: skip
    config_option(p_evo, "--generations", EvolutionConfig, "generations",
                  help="generations (paper: 15000)")  # fmt: skip
    config_option(p_evo, "--map", EvolutionConfig, "map", help="built-in map or map TOML")
    config_option(p_evo, "--seed", EvolutionConfig, "seed")
    config_option(p_evo, "--hidden", EvolutionConfig, "hidden_layers", metavar="SIZES",
                  help="hidden layer sizes, e.g. 10 or 10,10; '' = linear")  # fmt: skip
    config_option(p_evo, "--checkpoint-every", EvolutionConfig, "checkpoint_every")
    config_option(p_evo, "--episodes", EvolutionConfig, "episodes",
                  help="training starts per genome (paper: 28)")  # fmt: skip
    config_option(p_evo, "--starts", EvolutionConfig, "starts",
                  help="fixed: drawn once and kept (paper); redraw: new starts every generation")  # fmt: skip
    config_option(p_evo, "--held-out-every", EvolutionConfig, "held_out_every")
    config_option(p_evo, "--held-out-starts", EvolutionConfig, "held_out_starts")
    p_evo.add_argument(
        "--resume", action="store_true", help="continue from the checkpoint in --out"
    )
    p_evo.add_argument("--out", required=True, help="output folder")
    p_evo.set_defaults(func=cmd_evolve)

    p_as = sub.add_parser(
        "assess-pavlovian", help="an evolved net vs random and the heuristic on held-out starts"
    )
    p_as.add_argument("--weights", default="shipped", help="genome .npz, or 'shipped'")
    p_as.add_argument("--starts", type=_int_in(1, 10**6), default=1000, help="held-out starts")
    p_as.add_argument("--out", help="JSON file to write")
    p_as.set_defaults(func=cmd_assess)

    p_depth = sub.add_parser(
        "depth-study", help="evolve linear / 1-layer / 2-layer nets and compare them"
    )
    p_depth.add_argument("--population", type=_int_in(5, 100_000), default=500,
                         help="GA population per net (paper: 500)")  # fmt: skip
    p_depth.add_argument("--generations", type=_int_in(1, 10**7), default=15000,
                         help="GA generations per net (paper: 15000)")  # fmt: skip
    p_depth.add_argument("--seed", type=_SEED, default=0, help="seed of every GA run")
    p_depth.add_argument("--out", required=True, help="output folder (resumable)")
    p_depth.set_defaults(func=cmd_depth)

    p_vid = sub.add_parser("video", help="record an escape video (MP4, GIF or PNG frames)")
    _video_flags(p_vid)
    p_vid.add_argument("--out", help="MP4 file to write")
    p_vid.add_argument("--gif", help="also write a GIF for slides (~10 fps, half size, at most 960 px wide)")
    p_vid.add_argument("--frames", help="also write every frame as PNG into this folder")
    p_vid.add_argument("--still", help="also write the last frame (the last outcome card) as a "
                       "small PNG, for slides")  # fmt: skip
    p_vid.add_argument("--still-at", type=float, metavar="SECONDS",
                       help="--still writes the frame at this time of the video instead (the last if "
                       "the video is shorter)")  # fmt: skip
    p_vid.add_argument("--subtitles", help="also write subtitles timed to the video: the episodes, "
                       "who takes control, fear changes, the outcomes; WebVTT (.vtt) or SRT (.srt)")  # fmt: skip
    p_vid.set_defaults(func=cmd_video)

    p_view = sub.add_parser(
        "view",
        help="play the escape video's frames live in a window (pygame; space pauses)",
        description="The frames of robotsim video, live in a window: space pauses and "
        "resumes, right arrow (or .) steps a frame, + and - double or halve the speed, q "
        "or Esc quits. Needs pygame (pip install 'robotsim[view]') and a display.",
    )
    _video_flags(p_view)
    p_view.add_argument("--speed", type=_float_in(1 / 16, 64.0), default=1.0,
                        help="playback speed to start at (1 = real time; + and - change it)")  # fmt: skip
    p_view.add_argument("--subtitles", help=argparse.SUPPRESS)  # refused by name: robotsim video's
    p_view.set_defaults(func=cmd_view)

    p_paper = sub.add_parser(
        "paper",
        help="reproduce the paper's Figures 3-8 and Table I, with a report",
        description="Every experiment of the paper's Sec. IV at paper scale (10 runs per arm),\n"
        "resumable: about 4 minutes on a 2-core machine (4 min 20 s measured). Writes a CSV\n"
        "and a PNG per figure, table1.csv, verdicts.json and report.html to --out.",
    )
    p_paper.add_argument(
        "--quick",
        action="store_true",
        help="a smoke run (3 runs per arm, 2000 episodes; about 30 s; with --world physics 2 "
        "runs per arm, 40 episodes, about 2 min): checks that everything runs; its verdicts "
        "are not expected to match the paper's",
    )
    p_paper.add_argument(
        "--only", help="comma-separated experiments: fig3,fig4,fig5,fig6,table1,fig7,fig8"
    )
    p_paper.add_argument(
        "--world", choices=["hex", "physics"], default="hex",
        help="physics: the experiments on the pymunk robots beside the hex grid (no noise, "
        "default noise, a hex-trained brain; 10 runs per arm, 5000 episodes; about 2 h 12 min on 2 cores), "
        "written to physics_report.html",
    )  # fmt: skip
    p_paper.add_argument(
        "--fig8-window", type=_WINDOWS, metavar="N[,N...]",
        help="with --world physics, instead of the study: Fig. 8 alone at each of these "
        "windows after the reversal (decisions; the study's is 100), in the hex grid and the "
        "robots without noise, with the default noise and with its latency alone, into "
        "fig8_window.md/.json (runs the study already has are reused; each 300-decision "
        "window costs about 4 min per seed on 2 cores)",
    )  # fmt: skip
    p_paper.add_argument(
        "--seeds", type=_SEEDS,
        help="with --fig8-window: runs per arm (default 10, the study's; at 5 even the hex "
        "grid's Fig. 8 does not hold)",
    )
    p_paper.add_argument(
        "--backend", choices=["local", "ray"], default="local", help="where runs execute"
    )
    p_paper.add_argument("--address", help="Ray cluster address (with --backend ray)")
    p_paper.add_argument("--workers", type=_WORKERS, help="worker processes (default: all cores)")
    p_paper.add_argument(
        "--evolve", action="store_true", help="re-run the GA for Fig. 3 instead of the shipped run"
    )
    p_paper.add_argument(
        "--out", help="output folder (default: results/paper, with --quick results/quick; "
        "reruns reuse finished runs)"
    )
    p_paper.set_defaults(func=cmd_paper)

    p_read = sub.add_parser(
        "readings",
        help="which of the paper's claims hold under which reading of its ambiguities",
        description="Reruns Figs. 3-8 and Table I under each reading of the paper that can change a\n"
        "verdict (docs/paper-vs-implementation.md; 10 seeds per arm, paper scale;\n"
        "about 21 minutes on a 2-core machine) and writes the claims x readings matrix:\n"
        "readings.md, .csv, .json, .png. Run it in the folder of `robotsim paper` to reuse its\n"
        "runs (its row is then make paper's verdicts) and add the matrix to its report.",
    )
    p_read.add_argument("--quick", action="store_true",
                        help="a smoke version of the same matrix (300 episodes, 2 seeds; about a minute)")  # fmt: skip
    p_read.add_argument(
        "--only", help="comma-separated reading names (the paper's is always included): "
        + ", ".join(repr(r.name) for r in READINGS)
    )
    _add_store_flags(p_read)
    p_read.set_defaults(func=cmd_readings)

    p_rel = sub.add_parser(
        "reliability",
        help="what decides the reliability arbitrator: chi_MF's normaliser and P_MB's time step",
        description="The reliability-based arbitrator (Lee et al. 2014) on the hex grid: chi_MF's\n"
        "normaliser delta_max swept from 5 to the TD-error bound (500) with the model-based\n"
        "share and Fig. 5's early gain per value (10 seeds, paper scale), and P_MB over the\n"
        "first 2000 episodes with Lee's time step 0.1 and with 1. About 2 minutes on a\n"
        "2-core machine; resumable; run it in the folder of `robotsim paper` to reuse its runs.",
    )
    p_rel.add_argument("--quick", action="store_true",
                       help="a smoke version (300 episodes, 2 seeds; about 30 s)")  # fmt: skip
    _add_store_flags(p_rel)
    p_rel.set_defaults(func=cmd_reliability)

    p_check = sub.add_parser(
        "check", help="run a headless scenario suite with thresholds (CI)",
        description="Train and evaluate each scenario of a suite (its seeds in parallel), "
        "judge its thresholds, optionally compare with a baseline, and film the worst "
        "episode of each failed scenario. Exit code 1 when a scenario fails.",
    )  # fmt: skip
    p_check.add_argument(
        "suite",
        nargs="?",
        default=None,
        help="suite TOML (default: the packaged CI suite, scenarios/check/ci.toml, from any folder)",
    )
    p_check.add_argument("--junit", help="write JUnit XML here (failure evidence is attached)")
    p_check.add_argument("--save-baseline", metavar="FILE",
                         help="store every metric of every run (JSON) to compare later checks with")  # fmt: skip
    p_check.add_argument("--baseline", metavar="FILE",
                         help="fail a scenario whose metrics are significantly worse than this "
                         "baseline's (by more than their margins)")  # fmt: skip
    p_check.add_argument("--confidence", type=float, default=0.95,
                         help="confidence of the baseline comparison, per scenario (default 0.95)")  # fmt: skip
    p_check.add_argument("--seed-offset", type=int, default=0, metavar="N",
                         help="run every scenario with its seeds moved by N (other seeds)")  # fmt: skip
    p_check.add_argument("--artifacts", metavar="DIR",
                         help="where a failed scenario's video and trajectory go (default: "
                         "robotsim-artifacts beside --junit, else results/check)")  # fmt: skip
    p_check.add_argument("--no-artifacts", action="store_true",
                         help="do not film failed scenarios")  # fmt: skip
    p_check.add_argument("--backend", choices=["local", "ray"], default="local",
                         help="where the runs execute")  # fmt: skip
    p_check.add_argument("--address", help="Ray cluster address (with --backend ray)")
    p_check.add_argument("--workers", type=_WORKERS, help="worker processes (default: all cores)")
    p_check.set_defaults(func=cmd_check)

    p_rob = sub.add_parser("robustness", help="a robustness study (a TOML file) on the robots")
    p_rob.add_argument("--quick", action="store_true", help="a small version")
    p_rob.add_argument("--backend", choices=["local", "ray"], default="local",
                       help="where runs execute")  # fmt: skip
    p_rob.add_argument("--address", help="Ray cluster address")
    p_rob.add_argument("--workers", type=_WORKERS, help="worker processes (default: all cores)")
    p_rob.add_argument("--config", metavar="STUDY",
                       help="a study TOML or a shipped study's name (early_advantage, degradation)")  # fmt: skip
    p_rob.add_argument(
        "--out", default="results/paper/robustness", help="output folder (resumable)"
    )
    p_rob.set_defaults(func=cmd_robustness)

    p_arms = sub.add_parser(
        "arms-race",
        help="the prey brain against PPO predators that learn, round by round",
        description="Per world and seed: the prey learns against the scripted chase, then each "
        "round PPO trains a predator against the frozen prey, the prey is measured against the "
        "chase and every predator so far, learns against the new one and is measured again. "
        "Writes arms_race.png, .md, .json and .csv (95% intervals over the seeds); resumes an "
        "interrupted race round by round. The full race (2 worlds x 5 seeds x 3 rounds) takes "
        "about 20 minutes on 2 cores; --quick about 3 minutes. Example: robotsim arms-race "
        "--worlds hex --seeds 5 --out results/arms-race",
    )
    p_arms.add_argument("--config", help="ArmsRaceConfig TOML (flags below override it)")
    p_arms.add_argument("--quick", action="store_true",
                        help="a smoke scale: 2 seeds, 2 rounds, a tenth of the training")  # fmt: skip
    p_arms.add_argument("--worlds", choices=["hex", "physics", "both"],
                        help="where to race (default: the config's, both worlds)")  # fmt: skip
    config_option(p_arms, "--seeds", ArmsRaceConfig, "seeds")
    config_option(p_arms, "--rounds", ArmsRaceConfig, "rounds")
    config_option(p_arms, "--prey-episodes", ArmsRaceConfig, "prey_episodes")
    config_option(p_arms, "--predator-steps", ArmsRaceConfig, "predator_steps")
    config_option(p_arms, "--eval-episodes", ArmsRaceConfig, "eval_episodes")
    config_option(p_arms, "--predator-reward", ArmsRaceConfig, "predator_reward")
    p_arms.add_argument("--backend", choices=["local", "ray"], default="local",
                        help="where the races execute")  # fmt: skip
    p_arms.add_argument("--address", help="Ray cluster address (with --backend ray)")
    p_arms.add_argument("--workers", type=_WORKERS, help="worker processes (default: all cores)")
    p_arms.add_argument("--out", default="results/arms-race", help="output folder (resumable)")
    p_arms.set_defaults(func=cmd_arms_race)

    p_agree = sub.add_parser(
        "agreement",
        help="how closely the physics world follows the hex world: one decision, contacts, transfer",
        description="One decision from 1000 (start, action) pairs in both worlds (same 7x7 area?), "
        "1000 random-prey episodes on the robots (wall contact, predator touches), and a brain "
        "trained for 20000 hex episodes played in both worlds with each noise source. About "
        "3 minutes here. Example: robotsim agreement --map paper --out results/agreement",
    )
    p_agree.add_argument(
        "--map", default="paper", help="built-in map name or TOML path (default: paper)"
    )
    p_agree.add_argument("--seed", type=_SEED, default=0, help="random seed (default: 0)")
    p_agree.add_argument(
        "--quick", action="store_true",
        help="a smoke version: 10x fewer pairs, episodes and starts and no noise rows; with "
        "--pace, one brain of 300 hex episodes, 20 starts, the old and the chosen pace only",
    )
    p_agree.add_argument(
        "--pace", action="store_true",
        help="instead: the pace sweep (decision period x acceleration: does a moving prey reach "
        "the hex move's tile?) into pace.json, pace.md and pace.png",
    )
    p_agree.add_argument(
        "--out", default="results/agreement", help="output folder (default: results/agreement)"
    )
    p_agree.set_defaults(func=cmd_agreement)

    p_demo = sub.add_parser(
        "demo", help="end-to-end demo: hand-written escape policy vs random on every map"
    )
    p_demo.add_argument("--out", default="results/demo", help="output folder")
    p_demo.add_argument(
        "--episodes", type=_EPISODES, default=1000, help="episodes per policy and map"
    )
    p_demo.add_argument("--seed", type=_SEED, default=0, help="random seed")
    p_demo.set_defaults(func=cmd_demo)

    p_sw = sub.add_parser(
        "sweep",
        help="psychiatric sweeps: how a brain parameter changes the time to stop avoiding "
        "after the reward reverses (Fig. 8's protocol) or is devalued",
        description="One or two brain parameters (a grid when two) on Fig. 8's protocol: 8000\n"
        "episodes of learning, then the reward reversed (or neutral) for 2000. Per point: the\n"
        "episodes until the prey stops escaping, and the model-based share before and after,\n"
        "with 95% intervals over the seeds. Resumable; --backend ray runs it on a cluster.",
    )
    p_sw.add_argument("--param", action="append", metavar="NAME", required=True,
                      help="brain parameter to vary: a path in the brain config or its unique "
                      "last part (kappa_modb_pos, a_alpha, b_alpha, delta_max, planner.memory, "
                      "actor_critic.alpha); give it twice for a grid")  # fmt: skip
    p_sw.add_argument("--values", action="append", metavar="V1,V2,...", required=True,
                      help="its values, comma-separated (one --values per --param)")  # fmt: skip
    for flag, name in (("--arbitrator", "arbitrator"), ("--change", "change"), ("--episodes", "episodes"),
                       ("--after", "after"), ("--seeds", "seeds"), ("--window", "window")):  # fmt: skip
        config_option(p_sw, flag, SweepConfig, name)
    p_sw.add_argument("--quick", action="store_true",
                      help="a smoke scale: 1500 + 400 episodes, 2 seeds, window 100")  # fmt: skip
    p_sw.add_argument(
        "--backend", choices=["local", "ray"], default="local", help="where runs execute"
    )
    p_sw.add_argument("--address", help="Ray cluster address (with --backend ray)")
    p_sw.add_argument("--workers", type=_WORKERS, help="worker processes (default: all cores)")
    p_sw.add_argument("--out", required=True, help="output folder (resumable)")
    p_sw.set_defaults(func=cmd_sweep)

    p_ex = sub.add_parser(
        "example-config",
        help="print an annotated example of a TOML file a flag reads (every key, its default)",
    )
    p_ex.add_argument(
        "kind",
        choices=("train", "style", "suite", "study", "robustness", "arms-race"),
        help="train: train --config; style: video --style; suite: check; study (or robustness): "
        "robustness --config; arms-race: arms-race --config",
    )
    p_ex.set_defaults(func=cmd_example_config)
    for name, sub_parser in _subparsers(parser).items():
        _add_examples(sub_parser, name)
    return parser


#: Signals received by :func:`run`'s handler (an interrupt another library re-raised as
#: its own error still ends as "interrupted", exit 130).
INTERRUPTED: list[int] = []


#: Commands whose --out folder is locked for the run by :func:`main`.
LOCKED_COMMANDS = frozenset({"train", "evolve", "demo", "agreement", "depth-study", "arms-race"})


#: Commands whose finished work survives an interrupt (rerunning them resumes).
RESUMABLE = frozenset({"paper", "readings", "reliability", "robustness", "evolve", "sweep", "arms-race"})


def _resume_hint(args: argparse.Namespace) -> str:
    out = getattr(args, "out", None)
    if args.command not in RESUMABLE or not out:
        return ""
    if args.command == "evolve":
        return f"; the last checkpoint is in {out}: rerun with --resume to continue"
    return f"; finished runs are kept in {out}: rerun the same command to resume"


#: Commands whose ``--out`` names a file (every other ``--out`` names a folder).
FILE_OUT = frozenset({"map show", "assess-pavlovian", "video"})


def check_output_flags(args: argparse.Namespace) -> None:
    """Refuse, naming the flag, an output that is a folder where a file is written (or a
    file where a folder is), or that lies under a file, before anything is made."""
    command = " ".join(filter(None, (args.command, getattr(args, "map_command", None))))
    for name, is_file in (("out", command in FILE_OUT), ("junit", True), ("gif", True),
                          ("still", True), ("subtitles", True), ("frames", False)):  # fmt: skip
        value = getattr(args, name, None)
        if not value:
            continue
        path, flag = Path(value), f"--{name}"
        if is_file and path.is_dir():
            raise ValueError(f"{flag} {path} is a folder; give the name of a file to write")
        if not is_file and path.exists() and not path.is_dir():
            raise ValueError(f"{flag} {path} is a file; give a folder to write into")
        for parent in path.parents:
            if parent.exists():
                if not parent.is_dir():
                    raise ValueError(f"{flag} {path}: {parent} is a file, not a folder")
                break


def parse(argv: Sequence[str] | None = None) -> argparse.Namespace:
    """The parsed command line, with the command's config options attached
    (``args.config_options``: what :func:`scenarios.flags.given` reads)."""
    parser = build_parser()
    args = parser.parse_args(argv)
    name = " ".join(filter(None, (args.command, getattr(args, "map_command", None))))
    args.config_options = options_of(_subparsers(parser)[name])
    if args.command in ("paper", "readings", "reliability") and args.out is None:
        args.out = str(default_out(args))  # (said in the resume message too)
    return args


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line on ``argv``; returns the exit code (0 done, 1 a check failed,
    runs failed or an internal error, 2 bad input, 130 interrupted)."""
    args = parse(argv)
    for name in ("out", "junit", "gif", "frames", "still", "subtitles", "config", "style", "tables",
                 "weights", "baseline", "artifacts"):
        if getattr(args, name, None) == "":
            print(f"robotsim: error: --{name} must not be empty", file=sys.stderr)
            return 2
    func: Handler = args.func
    try:
        log_interval()  # a bad ROBOTSIM_LOG_INTERVAL fails here, not at the first bar
        check_output_flags(args)
        if hasattr(args, "address"):
            check_address(args)  # the backend flags, and a cluster that answers
        with _cluster(args):
            if args.command in LOCKED_COMMANDS and getattr(args, "out", None):
                # a second process on the same --out folder is refused (paper, robustness
                # and readings take the same lock themselves)

                out = Path(args.out)
                check_writable(out / ".robotsim.lock")
                with folder_lock(out):
                    return func(args)
            return func(args)
    except (ConfigError, MapError, OSError, ValueError) as exc:  # WeightsError is a ValueError
        if isinstance(exc, ConfigError):  # name the flag the user typed, not the field behind it
            exc = flag_error(exc, args, args.config_options)
        print(f"robotsim: error: {_one_line(exc)}", file=sys.stderr)
        return 2
    except MemoryError:
        print("robotsim: error: out of memory (try a smaller scale)", file=sys.stderr)
        return 2
    except RunsFailed as exc:  # what finished is stored and written; the rest is retried on a rerun
        where = f" in {args.out}" if getattr(args, "out", None) else ""
        print(f"robotsim: error: {exc}{where}; rerun the same command to retry the failed ones",
              file=sys.stderr)  # fmt: skip
        return 1
    except KeyboardInterrupt as exc:
        # the signal that stopped it (a library may re-raise the interrupt as its own)
        signum = INTERRUPTED[-1] if INTERRUPTED else None
        how = " by SIGTERM" if signum == signal.SIGTERM or str(exc) == f"signal {int(signal.SIGTERM)}" else ""
        print(f"{_gap()}robotsim: interrupted{how}{_resume_hint(args)}", file=sys.stderr)
        return 130
    except Exception as exc:  # a bug: one line by default, the traceback on request
        if INTERRUPTED:  # the interrupt surfaced as another library's error
            print("robotsim: interrupted", file=sys.stderr)
            return 130
        if os.environ.get("ROBOTSIM_DEBUG"):
            raise
        print(
            f"robotsim: internal error: {type(exc).__name__}: {_one_line(exc)} "
            "(please report it; ROBOTSIM_DEBUG=1 shows the traceback)",
            file=sys.stderr,
        )
        return 1


def _cluster(args: argparse.Namespace) -> contextlib.AbstractContextManager[None]:
    """With ``--backend ray --address``: the connection to the cluster for the whole
    command, made before the command makes its output folder (a cluster that does not
    respond then leaves nothing behind); otherwise nothing (a local Ray instance starts
    when the runs do, after the inputs are checked)."""
    if getattr(args, "backend", None) == "ray" and getattr(args, "address", None):
        return ray_session("ray", args.address, None)
    return contextlib.nullcontext()


def _gap() -> str:
    """A blank line before the interrupt message in a terminal (below the ``^C`` and the
    bars); none in a log."""
    return "\n" if sys.stderr.isatty() else ""


def _one_line(exc: BaseException) -> str:
    """An exception's message on one line (some libraries' messages span several)."""
    return " ".join(str(exc).split()) or type(exc).__name__


def run() -> NoReturn:
    """The console entry point: :func:`main`, then exit with its code.

    After Ctrl-C, once the commands' own cleanup has run (partial files removed,
    ffmpeg stopped), the process ends at once instead of tearing the interpreter
    down: objects left half-built by the interrupt (a pymunk space, numba and torch
    state) were seen to crash or hang their finalizers at exit.
    """

    def _terminate(signum: int, frame: object) -> None:
        # kill / a job scheduler's SIGTERM (and Ctrl-C): unwind so partial files are
        # removed; remembered, because a library may turn the exception into its own
        # (numba does, mid-compilation)
        INTERRUPTED.append(signum)
        if defer(signum):  # inside compiled code: raised when it returns
            return
        raise KeyboardInterrupt(f"signal {signum}")

    signal.signal(signal.SIGTERM, _terminate)
    if signal.getsignal(signal.SIGINT) is signal.default_int_handler:
        signal.signal(signal.SIGINT, _terminate)
    try:
        code = main()
        # inside the try: a signal that another thread took just before main returned
        # is handled by Python only at its next check, which may fall in here
        _ignore_signals_from_here()
    except KeyboardInterrupt:  # a signal after main's own handlers, as it returned
        print(f"{_gap()}robotsim: interrupted", file=sys.stderr)
        code = 130
        _ignore_signals_from_here()
    if code == 130:
        sys.stdout.flush()
        sys.stderr.flush()
        os._exit(130)
    sys.exit(code)


def _ignore_signals_from_here() -> None:
    """Ignore Ctrl-C and SIGTERM once the command has finished (or stopped cleanly).

    A signal that lands after :func:`main` returned, while the interpreter exits, used to
    kill the process by that signal (a run whose outputs were complete reported death by
    SIGINT, rc -2): the handler's KeyboardInterrupt escaped at the top level, which
    CPython turns into death by SIGINT, and during finalisation CPython puts its
    handlers back to the default action. Ignored dispositions are left alone, so the exit
    code is the command's (``tests/test_signals_at_exit.py`` sends them at each point)."""
    for signum in (signal.SIGINT, signal.SIGTERM):
        signal.signal(signum, signal.SIG_IGN)


if __name__ == "__main__":
    run()
