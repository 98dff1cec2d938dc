"""``robotsim sweep``: psychiatric parameter sweeps on Fig. 8's protocol.

The prey (all three systems) learns for ``episodes`` under the fear reward; then the
reward changes (``reversed``: its sign flips, the paper's OCD test; ``neutral``: it is
always 0, the devaluation of Gillan et al.) for ``after`` episodes. Avoiding is escaping:
once the change makes it pointless, a prey that stops avoiding stops escaping, and its
episodes run into the window of 100 decisions. Per run:

* **decisions per episode after the change** (Fig. 8's measure: the time it takes to
  escape, censored at 100) over the first ``window`` episodes after it: the higher, the
  sooner the prey stopped avoiding;
* **episodes to stop avoiding**: the first episode after the change from which at most
  half of the next ``STOP_WINDOW`` episodes end by an escape (censored at ``after``);
* **model-based share** of steps over the last ``window`` episodes before the change and
  the first ``window`` after it.

One or two brain parameters are swept (a grid when two), each named by its path in the
brain config or by a unique last part: ``kappa_modb_pos`` (the paper's arbitrator),
``reliability.a_alpha`` / ``b_alpha`` / ``delta_max`` (the reliability-based one), ``planner.memory``
(L), ``actor_critic.alpha``. Runs go through the run store: resumable, local processes
or Ray. Writes ``sweep.csv`` (one row per run), ``sweep.json`` and ``sweep.png``.
"""

from __future__ import annotations

import dataclasses
import functools
import itertools
import json
import math
import re
import time
import types
import typing
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

import numpy as np

from controllers.agent import BrainConfig
from controllers.arbitration import ArbitratorConfig
from robotsim.config import MAX_EPISODES, MAX_SEEDS, ConfigError, check_range
from robotsim.files import folder_lock, write_text_atomic
from robotsim.hexworld import WorldConfig
from robotsim.percept import Termination
from scenarios.analysis.figures import pyplot, save_figure
from scenarios.analysis.stats import mean_ci
from scenarios.analysis.tables import write_table_csv
from scenarios.runs.backends import run_all
from scenarios.runs.spec import RunSpec
from scenarios.runs.store import RunStore

MODEL_BASED = 2


#: Episodes over which "stopped avoiding" (at most half of them escapes) is judged.
STOP_WINDOW = 10


@dataclass(frozen=True)
class SweepConfig:
    """What a sweep varies and how long each run learns."""

    params: tuple[str, ...]
    """One or two brain parameters (paths below BrainConfig, or a unique last part)."""
    values: tuple[tuple[float, ...], ...]
    """The values of each parameter (a grid when there are two)."""
    arbitrator: Literal["paper", "reliability"] = "paper"
    """The paper's arbitrator (Eq. 5) or the reliability-based one (Lee et al. 2014)."""
    change: Literal["reversed", "neutral"] = "reversed"
    """After ``episodes``: the reward's sign flips (Fig. 8) or it becomes 0 (devaluation)."""
    episodes: int = 8000
    """Episodes of learning before the change (Fig. 8: 8000)."""
    after: int = 2000
    """Episodes after the change (Fig. 8: 2000)."""
    seeds: int = 10
    """Runs per grid point (seeds 0..seeds-1)."""
    window: int = 500
    """Episodes after (and before) the change over which the decisions per episode and
    the model-based share are measured (Fig. 8's check: 500)."""

    def __post_init__(self) -> None:
        if not 1 <= len(self.params) <= 2 or len(self.values) != len(self.params):
            raise ConfigError("a sweep varies one or two parameters, each with its values")
        if len(self.params) == 2 and resolve(self.params[0])[0] == resolve(self.params[1])[0]:
            raise ConfigError(f"sweep: {resolve(self.params[0])[0]} is given twice")
        for name, vals in zip(self.params, self.values, strict=True):
            if not vals:
                raise ConfigError(f"sweep: no values for {name!r}")
            if len(set(vals)) != len(vals):
                raise ConfigError(f"sweep: repeated values for {name!r}: {list(vals)}")
            if not all(math.isfinite(v) for v in vals):
                raise ConfigError(f"sweep: values of {name!r} must be finite, got {list(vals)}")
        if self.change not in ("reversed", "neutral"):
            raise ConfigError(f"sweep: change must be 'reversed' or 'neutral', got {self.change!r}")
        if self.arbitrator not in ("paper", "reliability"):
            raise ConfigError(
                f"sweep: arbitrator must be 'paper' or 'reliability', got {self.arbitrator!r}"
            )
        check_range(self, "episodes", 1, MAX_EPISODES)
        check_range(self, "after", 1, MAX_EPISODES)
        check_range(self, "seeds", 1, MAX_SEEDS)
        check_range(self, "window", 1, 100_000)
        if self.window > min(self.episodes, self.after):
            raise ConfigError(
                f"sweep: window ({self.window}) must not exceed episodes ({self.episodes}) "
                f"or after ({self.after})"
            )


@functools.cache
def _paths(cls: type, prefix: str = "") -> dict[str, type]:
    """Every numeric leaf of a config dataclass by its dotted path, with its type."""

    out: dict[str, type] = {}
    hints = typing.get_type_hints(cls)
    for f in dataclasses.fields(cls):
        tp = hints[f.name]
        if typing.get_origin(tp) in (typing.Union, types.UnionType):  # ``float | None``
            args = [a for a in typing.get_args(tp) if a is not type(None)]
            tp = args[0] if len(args) == 1 else tp
        if dataclasses.is_dataclass(tp):
            out.update(_paths(tp, f"{prefix}{f.name}."))  # type: ignore[arg-type]
        elif tp in (int, float):
            out[f"{prefix}{f.name}"] = tp
    return out


def resolve(name: str) -> tuple[str, type]:
    """The full path and type of a sweepable brain parameter; an unknown or ambiguous
    name is an error listing the candidates."""
    paths = _paths(BrainConfig)
    if name in paths:
        return name, paths[name]
    hits = [p for p in paths if p.endswith("." + name)]
    if len(hits) == 1:
        return hits[0], paths[hits[0]]
    if hits:
        raise ConfigError(f"sweep: {name!r} is ambiguous: {', '.join(sorted(hits))}")
    raise ConfigError(f"sweep: unknown parameter {name!r}; sweepable: {', '.join(sorted(paths))}")


def _set(obj: Any, path: str, value: Any) -> Any:
    head, _, rest = path.partition(".")
    if not rest:
        return dataclasses.replace(obj, **{head: value})
    return dataclasses.replace(obj, **{head: _set(getattr(obj, head), rest, value)})


def _set_value(brain: BrainConfig, name: str, value: float) -> BrainConfig:
    """``brain`` with parameter ``name`` set to ``value``; a bad value is a ConfigError
    that names the parameter by its path (``arbitrator.rho must be <= 1.0, got 2.0``)."""
    path, tp = resolve(name)
    if tp is int and value != int(value):
        raise ConfigError(f"{path} takes integers, got {value:g}")
    try:
        return _set(brain, path, tp(value))
    except ConfigError as exc:
        field = path.rsplit(".", 1)[-1]
        msg = re.sub(r"^[A-Z]\w*: ", "", str(exc))  # ``ArbitratorConfig: a rule between fields``
        raise ConfigError(re.sub(rf"\b[A-Z]\w*\.{field}\b", path, msg)) from None


def check_value(name: str, value: float) -> None:
    """Raise :class:`~robotsim.config.ConfigError` (naming the parameter) when ``value`` is not a valid
    value of parameter ``name``."""
    _set_value(BrainConfig(), name, value)


def brain_for(cfg: SweepConfig, point: tuple[float, ...]) -> BrainConfig:
    """The three-system brain of one grid point (a bad value: a ConfigError naming it)."""
    brain = BrainConfig(arbitrator=ArbitratorConfig(kind=cfg.arbitrator))
    for name, value in zip(cfg.params, point, strict=True):
        try:
            brain = _set_value(brain, name, value)
        except ConfigError as exc:
            raise ConfigError(f"sweep: {exc}") from None
    return brain


def grid(cfg: SweepConfig) -> list[tuple[float, ...]]:
    """Every grid point (the cartesian product of the values)."""

    return list(itertools.product(*cfg.values))


def specs(cfg: SweepConfig) -> dict[tuple[float, ...], list[RunSpec]]:
    """The runs of every grid point, Fig. 8's world before and after the change."""
    world = WorldConfig(escape_distance=0.25, start_max_distance=0.25, max_steps=2000)
    changed = dataclasses.replace(world, reward=cfg.change, max_steps=100)
    out = {}
    for point in grid(cfg):
        brain = brain_for(cfg, point)
        label = ", ".join(f"{n}={v:g}" for n, v in zip(cfg.params, point, strict=True))
        out[point] = [
            RunSpec(brain, world, cfg.episodes, seed, cfg.after, changed, f"sweep/{label}/{seed}")
            for seed in range(cfg.seeds)
        ]
    return out


def measure(run: dict[str, np.ndarray], cfg: SweepConfig) -> dict[str, float]:
    """Episodes to stop avoiding after the change, and the model-based share around it."""

    n, w = cfg.episodes, cfg.window
    reason = run["reason"]
    escaped = (reason == Termination.ESCAPED_DISTANCE) | (reason == Termination.ESCAPED_HIDDEN)
    after = escaped[n:].astype(np.float64)
    k = min(STOP_WINDOW, len(after))
    rolling = np.convolve(after, np.ones(k) / k, mode="valid")  # the k episodes from each e
    stopped = np.flatnonzero(rolling <= 0.5)
    stop = float(stopped[0]) if stopped.size else float(cfg.after)
    sys_steps = run["system_steps"].astype(np.float64)

    def share(rows: np.ndarray) -> float:
        return float(rows[:, MODEL_BASED].sum() / max(1.0, rows.sum()))

    return {
        "steps_after": float(run["steps"][n : n + w].mean()),
        "stop_episodes": stop,
        "censored": float(not stopped.size),
        "mb_share_before": share(sys_steps[n - w : n]),
        "mb_share_after": share(sys_steps[n : n + w]),
        "escape_rate_after": float(after.mean()),
    }


def run_sweep(
    cfg: SweepConfig, out: Path, backend: str = "local", address: str | None = None,
    workers: int | None = None, progress: bool = True,
) -> dict[str, Any]:  # fmt: skip
    """Run (resumably) and analyse the sweep into ``out``; returns the summary."""

    all_specs = specs(cfg)  # every value is checked before any run starts
    t0 = time.perf_counter()
    with folder_lock(out):
        store = RunStore(out)
        flat = [s for runs in all_specs.values() for s in runs]
        report = run_all(flat, store, backend=backend, address=address, workers=workers,
                         progress=progress)  # fmt: skip
        rows, points = [], []
        for point, runs in all_specs.items():
            done = [s for s in runs if store.has(s)]
            per = [measure(store.load(s), cfg) for s in done]
            for spec, m in zip(done, per, strict=True):
                rows.append({**dict(zip(cfg.params, point, strict=True)), "seed": spec.seed, **m})
            summary: dict[str, Any] = {"point": list(point), "runs": len(per)}
            bounds = {"steps_after": (0.0, math.inf), "stop_episodes": (0.0, float(cfg.after)),
                      "mb_share_before": (0.0, 1.0), "mb_share_after": (0.0, 1.0)}  # fmt: skip
            for key, (low, high) in bounds.items():
                # a t interval of a bounded quantity can leave its range with few runs: clipped
                mean, lo, hi = mean_ci([r[key] for r in per]) if per else (math.nan,) * 3
                summary[key] = (mean, max(lo, low), min(hi, high))
            summary["censored"] = float(np.mean([m["censored"] for m in per])) if per else math.nan
            points.append(summary)
        result = {
            "config": dataclasses.asdict(cfg),
            "params": [resolve(p)[0] for p in cfg.params],
            "points": points,
            "runs computed / reused / failed": f"{len(report.computed)} / {len(report.reused)} / {len(report.failed)}",
            "wall time (s)": round(time.perf_counter() - t0, 1),
        }
        if rows:
            write_table_csv(out / "sweep.csv", rows)
        write_text_atomic(out / "sweep.json", json.dumps(result, indent=1, default=float))
        plot(result, out / "sweep.png")
    report.check()  # after the outputs of what finished: the command exits 1
    return result


def plot(result: dict[str, Any], path: Path) -> None:
    """One parameter: episodes to stop avoiding and the model-based share against its
    value, 95% bands; two: a heat map of the episodes to stop avoiding."""

    plt = pyplot()
    cfg = result["config"]
    params, points = result["params"], result["points"]
    change = "reward reversed" if cfg["change"] == "reversed" else "reward neutral"
    if len(params) == 1:
        x = np.array([p["point"][0] for p in points])
        fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(9.0, 3.4))
        steps = np.array([p["steps_after"] for p in points])
        ax1.plot(x, steps[:, 0], "o-", color="#3b6fb6")
        ax1.fill_between(x, steps[:, 1], steps[:, 2], color="#3b6fb6", alpha=0.25)
        ax1.set_ylabel(
            f"decisions per episode, first {cfg['window']}\nafter the change (higher: stopped "
            "avoiding sooner)"
        )
        for key, colour, label in (("mb_share_before", "#555555", "before the change"),
                                   ("mb_share_after", "#c0392b", "after the change")):  # fmt: skip
            v = np.array([p[key] for p in points])
            ax2.plot(x, v[:, 0], "o-", color=colour, label=label)
            ax2.fill_between(x, v[:, 1], v[:, 2], color=colour, alpha=0.2)
        ax2.set_ylabel(f"model-based share of steps\n({cfg['window']} episodes each side)")
        ax2.legend(fontsize=7)
        from matplotlib.ticker import NullFormatter  # matplotlib: only when a figure is drawn

        for ax in (ax1, ax2):
            ax.set_xlabel(params[0])
            if x.min() > 0 and x.max() / x.min() >= 10:
                ax.set_xscale("log")
                ax.xaxis.set_minor_formatter(NullFormatter())
            ax.set_xticks(x, [f"{v:g}" for v in x])  # the swept values, not decades
    else:
        xs = sorted({p["point"][0] for p in points})
        ys = sorted({p["point"][1] for p in points})
        z = np.full((len(ys), len(xs)), np.nan)
        for p in points:
            z[ys.index(p["point"][1]), xs.index(p["point"][0])] = p["steps_after"][0]
        fig, ax = plt.subplots(figsize=(5.5, 4.2))
        im = ax.imshow(z, origin="lower", cmap="viridis", aspect="auto")
        ax.set_xticks(range(len(xs)), [f"{v:g}" for v in xs])
        ax.set_yticks(range(len(ys)), [f"{v:g}" for v in ys])
        ax.set_xlabel(params[0])
        ax.set_ylabel(params[1])
        fig.colorbar(im, label=f"decisions per episode, first {cfg['window']} after the change")
    fig.suptitle(
        f"{cfg['arbitrator']} arbitrator, {change}: {cfg['seeds']} runs per point", fontsize=9
    )
    fig.tight_layout()
    save_figure(fig, path)
