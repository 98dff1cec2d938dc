"""The ``robotsim`` command line."""

from __future__ import annotations

import argparse
import math
import os
import signal
import sys
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any, NoReturn

from robotsim.config import ConfigError
from robotsim.files import check_writable, write_text_atomic
from robotsim.maps import MapError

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


def _cmd_map_list(args: argparse.Namespace) -> int:
    from robotsim import builtin_maps, hex_grid, load_map

    for name in builtin_maps():
        m = load_map(name)
        g = hex_grid(m)
        print(
            f"{name:8s} side {m.side:g} m, {len(m.obstacles):2d} obstacles, "
            f"{g.obstacle.mean():5.1%} obstacle tiles  {m.description}"
        )
    return 0


def _cmd_map_show(args: argparse.Namespace) -> int:
    import cv2

    from robotsim import hex_grid, load_map
    from robotsim.render import map_picture

    out = Path(args.out)
    if out.suffix.lower() != ".png":
        raise ValueError(f"--out {out} must end in .png")
    _check_writable(out)
    img = map_picture(hex_grid(load_map(args.name)), args.size)
    from robotsim.files import atomic_path

    with atomic_path(out) as tmp:
        ok, data = cv2.imencode(".png", img)
        if not ok:
            raise OSError(f"could not encode the image for {out}")
        tmp.write_bytes(data.tobytes())
    print(f"wrote {out}")
    return 0


def _cmd_demo(args: argparse.Namespace) -> int:
    from scenarios.demo import run_demo

    _check_writable(Path(args.out) / "demo_episodes.csv")
    run_demo(Path(args.out), episodes=args.episodes, seed=args.seed)
    return 0


def _cmd_train(args: argparse.Namespace) -> int:
    import dataclasses

    from scenarios.train import TrainConfig, train_to_folder

    if args.config:
        cfg = TrainConfig.from_toml(args.config)
    else:
        cfg = TrainConfig()
    world = cfg.world
    if args.map is not None:
        world = dataclasses.replace(world, map=args.map)
    if args.max_steps is not None:
        world = dataclasses.replace(world, max_steps=args.max_steps)
    brain = cfg.brain
    if args.arbitrator is not None:
        brain = dataclasses.replace(
            brain, arbitrator=dataclasses.replace(brain.arbitrator, kind=args.arbitrator)
        )
    if args.systems is not None:
        brain = dataclasses.replace(
            brain, systems=tuple(s.strip() for s in args.systems.split(",") if s.strip())
        )
    if args.pavlovian is not None:
        brain = dataclasses.replace(
            brain, pavlovian=dataclasses.replace(brain.pavlovian, weights=args.pavlovian)
        )
    overrides: dict[str, object] = {"world": world, "brain": brain}
    if args.episodes is not None:
        overrides["episodes"] = args.episodes
    if args.seed is not None:
        overrides["seed"] = args.seed
    if args.world is not None:
        overrides["backend"] = args.world
    cfg = dataclasses.replace(cfg, **overrides)  # type: ignore[arg-type]
    out = Path(args.out)
    _check_writable(out / "episodes.csv")
    result = train_to_folder(cfg, out)
    e = result.episodes
    tenth = max(1, len(e.steps) // 10)
    print(
        f"{len(e.steps)} episodes, mean fear/step first 10% {e.mean_fear[:tenth].mean():.3f}, "
        f"last 10% {e.mean_fear[-tenth:].mean():.3f}; wrote {out}/episodes.csv, tables.npz, config.toml"
    )
    return 0


def _cmd_evolve(args: argparse.Namespace) -> int:
    import time

    from controllers.evolution import EvolutionConfig, evolve

    try:
        hidden = tuple(int(h) for h in args.hidden.split(",") if h.strip()) if args.hidden else ()
    except ValueError:
        raise ValueError(
            f"--hidden must be layer sizes such as 10 or 10,10 ('' for none), got {args.hidden!r}"
        ) from None
    elites = EvolutionConfig.__dataclass_fields__["elites"].default
    if args.population <= elites:
        raise ValueError(
            f"--population {args.population}: must be larger than the {elites} elites the GA keeps "
            "each generation"
        )
    cfg = EvolutionConfig(
        population=args.population,
        generations=args.generations,
        map=args.map,
        seed=args.seed,
        hidden_layers=hidden,
        checkpoint_every=args.checkpoint_every,
        episodes=args.episodes,
        starts=args.starts,
        held_out_every=args.held_out_every,
        held_out_starts=args.held_out_starts,
    )
    out = Path(args.out)
    _check_writable(out / "checkpoint.npz")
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


def _cmd_assess(args: argparse.Namespace) -> int:
    import json

    from controllers.pavlovian import shipped_weights_path
    from scenarios.pavlovian_report import genome_summary

    path = shipped_weights_path() if args.weights == "shipped" else Path(args.weights)
    if args.out:
        _check_writable(Path(args.out))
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


def _cmd_depth(args: argparse.Namespace) -> int:
    import json

    from scenarios.pavlovian_report import depth_study

    out = Path(args.out)
    _check_writable(out / "depth.json")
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


def _video_config(args: argparse.Namespace) -> Any:
    """The VideoConfig of ``robotsim video`` or ``view``'s flags."""
    import dataclasses

    from robotsim.render import RenderStyle
    from scenarios.video import VideoConfig

    style = RenderStyle.load(args.style) if args.style else RenderStyle()
    if args.size:
        w, h = _frame_size(args.size)
        style = dataclasses.replace(style, width=w, height=h)
    elif args.compare:  # a comparison grid is for a talk: 1080p, unless the style sizes it
        from robotsim.config import load_toml

        given = load_toml(args.style, "style file") if args.style else {}
        if "width" not in given and "height" not in given:
            style = dataclasses.replace(style, width=1920, height=1080)
    if args.best and args.episodes is not None:
        raise ValueError("give --episodes N (the first N chosen) or --best N, not both")
    fields = dict(
        world=args.world,
        map=args.map,
        systems=tuple(s.strip() for s in args.systems.split(",") if s.strip()),
        arbitrator=args.arbitrator,
        train_episodes=args.train_episodes,
        episodes=args.episodes if args.episodes is not None else 3,
        max_steps=args.max_steps,
        seed=args.seed,
        tables=args.tables or "",
        fps=args.fps,
        select=args.select,
        best=args.best,
        pool=args.pool,
        title=args.title or "",
        compare=tuple(args.compare or ()),
        reversal=args.reversal,
        reversal_episodes=args.reversal_episodes,
        style=style,
    )
    try:
        return VideoConfig(**fields)
    except ConfigError as exc:  # name the flag the user typed, not the field behind it
        import re

        flag = re.sub(r"VideoConfig\.(\w+)", lambda m: "--" + m.group(1).replace("_", "-"), str(exc))
        raise ConfigError(flag) from None


def _cmd_view(args: argparse.Namespace) -> int:
    from scenarios.video import view

    res = view(_video_config(args), speed=args.speed)
    print(f"{res['frames']} frames shown" + (" (quit)" if res.get("quit") else ""))
    return 0


def _cmd_video(args: argparse.Namespace) -> int:
    from scenarios.video import make_video

    cfg = _video_config(args)
    res = make_video(cfg, args.out, gif=args.gif, frames_dir=args.frames, still=args.still)
    where = ", ".join(str(res[k]) for k in ("mp4", "gif", "still") if k in res)
    if "frames_dir" in res:
        where += (", " if where else "") + f"{res['frames_dir']}/ (PNG frames)"
    print(f"{res['frames']} frames at {res['fps']:g} fps; wrote {where}")
    cards = res.get("panel_cards", {"": res["cards"]})
    for n, cand in enumerate(res["candidates"]):
        said = "; ".join(f"{name}: {c[n]}" if name else c[n] for name, c in cards.items())
        print(f"  episode {n + 1} (candidate {cand}): {said}")
    return 0


def _frame_size(text: str) -> tuple[int, int]:
    """``WxH`` as two integers, or a ValueError naming the flag."""
    try:
        w, h = (int(v) for v in text.lower().split("x"))
    except ValueError:
        raise ValueError(f"--size must look like 640x640, got {text!r}") from None
    if not (64 <= w <= 8192 and 64 <= h <= 8192):
        raise ValueError(f"--size must be 64..8192 pixels each way, got {w}x{h}")
    return w, h


def _cmd_paper(args: argparse.Namespace) -> int:
    from scenarios.reproduce import reproduce

    out = Path(args.out)
    _check_writable(out / "report.html")
    _check_address(args)
    if args.world == "physics":
        if args.only or args.evolve:
            raise ValueError("--world physics runs every experiment with the shipped net; "
                             "leave out --only and --evolve")  # fmt: skip
        from scenarios.physics_paper import markdown, run_physics_paper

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
    import json
    import shutil
    import textwrap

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


def _cmd_readings(args: argparse.Namespace) -> int:
    from scenarios.readings import parse_only, run_readings

    out = Path(args.out)
    _check_writable(out / "readings.json")
    _check_address(args)
    parse_only(args.only)  # an unknown name fails before any work
    matrix = run_readings(out, quick=args.quick, only=args.only, backend=args.backend,
                          address=args.address, workers=args.workers)  # fmt: skip
    for r in matrix["readings"]:
        cells = matrix["cells"][r["name"]]
        held = [c for c in matrix["claims"] if cells.get(c, {}).get("holds")]
        print(f"{r['name']:24s} holds: {', '.join(held) or 'none'}")
    print(f"matrix: {out / 'readings.md'}, {out / 'readings.png'}")
    if (out / "outcomes.json").exists():
        from scenarios.reproduce import refresh_report

        refresh_report(out)
        print(f"report with the readings matrix: {out / 'report.html'}")
    return 0


def _cmd_example_config(args: argparse.Namespace) -> int:
    from scenarios.config_examples import FOLDER

    kind = "study" if args.kind == "robustness" else args.kind  # the old name still works
    sys.stdout.write((FOLDER / f"{kind}.toml").read_text(encoding="utf-8"))
    return 0


def _cmd_sweep(args: argparse.Namespace) -> int:
    from scenarios.sweep import SweepConfig, resolve, run_sweep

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
    scale = {"episodes": 1500, "after": 400, "seeds": 2, "window": 100} if args.quick else {}
    own = {
        k: getattr(args, k)
        for k in ("episodes", "after", "seeds", "window")
        if getattr(args, k) is not None
    }
    cfg = SweepConfig(tuple(params), tuple(values), arbitrator=args.arbitrator, change=args.change,
                      **{**scale, **own})  # fmt: skip
    out = Path(args.out)
    _check_writable(out / "sweep.json")
    _check_address(args)
    result = run_sweep(cfg, out, backend=args.backend, address=args.address, workers=args.workers)
    names = result["params"]
    if args.quick:
        print("QUICK SMOKE RUN: 2 runs per point, 1500 + 400 episodes; not the scale of the "
              "README's sweeps (drop --quick for 10 runs, 8000 + 2000 episodes).")  # fmt: skip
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


def _cmd_check(args: argparse.Namespace) -> int:
    from scenarios.check import check

    if args.junit:
        junit = Path(args.junit)
        if junit.is_dir() or junit.suffix.lower() != ".xml":
            raise ValueError(f"--junit {junit} must be an .xml file name")
        _check_writable(junit)
    code, text = check(args.suite, args.junit)
    print(text)
    if args.junit:
        print(f"wrote {args.junit}")
    return code


def _cmd_robustness(args: argparse.Namespace) -> int:
    from scenarios.robustness import run_robustness
    from scenarios.study import DEFAULT_STUDY, load_study, plural

    out = Path(args.out)
    _check_writable(out / "study.json")
    _check_address(args)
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
        from scenarios.reproduce import refresh_report

        refresh_report(parent)
        print(f"report with the 'Beyond the paper' section: {parent / 'report.html'}")
    return 0


def _cmd_agreement(args: argparse.Namespace) -> int:
    from robotsim import load_map
    from scenarios.agreement import report

    load_map(args.map)  # a bad map name is reported before any work
    out = Path(args.out)
    _check_writable(out / "agreement.json")
    print(report(out, args.map, args.seed, quick=args.quick))
    print(f"wrote {out / 'agreement.md'} and {out / 'agreement.json'}")
    return 0


def _check_address(args: argparse.Namespace) -> None:
    if args.address and args.backend != "ray":
        raise ValueError(
            f"--address {args.address} needs --backend ray (the backend is {args.backend})"
        )


def _check_writable(path: Path) -> None:
    """Fail early, without creating anything, when ``path`` could not be written."""
    check_writable(path)


def version_text() -> str:
    """``robotsim 0.1.0`` plus ``(commit abc1234)`` when run from a git checkout."""
    from robotsim.version import commit, version

    c = commit()
    return f"robotsim {version()}" + (f" (commit {c})" if c else "")


#: Each subcommand's examples and the formats of the files its flags read (its --help
#: ends with them; a test checks every subcommand has one).
EXAMPLES: dict[str, str] = {
    "map list": "robotsim map list",
    "map show": "robotsim map show forest --out forest.png --size 800\n"
    "robotsim map show my_map.toml --out mine.png   # a map file: README, 'Maps are TOML files'",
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
    "robotsim video --compare ocd healthy --reversal --select contrast --out ocd.mp4   # Fig. 8\n"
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
    "check": "robotsim check                               # the packaged CI suite\n"
    "robotsim check my_suite.toml --junit results/ci.xml\n"
    "robotsim example-config suite > suite.toml   # every key of a scenario, every metric\n"
    "SUITE: a suite TOML; a scenario's brain, task and physics tables are those of train --config.",
    "robustness": "robotsim robustness --quick --out results/paper/robustness   # the default study\n"
    "robotsim robustness --config degradation --out results/paper/degradation   # a shipped study\n"
    "robotsim example-config study > study.toml   # every key of a study, annotated\n"
    "robotsim robustness --config study.toml --out results/study\n"
    "robotsim robustness --config degradation --backend ray --address auto --out results/deg\n"
    "STUDY: a study TOML (README: 'Robustness studies as data') or a shipped study's name:\n"
    "early_advantage (the default), degradation.",
    "agreement": "robotsim agreement --quick --out results/agreement\n"
    "robotsim agreement --map forest --seed 1 --out results/agreement-forest",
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
    p_vid.add_argument("--world", choices=["hex", "physics"], default="physics",
                       help="the hex grid of the paper or the pymunk robots")  # fmt: skip
    p_vid.add_argument("--systems", default="pav,mf,mb", help="comma-separated subset of pav,mf,mb")
    p_vid.add_argument("--arbitrator", choices=["paper", "reliability"], default="paper",
                       help="the paper's arbitrator (Eq. 5) or the reliability-based one "
                       "(Lee et al. 2014; the HUD shows P_MB, chi_MB, chi_MF)")  # fmt: skip
    p_vid.add_argument("--map", default="paper", help="built-in map name or map TOML path")
    p_vid.add_argument(
        "--train-episodes",
        type=_int_in(0, 10**7),
        default=3000,
        help="hex-grid learning before recording",
    )
    p_vid.add_argument(
        "--tables", help="load learned tables (tables.npz from robotsim train) instead"
    )
    p_vid.add_argument("--episodes", type=_int_in(1, 1000), default=None,
                       help="episodes to record or show (default 3)")  # fmt: skip
    p_vid.add_argument("--select", choices=["all", "escapes", "timeouts", "contrast"], default="all",
                       help="record only escapes or only time-outs of a pool of candidate "
                       "episodes (deterministic for a seed); with --compare, contrast: only "
                       "those where the first brain escapes and the others do not")  # fmt: skip
    p_vid.add_argument("--best", type=_int_in(0, 1000), default=0,
                       help="record the N best candidates instead of the first N: escapes in "
                       "which the prey ended most hidden first (then those that began in the "
                       "most danger, the quickest), then the time-outs with the least fear")  # fmt: skip
    p_vid.add_argument("--pool", type=_int_in(0, 100_000), default=0,
                       help="candidate episodes to choose from (0: max(20, 5 x episodes))")  # fmt: skip
    p_vid.add_argument("--title", help="a title card for the first 2.5 s")
    p_vid.add_argument("--compare", nargs="+", metavar="BRAIN",
                       help="2 to 4 brains side by side from the same starts, at 1920x1080: "
                       "subsets such as mf or pav,mf,mb, or healthy / ocd (Fig. 8's prey)")  # fmt: skip
    p_vid.add_argument("--reversal", action="store_true",
                       help="Fig. 8's reward reversal: learn, reverse the reward's sign, learn "
                       "--reversal-episodes more, record reversed episodes")  # fmt: skip
    p_vid.add_argument("--reversal-episodes", type=_int_in(0, 10**6), default=200,
                       help="learning after the reversal, before recording")  # fmt: skip
    p_vid.add_argument(
        "--max-steps", type=_int_in(1, 10**5), default=60, help="decisions per recorded episode"
    )
    p_vid.add_argument("--seed", type=_SEED, default=0, help="seed of training and of the episodes")
    p_vid.add_argument(
        "--fps", type=_float_in(0.0, 240.0), default=0.0,
        help="0 = real time (physics) / 30 (hex, 4 decisions a second, interpolated)",
    )  # fmt: skip
    p_vid.add_argument("--size", help="frame size WxH, e.g. 1280x720 (default 640x640; "
                       "1920x1080 with --compare)")  # fmt: skip
    p_vid.add_argument("--style", help="RenderStyle TOML file")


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
    map_sub.add_parser("list", help="list the built-in maps").set_defaults(func=_cmd_map_list)
    p_show = map_sub.add_parser("show", help="draw a map to a PNG")
    p_show.add_argument("name", help="built-in map name or map TOML path")
    p_show.add_argument("--out", required=True, help="PNG file to write")
    p_show.add_argument("--size", type=_int_in(64, 8192), default=640, help="image side in pixels")
    p_show.set_defaults(func=_cmd_map_show)

    p_train = sub.add_parser("train", help="let a prey learn and write a tidy CSV and its tables")
    p_train.add_argument("--config", help="TrainConfig TOML (flags below override it)")
    p_train.add_argument("--systems", help="comma-separated subset of pav,mf,mb (default all)")
    p_train.add_argument("--arbitrator", choices=["paper", "reliability"],
                         help="the paper's arbitrator (default) or the reliability-based one "
                         "(Lee et al. 2014; [brain.arbitrator.reliability] in --config)")  # fmt: skip
    p_train.add_argument("--map", help="built-in map or map TOML (default paper)")
    p_train.add_argument("--world", choices=["hex", "physics"], help="world backend (default hex)")
    p_train.add_argument("--episodes", type=_EPISODES, help="episodes to learn for (default 1000)")
    p_train.add_argument(
        "--max-steps", type=_int_in(0, 10**6), help="decisions per episode before timeout (200)"
    )
    p_train.add_argument("--seed", type=_SEED, help="random seed (default 0)")
    p_train.add_argument("--pavlovian", help="Pavlovian weights: shipped, random or a genome .npz")
    p_train.add_argument("--out", required=True, help="output folder")
    p_train.set_defaults(func=_cmd_train)

    p_evo = sub.add_parser(
        "evolve", help="evolve the Pavlovian net with the paper's genetic algorithm"
    )
    p_evo.add_argument(
        "--population",
        type=_int_in(5, 100_000),
        default=500,
        help="individuals (paper: 500; more than the 4 elites)",
    )
    p_evo.add_argument(
        "--generations", type=_int_in(1, 10**7), default=15000, help="generations (paper: 15000)"
    )
    p_evo.add_argument("--map", default="paper", help="built-in map or map TOML")
    p_evo.add_argument("--seed", type=_SEED, default=0, help="random seed")
    p_evo.add_argument(
        "--hidden", default="10", help="hidden layer sizes, e.g. 10 or 10,10; '' = linear"
    )
    p_evo.add_argument(
        "--checkpoint-every",
        type=_int_in(1, 10**7),
        default=250,
        help="generations between checkpoints",
    )
    p_evo.add_argument(
        "--episodes",
        type=_int_in(1, 10**6),
        default=28,
        help="training starts per genome (paper: 28)",
    )
    p_evo.add_argument(
        "--starts",
        choices=("fixed", "redraw"),
        default="fixed",
        help="fixed: drawn once and kept (paper); redraw: new starts every generation",
    )
    p_evo.add_argument(
        "--held-out-every",
        type=_int_in(0, 10**7),
        default=100,
        help="generations between held-out measurements (0: none)",
    )
    p_evo.add_argument(
        "--held-out-starts",
        type=_int_in(1, 10**6),
        default=200,
        help="held-out starts the GA measures on (a seed stream of their own)",
    )
    p_evo.add_argument(
        "--resume", action="store_true", help="continue from the checkpoint in --out"
    )
    p_evo.add_argument("--out", required=True, help="output folder")
    p_evo.set_defaults(func=_cmd_evolve)

    p_as = sub.add_parser(
        "assess-pavlovian", help="an evolved net vs random and the heuristic on held-out starts"
    )
    p_as.add_argument("--weights", default="shipped", help="genome .npz, or 'shipped'")
    p_as.add_argument("--starts", type=_int_in(1, 10**6), default=1000, help="held-out starts")
    p_as.add_argument("--out", help="JSON file to write")
    p_as.set_defaults(func=_cmd_assess)

    p_depth = sub.add_parser(
        "depth-study", help="evolve linear / 1-layer / 2-layer nets and compare them"
    )
    p_depth.add_argument("--population", type=_int_in(5, 100_000), default=500,
                         help="GA population per net (paper: 500)")  # fmt: skip
    p_depth.add_argument("--generations", type=_int_in(1, 10**7), default=15000,
                         help="GA generations per net (paper: 15000)")  # fmt: skip
    p_depth.add_argument("--seed", type=_SEED, default=0, help="seed of every GA run")
    p_depth.add_argument("--out", required=True, help="output folder (resumable)")
    p_depth.set_defaults(func=_cmd_depth)

    p_vid = sub.add_parser("video", help="record an escape video (MP4, GIF or PNG frames)")
    _video_flags(p_vid)
    p_vid.add_argument("--out", help="MP4 file to write")
    p_vid.add_argument("--gif", help="also write a GIF for slides (~10 fps, half size, at most 960 px wide)")
    p_vid.add_argument("--frames", help="also write every frame as PNG into this folder")
    p_vid.add_argument("--still", help="also write the last frame (the last outcome card) as a "
                       "small PNG, for slides")  # fmt: skip
    p_vid.set_defaults(func=_cmd_video)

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
    p_view.set_defaults(func=_cmd_view)

    p_paper = sub.add_parser(
        "paper",
        help="reproduce the paper's Figures 3-8 and Table I, with a report",
        description="Every experiment of the paper's Sec. IV at paper scale (10 runs per arm),\n"
        "resumable: about 3 minutes on a 2-core machine (2 min 41 s measured). Writes a CSV\n"
        "and a PNG per figure, table1.csv, verdicts.json and report.html to --out.",
    )
    p_paper.add_argument(
        "--quick",
        action="store_true",
        help="a smoke run (3 runs per arm, 2000 episodes; about 30 s): checks that everything "
        "runs; its verdicts are not expected to match the paper's",
    )
    p_paper.add_argument(
        "--only", help="comma-separated experiments: fig3,fig4,fig5,fig6,table1,fig7,fig8"
    )
    p_paper.add_argument(
        "--world", choices=["hex", "physics"], default="hex",
        help="physics: the experiments on the pymunk robots beside the hex grid (no noise, "
        "default noise, a hex-trained brain; 10 runs per arm, 5000 episodes; about 31 min here), "
        "written to physics_report.html",
    )  # fmt: skip
    p_paper.add_argument(
        "--backend", choices=["local", "ray"], default="local", help="where runs execute"
    )
    p_paper.add_argument("--address", help="Ray cluster address (with --backend ray)")
    p_paper.add_argument("--workers", type=_WORKERS, help="worker processes (default: all cores)")
    p_paper.add_argument(
        "--evolve", action="store_true", help="re-run the GA for Fig. 3 instead of the shipped run"
    )
    p_paper.add_argument(
        "--out", default="results/paper", help="output folder (reruns reuse finished runs)"
    )
    p_paper.set_defaults(func=_cmd_paper)

    p_read = sub.add_parser(
        "readings",
        help="which of the paper's claims hold under which reading of its ambiguities",
        description="Reruns Figs. 3-8 and Table I under each reading of the README's 'paper vs\n"
        "this implementation' table that can change a verdict (10 seeds per arm, paper scale;\n"
        "about 25 minutes on a 2-core machine) and writes the claims x readings matrix:\n"
        "readings.md, .csv, .json, .png. Run it in the folder of `robotsim paper` to reuse its\n"
        "runs (its row is then make paper's verdicts) and add the matrix to its report.",
    )
    p_read.add_argument("--quick", action="store_true",
                        help="a smoke version of the same matrix (300 episodes, 2 seeds; about a minute)")  # fmt: skip
    p_read.add_argument(
        "--only", help="comma-separated reading names (the paper's is always included)"
    )
    p_read.add_argument(
        "--backend", choices=["local", "ray"], default="local", help="where runs execute"
    )
    p_read.add_argument("--address", help="Ray cluster address (with --backend ray)")
    p_read.add_argument("--workers", type=_WORKERS, help="worker processes (default: all cores)")
    p_read.add_argument(
        "--out", default="results/paper", help="output folder (reruns reuse finished runs)"
    )
    p_read.set_defaults(func=_cmd_readings)

    p_check = sub.add_parser("check", help="run a headless scenario suite with thresholds (CI)")
    p_check.add_argument(
        "suite",
        nargs="?",
        default=None,
        help="suite TOML (default: the packaged CI suite, scenarios/ci.toml, from any folder)",
    )
    p_check.add_argument("--junit", help="write JUnit XML here")
    p_check.set_defaults(func=_cmd_check)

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
    p_rob.set_defaults(func=_cmd_robustness)

    p_agree = sub.add_parser(
        "agreement",
        help="how closely the physics world follows the hex world: one decision, contacts, transfer",
        description="One decision from 1000 (start, action) pairs in both worlds (same 7x7 area?), "
        "1000 random-prey episodes on the robots (wall contact, predator touches), and a brain "
        "trained for 20000 hex episodes played in both worlds with each noise source. About "
        "1.5 minutes. Example: robotsim agreement --map paper --out results/agreement",
    )
    p_agree.add_argument(
        "--map", default="paper", help="built-in map name or TOML path (default: paper)"
    )
    p_agree.add_argument("--seed", type=_SEED, default=0, help="random seed (default: 0)")
    p_agree.add_argument("--quick", action="store_true", help="a 10x smaller smoke version")
    p_agree.add_argument(
        "--out", default="results/agreement", help="output folder (default: results/agreement)"
    )
    p_agree.set_defaults(func=_cmd_agreement)

    p_demo = sub.add_parser(
        "demo", help="end-to-end demo: hand-written escape policy vs random on every map"
    )
    p_demo.add_argument("--out", default="results/demo", help="output folder")
    p_demo.add_argument(
        "--episodes", type=_EPISODES, default=1000, help="episodes per policy and map"
    )
    p_demo.add_argument("--seed", type=_SEED, default=0, help="random seed")
    p_demo.set_defaults(func=_cmd_demo)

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
                      "last part (kappa_modb_pos, a_alpha, b_alpha, planner.memory, "
                      "actor_critic.alpha); give it twice for a grid")  # fmt: skip
    p_sw.add_argument("--values", action="append", metavar="V1,V2,...", required=True,
                      help="its values, comma-separated (one --values per --param)")  # fmt: skip
    p_sw.add_argument("--arbitrator", choices=["paper", "reliability"], default="paper",
                      help="the paper's arbitrator or the reliability-based one")  # fmt: skip
    p_sw.add_argument("--change", choices=["reversed", "neutral"], default="reversed",
                      help="after learning, the reward's sign flips (Fig. 8) or it becomes 0 "
                      "(devaluation, Gillan et al.)")  # fmt: skip
    p_sw.add_argument(
        "--episodes", type=_EPISODES, help="episodes before the change (default 8000)"
    )
    p_sw.add_argument("--after", type=_EPISODES, help="episodes after the change (default 2000)")
    p_sw.add_argument("--seeds", type=_int_in(1, 10_000), help="runs per point (default 10)")
    p_sw.add_argument("--window", type=_int_in(1, 100_000),
                      help="episodes over which decisions and shares are measured (default 500)")  # fmt: skip
    p_sw.add_argument("--quick", action="store_true",
                      help="a smoke scale: 1500 + 400 episodes, 2 seeds, window 100")  # fmt: skip
    p_sw.add_argument(
        "--backend", choices=["local", "ray"], default="local", help="where runs execute"
    )
    p_sw.add_argument("--address", help="Ray cluster address (with --backend ray)")
    p_sw.add_argument("--workers", type=_WORKERS, help="worker processes (default: all cores)")
    p_sw.add_argument("--out", required=True, help="output folder (resumable)")
    p_sw.set_defaults(func=_cmd_sweep)

    p_ex = sub.add_parser(
        "example-config",
        help="print an annotated example of a TOML file a flag reads (every key, its default)",
    )
    p_ex.add_argument(
        "kind",
        choices=("train", "style", "suite", "study", "robustness"),
        help="train: train --config; style: video --style; suite: check; study (or robustness): "
        "robustness --config",
    )
    p_ex.set_defaults(func=_cmd_example_config)
    for name, sub_parser in _subparsers(parser).items():
        _add_examples(sub_parser, name)
    return parser


#: Signals received by :func:`run`'s handler (an interrupt another library re-raised as
#: its own error still ends as "interrupted", exit 130).
INTERRUPTED: list[int] = []

#: Commands whose --out folder is locked for the run by :func:`main`.
LOCKED_COMMANDS = frozenset({"train", "evolve", "demo", "agreement", "depth-study"})


#: Commands whose finished work survives an interrupt (rerunning them resumes).
RESUMABLE = frozenset({"paper", "readings", "robustness", "evolve", "sweep"})


def _resume_hint(args: argparse.Namespace) -> str:
    out = getattr(args, "out", None)
    if args.command not in RESUMABLE or not out:
        return ""
    if args.command == "evolve":
        return f"; the last checkpoint is in {out}: rerun with --resume to continue"
    return f"; finished runs are kept in {out}: rerun the same command to resume"


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line on ``argv``; returns the exit code (0 done, 1 a check failed or
    an internal error, 2 bad input, 130 interrupted)."""
    parser = build_parser()
    args = parser.parse_args(argv)
    for name in ("out", "junit", "gif", "frames", "still", "config", "style", "tables", "weights"):
        if getattr(args, name, None) == "":
            print(f"robotsim: error: --{name} must not be empty", file=sys.stderr)
            return 2
    func: Handler = args.func
    try:
        if args.command in LOCKED_COMMANDS and getattr(args, "out", None):
            # a second process on the same --out folder is refused (paper, robustness and
            # readings take the same lock themselves)
            from robotsim.files import folder_lock

            out = Path(args.out)
            _check_writable(out / ".robotsim.lock")
            with folder_lock(out):
                return func(args)
        return func(args)
    except (ConfigError, MapError, OSError, ValueError) as exc:  # WeightsError is a ValueError
        print(f"robotsim: error: {_one_line(exc)}", file=sys.stderr)
        return 2
    except MemoryError:
        print("robotsim: error: out of memory (try a smaller scale)", file=sys.stderr)
        return 2
    except KeyboardInterrupt as exc:
        how = " by SIGTERM" if str(exc) == f"signal {int(signal.SIGTERM)}" else ""
        print(f"\nrobotsim: interrupted{how}{_resume_hint(args)}", file=sys.stderr)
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
        from robotsim.interrupts import defer

        if defer(signum):  # inside compiled code: raised when it returns
            return
        raise KeyboardInterrupt(f"signal {signum}")

    signal.signal(signal.SIGTERM, _terminate)
    if signal.getsignal(signal.SIGINT) is signal.default_int_handler:
        signal.signal(signal.SIGINT, _terminate)
    code = main()
    if code == 130:
        sys.stdout.flush()
        sys.stderr.flush()
        os._exit(130)
    sys.exit(code)


if __name__ == "__main__":
    run()
