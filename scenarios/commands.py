"""What each ``robotsim`` command does: build its configs from the flags, run it, print
what it wrote.

One ``cmd_<name>(args)`` per subcommand of :mod:`scenarios.cli`, which parses the command
line, calls it and turns its errors into one line and an exit code. The options that
set config fields come with the parsed arguments (``args.config_options``, see
:mod:`scenarios.flags`), so a command never rebuilds the parser.
"""

from __future__ import annotations

import argparse
import dataclasses
import importlib.util
import json
import shutil
import sys
import textwrap
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import cv2

from controllers.agent import BrainConfig, PavlovianConfig
from controllers.arbitration import ArbitratorConfig
from controllers.evolution import EvolutionConfig, evolve
from controllers.pavlovian import shipped_weights_path
from robotsim import builtin_maps, hex_grid, load_map
from robotsim.config import ConfigError, from_mapping, load_toml
from robotsim.files import atomic_path, check_writable, write_text_atomic
from robotsim.hexworld import WorldConfig
from robotsim.physics import FaultConfig, PhysicsConfig
from robotsim.render import map_picture
from robotsim.style import PRESETS, RenderStyle
from scenarios.arms.config import ArmsRaceConfig
from scenarios.arms.race import run_arms_race
from scenarios.check.run import CheckOptions, check
from scenarios.config_examples import FOLDER
from scenarios.demo import run_demo
from scenarios.engines.multi import PredatorConfig
from scenarios.flags import given
from scenarios.paper.physics import fig8_window, markdown, run_physics_paper
from scenarios.paper.readings import QUICK_BANNER, parse_only, run_readings
from scenarios.paper.reliability import run_reliability
from scenarios.paper.reproduce import refresh_report, reproduce
from scenarios.runs.backends import check_ray_address
from scenarios.studies.agreement import report
from scenarios.studies.analyse import plural
from scenarios.studies.config import DEFAULT_STUDY, load_study
from scenarios.studies.pace import report as pace_report
from scenarios.studies.run import run_robustness
from scenarios.studies.sweep import SweepConfig, resolve, run_sweep
from scenarios.studies.sweep import check_value as check_sweep_value
from scenarios.train import TrainConfig, train_to_folder
from scenarios.video.config import VideoConfig
from scenarios.video.record import make_video, view


def cmd_map_list(args: argparse.Namespace) -> int:
    """``robotsim map list``: returns the exit code."""

    for name in builtin_maps():
        m = load_map(name)
        g = hex_grid(m)
        print(
            f"{name:8s} side {m.side:g} m, {len(m.obstacles):2d} obstacles, "
            f"{g.obstacle.mean():5.1%} obstacle tiles  {m.description}"
        )
    return 0


def cmd_map_show(args: argparse.Namespace) -> int:
    """``robotsim map show``: returns the exit code."""

    out = Path(args.out)
    if out.suffix.lower() != ".png":
        raise ValueError(f"--out {out} must end in .png")
    check_writable(out)
    img = map_picture(hex_grid(load_map(args.name)), args.size)

    with atomic_path(out) as tmp:
        ok, data = cv2.imencode(".png", img)
        if not ok:
            raise OSError(f"could not encode the image for {out}")
        tmp.write_bytes(data.tobytes())
    print(f"wrote {out}")
    return 0


def cmd_demo(args: argparse.Namespace) -> int:
    """``robotsim demo``: returns the exit code."""

    check_writable(Path(args.out) / "demo_episodes.csv")
    run_demo(Path(args.out), episodes=args.episodes, seed=args.seed)
    return 0


def cmd_train(args: argparse.Namespace) -> int:
    """``robotsim train``: returns the exit code."""

    if args.config:
        cfg = TrainConfig.from_toml(args.config)
    else:
        cfg = TrainConfig()
    options = args.config_options
    brain = cfg.brain
    brain = dataclasses.replace(
        brain,
        **given(args, options, BrainConfig),
        arbitrator=dataclasses.replace(brain.arbitrator, **given(args, options, ArbitratorConfig)),
        pavlovian=dataclasses.replace(brain.pavlovian, **given(args, options, PavlovianConfig)),
    )
    world = dataclasses.replace(cfg.world, **given(args, options, WorldConfig))
    predator = dataclasses.replace(cfg.predator, **given(args, options, PredatorConfig))
    cfg = dataclasses.replace(cfg, world=world, brain=brain, predator=predator,
                              **given(args, options, TrainConfig))  # fmt: skip
    if args.robot:
        if args.world == "hex":
            raise ValueError(f"--robot {args.robot} is a robot of the physics world: drop --world hex")
        cfg = dataclasses.replace(cfg, backend="physics", physics=cfg.physics.with_preset(args.robot))
    out = Path(args.out)
    check_writable(out / "episodes.csv")
    result = train_to_folder(cfg, out)
    e = result.episodes
    tenth = max(1, len(e.steps) // 10)
    print(
        f"{len(e.steps)} episodes, mean fear/step first 10% {e.mean_fear[:tenth].mean():.3f}, "
        f"last 10% {e.mean_fear[-tenth:].mean():.3f}; wrote {out}/episodes.csv, tables.npz, config.toml"
    )
    return 0


def cmd_evolve(args: argparse.Namespace) -> int:
    """``robotsim evolve``: returns the exit code."""

    cfg = EvolutionConfig(**given(args, args.config_options, EvolutionConfig))
    out = Path(args.out)
    check_writable(out / "checkpoint.npz")
    t0 = time.perf_counter()
    state = evolve(cfg, out, resume=args.resume)
    held = (
        f", held-out {state.best_held_out:.4f} on {cfg.held_out_starts} starts"
        if state.best_held_out > -float("inf")
        else ""
    )
    print(
        f"generation {state.generation}/{cfg.generations}: best fitness {state.best_fitness:.4f} "
        f"(mean reward per step){held}; {time.perf_counter() - t0:.1f} s; "
        f"wrote {out}/best_genome.npz, history.csv"
    )
    return 0


def cmd_assess(args: argparse.Namespace) -> int:
    """``robotsim assess-pavlovian``: returns the exit code."""

    from scenarios.studies.pavlovian import genome_summary  # torch

    path = shipped_weights_path() if args.weights == "shipped" else Path(args.weights)
    if args.out:
        check_writable(Path(args.out))
    res = genome_summary(path, n=args.starts)
    episodes = res["meta"].get("episodes", 28)
    print(f"{'prey':34s} {'fitness':>9s} {'fear/step':>10s} {'escaped':>8s} {'steps':>6s}")
    for name in ("pavlovian_training", "pavlovian", "heuristic", "random"):
        if name not in res:  # redrawn training starts: no one list to replay
            continue
        r = res[name]
        label = {
            "pavlovian_training": f"net, its {episodes} training starts",
            "pavlovian": f"net, {args.starts} held-out",
            "heuristic": "heuristic (upper ref.: exact tiles)",
        }.get(name, name)
        print(
            f"{label:34s} {r['fitness']:9.4f} {r['mean_fear_per_step']:10.3f} "
            f"{r['escape_rate']:8.1%} {r['mean_steps']:6.1f}"
        )
    if args.out:
        out = Path(args.out)
        write_text_atomic(out, json.dumps(res, indent=1))
        print(f"wrote {out}")
    return 0


def cmd_depth(args: argparse.Namespace) -> int:
    """``robotsim depth-study``: returns the exit code."""

    from scenarios.studies.pavlovian import depth_study  # torch

    out = Path(args.out)
    check_writable(out / "depth.json")
    rows = depth_study(out, args.population, args.generations, args.seed)
    print(
        f"{'net':26s} {'genes':>5s} {'train fit':>9s} {'held-out fit':>12s} {'fear/step':>9s} {'escaped':>8s}"
    )
    for r in rows:
        print(
            f"{r['net']:26s} {r['genes']:5d} {r['training_fitness']:9.4f} {r['held_out_fitness']:12.4f} "
            f"{r['held_out_mean_fear']:9.3f} {r['held_out_escape_rate']:8.1%}"
        )
    write_text_atomic(out / "depth.json", json.dumps(rows, indent=1))
    return 0


def video_config(args: argparse.Namespace) -> VideoConfig:
    """The VideoConfig of ``robotsim video`` or ``view``'s flags."""
    style = RenderStyle.load(args.style) if args.style else RenderStyle()
    if args.size:
        w, h = frame_size(args.size)
        style = dataclasses.replace(style, width=w, height=h)
    elif args.compare or args.fault_compare:  # a comparison grid is for a talk: 1080p, unless the style sizes it

        keys = load_toml(args.style, "style file") if args.style and args.style not in PRESETS else {}
        if "width" not in keys and "height" not in keys:
            style = dataclasses.replace(style, width=1920, height=1080)
    if getattr(args, "hud", None):
        style = dataclasses.replace(style, hud_preset=args.hud)
    if getattr(args, "camera", None):
        style = dataclasses.replace(style, camera=args.camera)
    if args.best and args.episodes is not None:
        raise ValueError("give --episodes N (the first N chosen) or --best N, not both")
    options = args.config_options
    physics = PhysicsConfig()
    if args.robot:
        if args.world == "hex":
            raise ValueError(f"--robot {args.robot} is a robot of the physics world: drop --world hex")
        physics = physics.with_preset(args.robot)
    if args.fault:
        try:
            physics = dataclasses.replace(physics, faults=tuple(parse_fault(text) for text in args.fault))
        except ConfigError as exc:  # two faults that contradict: say which flags
            raise ConfigError(f"--fault: {exc}".replace("PhysicsConfig.faults", "the --fault flags")) from None
    predator = PredatorConfig(**given(args, options, PredatorConfig))
    return VideoConfig(**given(args, options, VideoConfig), style=style, physics=physics, predator=predator)


def parse_fault(text: str) -> FaultConfig:
    """``--fault kind=wheel_stuck,onset=2..5,duration=3``: a FaultConfig, or a ConfigError
    naming the flag and the key."""
    data: dict[str, Any] = {}
    for item in text.split(","):
        key, sep, value = item.partition("=")
        if not sep or not key.strip():
            raise ConfigError(f"--fault {text!r}: {item!r} is not key=value (e.g. kind=wheel_stuck)")
        if key.strip() in data:
            raise ConfigError(f"--fault {text!r}: {key.strip()!r} is given twice")
        value = value.strip()
        parsed: Any = value
        try:
            if ".." in value:
                lo, hi = value.split("..", 1)
                parsed = [float(lo), float(hi)]
            else:
                parsed = float(value)
        except ValueError:
            parsed = value
        data[key.strip()] = parsed
    return from_mapping(FaultConfig, data, where="--fault")


def cmd_view(args: argparse.Namespace) -> int:
    """``robotsim view``: returns the exit code."""

    if args.subtitles is not None:
        raise ValueError("--subtitles is robotsim video's: view plays the frames live, with no "
                         "video file for subtitles to be timed to")  # fmt: skip
    res = view(video_config(args), speed=args.speed)
    print(f"{res['frames']} frames shown" + (" (quit)" if res.get("quit") else ""))
    if not res.get("quit"):
        _print_episodes(res)
    return 0


def _print_episodes(res: dict[str, Any]) -> None:
    """Each recorded episode's candidate, card and the measures behind its choice."""
    cards = res.get("panel_cards", {"": res["cards"]})
    measures = res.get("panel_measures", {"": res["measures"]})
    for n, cand in enumerate(res["candidates"]):
        said = "; ".join(f"{name}: {c[n]} ({measures[name][n]})" if name else f"{c[n]} ({measures[name][n]})"
                         for name, c in cards.items())  # fmt: skip
        print(f"  episode {n + 1} (candidate {cand}): {said}")


def cmd_video(args: argparse.Namespace) -> int:
    """``robotsim video``: returns the exit code."""

    cfg = video_config(args)
    res = make_video(cfg, args.out, gif=args.gif, frames_dir=args.frames, still=args.still,
                     still_at=args.still_at, subtitles=args.subtitles)  # fmt: skip
    where = ", ".join(str(res[k]) for k in ("mp4", "gif", "still", "subtitles") if k in res)
    if "frames_dir" in res:
        where += (", " if where else "") + f"{res['frames_dir']}/ (PNG frames)"
    print(f"{res['frames']} frames at {res['fps']:g} fps; wrote {where}")
    _print_episodes(res)
    return 0


def frame_size(text: str) -> tuple[int, int]:
    """``WxH`` as two integers, or a ValueError naming the flag."""
    try:
        w, h = (int(v) for v in text.lower().split("x"))
    except ValueError:
        raise ValueError(f"--size must look like 640x640, got {text!r}") from None
    if not (64 <= w <= 8192 and 64 <= h <= 8192):
        raise ValueError(f"--size must be 64..8192 pixels each way, got {w}x{h}")
    return w, h


def cmd_paper(args: argparse.Namespace) -> int:
    """``robotsim paper``: returns the exit code."""

    out = Path(args.out)
    check_writable(out / "report.html")
    if args.fig8_window and args.world != "physics":
        raise ValueError("--fig8-window is a check of the robots' Fig. 8: add --world physics")
    if args.seeds is not None and not args.fig8_window:
        raise ValueError("--seeds sets the runs per arm of --fig8-window only (the study has "
                         "10); add --fig8-window N or leave --seeds out")  # fmt: skip
    if args.world == "physics":
        if args.only or args.evolve:
            raise ValueError("--world physics runs every experiment with the shipped net; "
                             "leave out --only and --evolve")  # fmt: skip
        if args.fig8_window:
            fig8_window(out, args.fig8_window, args.seeds or 10, quick=args.quick, backend=args.backend,
                        address=args.address, workers=args.workers)  # fmt: skip
            print((out / "fig8_window.md").read_text())
            print(f"wrote {out / 'fig8_window.md'} and {out / 'fig8_window.json'}")
            return 0

        matrix = run_physics_paper(out, quick=args.quick, backend=args.backend,
                                   address=args.address, workers=args.workers)  # fmt: skip
        print(matrix["meta"]["scale"])
        print(markdown(matrix))
        print(f"report: {out / 'physics_report.html'}")
        return 0
    outcomes = reproduce(
        out, quick=args.quick, only=args.only, backend=args.backend, address=args.address,
        workers=args.workers, evolve=args.evolve,
    )  # fmt: skip
    print_verdicts(outcomes, out)
    print(f"report: {out / 'report.html'}")
    return 0


def print_verdicts(outcomes: Sequence[Any], out: Path) -> None:
    """The verdicts, wrapped to the terminal (never cut), under the run's scale; a quick
    run says first that its verdicts are a smoke test."""

    def _fill(text: str, width: int, **kw: Any) -> str:
        return textwrap.fill(text, width, break_on_hyphens=False, break_long_words=False, **kw)

    width = max(60, min(shutil.get_terminal_size((100, 24)).columns, 120))
    meta: dict[str, Any] = {}
    try:
        meta = json.loads((out / "outcomes.json").read_text()).get("meta", {})
    except (OSError, ValueError):
        pass
    if str(meta.get("mode", "")).startswith("quick"):
        print(_fill(
            "QUICK SMOKE RUN: far fewer episodes and runs than the paper; these verdicts are "
            "not expected to match it (make paper runs the paper scale).", width,
        ))  # fmt: skip
    for key in ("scale", "date", "version"):
        if key in meta:
            print(_fill(f"{key}: {meta[key]}", width, subsequent_indent="    "))
    for o in outcomes:
        verdict = "holds" if o.holds else "does not hold"
        print(_fill(f"{verdict:13s}  {o.title}", width, subsequent_indent=" " * 15))
        for c in o.checks:
            print(_fill(
                c.claim, width, initial_indent=f"   {'+' if c.holds else '-'} ",
                subsequent_indent="     ",
            ))  # fmt: skip


def cmd_readings(args: argparse.Namespace) -> int:
    """``robotsim readings``: returns the exit code."""

    out = Path(args.out)
    check_writable(out / "readings.json")
    parse_only(args.only)  # an unknown name fails before any work
    matrix = run_readings(out, quick=args.quick, only=args.only, backend=args.backend,
                          address=args.address, workers=args.workers)  # fmt: skip
    if args.quick:
        print(QUICK_BANNER)
    for r in matrix["readings"]:
        cells = matrix["cells"][r["name"]]
        held = [c for c in matrix["claims"] if cells.get(c, {}).get("holds")]
        na = [c for c in matrix["claims"] if cells.get(c, {}).get("applicable", True) is False]
        print(f"{r['name']:24s} holds: {', '.join(held) or 'none'}"
              + (f"  (n/a: {', '.join(na)})" if na else ""))  # fmt: skip
    print(f"matrix: {out / 'readings.md'}, .csv, .json, {out / 'readings.png'}")
    if (out / "outcomes.json").exists():

        refresh_report(out)
        print(f"report with the readings matrix: {out / 'report.html'}")
    return 0


def cmd_example_config(args: argparse.Namespace) -> int:
    """``robotsim example-config``: returns the exit code."""

    kind = "study" if args.kind == "robustness" else args.kind  # the old name still works
    sys.stdout.write((FOLDER / f"{kind}.toml").read_text(encoding="utf-8"))
    return 0


def default_out(args: argparse.Namespace) -> Path:
    """``--out``, else ``results/paper`` (``results/quick`` for a ``--quick`` run, so a smoke
    run never overwrites the paper-scale report)."""
    return Path(args.out or ("results/quick" if args.quick else "results/paper"))


def cmd_reliability(args: argparse.Namespace) -> int:
    """``robotsim reliability``: returns the exit code."""

    out = Path(args.out)
    check_writable(out / "reliability.json")
    result = run_reliability(out, quick=args.quick, backend=args.backend, address=args.address,
                             workers=args.workers)  # fmt: skip
    if args.quick:
        print("QUICK SMOKE RUN: 300 episodes and 2 seeds per normaliser, 200 episodes of P_MB; "
              "not the scale of docs/results-reliability.md (drop --quick).")  # fmt: skip
    print("chi_MF's normaliser: model-based share of steps, Fig. 5's early gain")
    for r in result["delta_max"]:
        name = f"{r['delta_max']:g}" + (" (the bound)" if r["is_bound"] else "")
        gain = r["fig5_early_gain"]
        print(f"  delta_max = {name:16s} {r['mb_share'][0]:6.1%}   {gain['mean']:+.3f} "
              f"[{gain['low']:+.3f}, {gain['high']:+.3f}]  Fig. 5 {'holds' if r['fig5_holds'] else 'no'}")  # fmt: skip
    print(f"wrote {out / 'reliability.md'}, .json, {out / 'reliability_delta_max.png'}, "
          f"{out / 'reliability_dt.png'}")  # fmt: skip
    return 0


def cmd_sweep(args: argparse.Namespace) -> int:
    """``robotsim sweep``: returns the exit code."""

    params = args.param or []
    raw = args.values or []
    if not params or len(params) != len(raw):
        raise ValueError("give --param NAME --values V1,V2,... (one --values after each --param)")
    values = []
    for name, text in zip(params, raw, strict=True):
        resolve(name)  # an unknown name fails before any work
        try:
            values.append(tuple(float(v) for v in text.split(",") if v.strip()))
        except ValueError:
            raise ValueError(
                f"--values for {name!r} must be numbers separated by commas, got {text!r}"
            ) from None
        for v in values[-1]:
            try:
                check_sweep_value(name, v)
            except ConfigError as exc:  # named as typed: the flags and the value
                raise ValueError(f"--values {text} (of --param {name}): {exc}") from None
    scale = {"episodes": 1500, "after": 400, "seeds": 2, "window": 100} if args.quick else {}
    own = given(args, args.config_options, SweepConfig)
    cfg = SweepConfig(tuple(params), tuple(values), **{**scale, **own})
    out = Path(args.out)
    check_writable(out / "sweep.json")
    result = run_sweep(cfg, out, backend=args.backend, address=args.address, workers=args.workers)
    names = result["params"]
    if args.quick:
        print("QUICK SMOKE RUN: 2 runs per point, 1500 + 400 episodes; not the scale of the "
              "docs' sweeps (docs/results-reliability.md; drop --quick for 10 runs, 8000 + 2000 episodes).")  # fmt: skip
    print(f"{' x '.join(names)}, reward {cfg.change} after {cfg.episodes} episodes ({cfg.seeds} "
          f"runs per point, 95% CI): decisions per episode over the first {cfg.window} after the "
          "change (higher: stopped avoiding sooner); episodes to stop avoiding; model-based "
          "share before -> after")  # fmt: skip
    for p in result["points"]:
        point = ", ".join(
            f"{n.split('.')[-1]}={v:g}" for n, v in zip(names, p["point"], strict=True)
        )
        m, lo, hi = p["steps_after"]
        stop = p["stop_episodes"][0]
        b, a = p["mb_share_before"][0], p["mb_share_after"][0]
        cens = f", {p['censored']:.0%} never stopped" if p["censored"] else ""
        print(f"  {point:28s} {m:6.1f} [{lo:6.1f}, {hi:6.1f}]  stop {stop:6.1f}  "
              f"{b:4.0%} -> {a:4.0%}{cens}")  # fmt: skip
    print(f"wrote {out / 'sweep.png'}, {out / 'sweep.csv'}, {out / 'sweep.json'}")
    return 0


def cmd_check(args: argparse.Namespace) -> int:
    """``robotsim check``: returns the exit code."""

    if args.artifacts and args.no_artifacts:
        raise ValueError("--artifacts and --no-artifacts contradict each other")
    path = (lambda v: Path(v) if v else None)  # noqa: E731
    opts = CheckOptions(
        junit=path(args.junit), save_baseline=path(args.save_baseline),
        baseline=path(args.baseline), confidence=args.confidence,
        artifacts=path(args.artifacts), no_artifacts=args.no_artifacts,
        seed_offset=args.seed_offset, backend=args.backend, workers=args.workers,
        address=args.address,
    )  # fmt: skip
    code, text = check(args.suite, opts=opts)
    print(text)
    return code


def cmd_robustness(args: argparse.Namespace) -> int:
    """``robotsim robustness``: returns the exit code."""

    out = Path(args.out)
    check_writable(out / "study.json")
    study = load_study(args.config or DEFAULT_STUDY)  # a bad file fails here, before any work
    small = study.scaled(args.quick)
    counts = " x ".join(plural(n, w) for n, w in ((len(small.conditions), "noise condition"),
                        (len(small.arms), "arm"), (len(small.maps), "map"), (small.seeds, "seed")))  # fmt: skip
    print(f"study {study.name!r}: {small.n_runs} runs ({counts}) into {out}")
    outcomes = run_robustness(out, quick=args.quick, backend=args.backend, address=args.address, workers=args.workers,
                              config=Path(args.config) if args.config else None)  # fmt: skip
    if args.quick:
        print("QUICK SMOKE RUN: 2 seeds, short runs, each source at its highest level only; its "
              "verdicts are not expected to match the full study (drop --quick).")  # fmt: skip
    for o in outcomes:
        print(f"{o.title}: {'holds' if o.holds else 'does not hold'}")
        for c in o.checks:
            print(f"   {'+' if c.holds else '-'} {c.claim}\n       {c.numbers}")
    print(" ".join(outcomes[0].mechanism_notes))
    figures = [f for o in outcomes for f in ([o.figure] if o.figure else [])]
    figures += [n.removeprefix("figure: ") for n in outcomes[0].notes if n.startswith("figure: ")]
    files = [*figures, "study.md", "study.json", "study_runs.csv", "study_episodes.csv.gz"]
    files += ["transfer.json"] if (out / "transfer.json").exists() and len(outcomes) > 1 else []
    print(f"wrote {', '.join(str(out / f) for f in files)}")
    parent = out.parent
    if (parent / "outcomes.json").exists():  # a paper reproduction beside it: refresh its report

        refresh_report(parent)
        print(f"report with the 'Beyond the paper' section: {parent / 'report.html'}")
    return 0


def cmd_arms_race(args: argparse.Namespace) -> int:
    """``robotsim arms-race``: returns the exit code."""

    cfg = ArmsRaceConfig.from_toml(args.config) if args.config else ArmsRaceConfig()
    if args.worlds:
        cfg = dataclasses.replace(cfg, worlds=("hex", "physics") if args.worlds == "both" else (args.worlds,))
    if args.quick:
        cfg = cfg.quick()
    cfg = dataclasses.replace(cfg, **given(args, args.config_options, ArmsRaceConfig))
    importlib.util.find_spec("stable_baselines3") or _no_sb3()
    out = Path(args.out)
    check_writable(out / "arms_race.json")
    print(f"arms race: {' and '.join(cfg.worlds)} x {plural(cfg.seeds, 'seed')} x "
          f"{plural(cfg.rounds, 'round')} (the prey {cfg.prey_episodes} episodes per round, a "
          f"predator {cfg.predator_steps} PPO decisions) into {out}")  # fmt: skip
    t0 = time.perf_counter()
    _, paths = run_arms_race(cfg, out, args.backend, args.workers, args.address)
    print(f"done in {(time.perf_counter() - t0) / 60:.1f} min")
    text = (out / "arms_race.md").read_text()
    print(text.split("## Every measurement")[0].split("\n\n", 2)[-1].rstrip())
    print(f"wrote {', '.join(str(p) for p in paths)}")
    return 0


def _no_sb3() -> bool:
    raise ValueError("robotsim arms-race trains predators with Stable-Baselines3: pip install -e '.[rl]'")


def cmd_agreement(args: argparse.Namespace) -> int:
    """``robotsim agreement``: returns the exit code."""

    load_map(args.map)  # a bad map name is reported before any work
    out = Path(args.out)
    if args.pace:
        check_writable(out / "pace.json")
        print(pace_report(out, args.map, quick=args.quick))
        print(f"wrote {out / 'pace.md'}, {out / 'pace.json'} and {out / 'pace.png'}")
        return 0
    check_writable(out / "agreement.json")
    print(report(out, args.map, args.seed, quick=args.quick))
    print(f"wrote {out / 'agreement.md'} and {out / 'agreement.json'}")
    return 0


def check_address(args: argparse.Namespace) -> None:
    """The backend flags, before any output folder is made: ``--address`` needs
    ``--backend ray``; ``--workers`` has no meaning with ``--address`` (the cluster's
    nodes decide how many runs run at once); Ray must be installed; and a cluster must
    answer at the address (an error within seconds, not Ray's minutes of retries)."""
    if args.address and args.backend != "ray":
        raise ValueError(
            f"--address {args.address} needs --backend ray (the backend is {args.backend})"
        )
    if args.backend != "ray":
        return
    if args.address and args.workers:
        raise ValueError(
            f"--workers {args.workers} does nothing with --address: the cluster's nodes decide "
            "how many runs run at once (their CPUs); leave --workers out, or drop --address "
            "to start a local Ray instance with that many workers"
        )
    if importlib.util.find_spec("ray") is None:
        raise ValueError("--backend ray needs ray: pip install 'robotsim[ray]'")
    check_ray_address(args.address)

