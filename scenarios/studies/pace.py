"""A pace the robots can follow: a sweep of the decision period and the wheels'
acceleration limit, measuring whether a moving robot prey reaches the tile of the hex
world's move by the end of each decision.

One decision is one hex move: the prey drives through the (up to) two tiles of the hex
world's move in ``decision_dt`` seconds. If it cannot get there in time (it has to turn,
to speed up and to slow down, within its acceleration limit) it lands on another tile,
and the brain, whose state is tiles only, learns about a world other than the one it
plans in. For each (``decision_dt``, acceleration) cell, :func:`sweep` plays brains
trained on the hex grid, frozen, from held-out starts on the robots (noise off) and
measures per decision after the first of each episode (the robot already moving)
whether the prey's tile at the decision's end is the hex move's destination; per
episode, the decisions, the escape within the cap and the restricted mean time to
escape. The hex world's own numbers for the same brains and starts stand beside them.

The acceleration limit is the wheels' (``RobotConfig.max_wheel_accel``) times the wheel
radius, for both robots; the turning limit follows from it (``2 a / b``), and the
heading loop brakes its turns within it. :data:`CITED_ACCEL` is the
acceleration that TurtleBot3 Burger's navigation stack plans with.
"""

from __future__ import annotations

import dataclasses
import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from controllers.agent import Agent, BrainConfig
from robotsim.files import write_text_atomic
from robotsim.hexworld import HexWorld, WorldConfig
from robotsim.percept import Percept, Termination
from robotsim.physics import PhysicsConfig, PhysicsWorld
from robotsim.progress import bar as tqdm
from scenarios.analysis.figures import pyplot, save_figure
from scenarios.analysis.stats import mean_ci
from scenarios.engines.objects import StepHook, play_objects
from scenarios.engines.play import fresh_brain, play
from scenarios.studies.agreement import held_out_starts

#: Decision periods (s) of the sweep.
DECISION_DTS = (0.5, 0.7, 1.0, 1.5, 2.0)
#: Accelerations (m/s^2 at the wheels' rim) of the sweep: the old default 9, and down to 1.
ACCELS = (9.0, 5.0, 2.5, 1.0)
#: TurtleBot3 Burger's navigation configuration plans with acc_lim_x = 2.5 m/s^2
#: (ROBOTIS-GIT/turtlebot3, turtlebot3_navigation/param/dwa_local_planner_params_burger.yaml;
#: also the default of ROS's dwa_local_planner): an acceleration a small
#: differential-drive robot has.
CITED_ACCEL = 2.5
#: A robot within this distance (m) of its last waypoint has reached it (a quarter of
#: the default tile spacing).
REACHED = 0.06
#: The landing share a pace must reach to be chosen (mid-episode decisions).
LANDING_GOAL = 0.9

ESCAPES = (int(Termination.ESCAPED_DISTANCE), int(Termination.ESCAPED_HIDDEN))


@dataclass
class Cell:
    """One (decision period, acceleration) pair, over every seed's brain and start."""

    decision_dt: float
    accel: float
    """m/s^2 at the rim (both robots)."""
    landing: float
    """Share of mid-episode decisions that end on the hex move's destination tile."""
    landing_ci: tuple[float | None, float | None]
    """95% interval over the seeds' brains (``None`` with one)."""
    near: float
    """Share that end on it or one of its neighbours."""
    decisions: float
    """Mean decisions per episode."""
    escape_rate: float
    """Share of episodes escaped within the cap."""
    timeout_share: float
    rmst: float
    """Restricted mean time to escape (simulated s, a time-out counted at the cap)."""


class _Landing(StepHook):
    """Per decision after the first of an episode whose destination is clear of the
    predator (farther from it, at the decision's start and end, than the predator's
    standoff plus the prey's brake gap, where the robots cannot go by design): whether
    the prey ends on the hex move's tile, on it or a neighbour, and within
    :data:`REACHED` of its last waypoint."""

    def __init__(self) -> None:
        self.hits = self.near = self.total = self.reached = self.all = 0
        self.world: PhysicsWorld | None = None
        self.dest = -1
        self.aim = np.zeros(2)
        self.clear = True
        self.first = True

    def _clear_of_predator(self) -> bool:
        w = self.world
        assert w is not None and w.predator is not None
        qx, qy, _ = w.predator.pose()
        room = w.physics.standoff_for(w.grid.width) + w.physics.control.brake_gap
        return math.hypot(self.aim[0] - qx, self.aim[1] - qy) > room

    def episode_start(self, world: HexWorld | PhysicsWorld, first: Percept) -> None:
        assert isinstance(world, PhysicsWorld)
        self.world, self.first = world, True

    def before_step(self, percept: Percept, action: int, system: int) -> None:
        w = self.world
        assert w is not None
        path = w.tables.prey_path(percept.prey_tile, percept.predator_tile, action, w.prey_moves)
        self.dest = int(path[-1])
        self.aim = w.geometry.aim[self.dest].copy()
        self.clear = self._clear_of_predator()

    def after_step(self, percept: Percept, action: int, nxt: Percept, delta: float) -> None:
        w = self.world
        assert w is not None and w.prey is not None
        if self.first:
            self.first = False
            return
        self.all += 1
        if not (self.clear and self._clear_of_predator()):
            return
        x, y, _ = w.prey.pose()
        tile = w.grid.pose_to_tile(x, y)
        self.total += 1
        self.hits += tile == self.dest
        self.near += w.grid.hex_distance(tile, self.dest) <= 1
        self.reached += math.hypot(x - self.aim[0], y - self.aim[1]) <= REACHED


def physics_at(base: PhysicsConfig, decision_dt: float, accel: float) -> PhysicsConfig:
    """``base`` with this decision period and both robots' rim acceleration (m/s^2)."""
    return dataclasses.replace(
        base,
        decision_dt=decision_dt,
        prey=dataclasses.replace(base.prey, max_wheel_accel=accel / base.prey.wheel_radius),
        predator=dataclasses.replace(base.predator, max_wheel_accel=accel / base.predator.wheel_radius),
    )


def _episodes(agent: Agent, world: HexWorld | PhysicsWorld, starts: np.ndarray,
              hook: StepHook | None = None) -> dict[str, np.ndarray]:  # fmt: skip
    ep, _ = play_objects(agent, world, len(starts), starts=starts, learn=False, hook=hook)
    return {"steps": ep.steps, "reason": ep.reason}


def _summary(eps: list[dict[str, np.ndarray]], cap: int, dt: float) -> tuple[float, float, float, float]:
    steps = np.concatenate([e["steps"] for e in eps])
    reason = np.concatenate([e["reason"] for e in eps])
    return (float(steps.mean()), float(np.isin(reason, ESCAPES).mean()),
            float(np.mean(reason == int(Termination.TIMEOUT))), float(steps.mean() * dt))  # fmt: skip


def sweep(
    world: WorldConfig | None = None,
    base: PhysicsConfig | None = None,
    *,
    decision_dts: tuple[float, ...] = DECISION_DTS,
    accels: tuple[float, ...] = ACCELS,
    seeds: int = 5,
    train_episodes: int = 2000,
    starts: int = 100,
    progress: bool = True,
) -> dict[str, Any]:
    """Every cell of the sweep and the hex world's reference (see the module's text)."""
    world = world or WorldConfig()
    base = base or PhysicsConfig()
    brains: list[Agent] = []
    pools: list[np.ndarray] = []
    hex_eps = []
    bar = tqdm(total=seeds * (1 + len(decision_dts) * len(accels)), desc="pace", unit="cell",
               disable=not progress)  # fmt: skip
    for seed in range(seeds):
        agent, rng = fresh_brain(BrainConfig(), [seed, 31])
        play(agent, HexWorld(world, rng), train_episodes)
        agent.learning = False
        brains.append(agent)
        pools.append(held_out_starts(world, base, starts, seed))
        hex_eps.append(_episodes(agent, HexWorld(world, np.random.default_rng(seed)), pools[-1]))
        bar.update(1)
    cells: list[Cell] = []
    for dt in decision_dts:
        for accel in accels:
            ph = physics_at(base, dt, accel)
            eps, shares, near, total = [], [], 0, 0
            for seed, agent in enumerate(brains):
                hook = _Landing()
                pw = PhysicsWorld(world, ph, np.random.default_rng([seed, 32]))
                eps.append(_episodes(agent, pw, pools[seed], hook))
                shares.append(hook.hits / max(hook.total, 1))
                near += hook.near
                total += hook.total
                bar.update(1)
            m, lo, hi = mean_ci(shares)
            decisions, esc, timeouts, rmst = _summary(eps, world.max_steps, dt)
            ci = (max(lo, 0.0), min(hi, 1.0)) if len(shares) > 1 else (None, None)
            cells.append(Cell(dt, accel, m, ci, near / max(total, 1), decisions, esc, timeouts,
                              rmst))  # fmt: skip
    bar.close()
    decisions, esc, timeouts, _ = _summary(hex_eps, world.max_steps, 1.0)
    chosen = next((c for c in sorted(cells, key=lambda c: c.decision_dt)
                   if c.accel == CITED_ACCEL and c.landing >= LANDING_GOAL), None)  # fmt: skip
    return {
        "map": world.map,
        "cap": world.max_steps,
        "predator_chases": base.predator_chases,
        "seeds": seeds,
        "train_episodes": train_episodes,
        "starts": starts,
        "hex": {"decisions": decisions, "escape_rate": esc, "timeout_share": timeouts},
        "cells": [dataclasses.asdict(c) for c in cells],
        "cited_accel": CITED_ACCEL,
        "landing_goal": LANDING_GOAL,
        "chosen": None if chosen is None else {"decision_dt": chosen.decision_dt, "accel": chosen.accel},
    }


def markdown(data: dict[str, Any]) -> str:
    """The sweep as Markdown: one row per cell."""
    h = data["hex"]
    brains = f"{data['seeds']} brain{'s' if data['seeds'] != 1 else ''}"
    lines = [
        f"Pace sweep on the {data['map']} map: {brains} (all three systems, "
        f"{data['train_episodes']} hex episodes each), frozen, {data['starts']} held-out starts "
        f"each, noise off, predator chasing the prey's {data['predator_chases']} tile, cap "
        f"{data['cap']} decisions (in seconds: the cap x the decision period, per row). The hex "
        f"grid with the same brains and starts: {h['decisions']:.1f} decisions per episode, "
        f"escaped {h['escape_rate']:.3f}.",
        "",
        "Counted: every decision after the first of an episode (the robot already moving) "
        "whose destination is clear of the predator (farther from it than its standoff plus "
        "the prey's brake gap, where the robots cannot go by design); \"on it or a "
        "neighbour\": within one tile of it. The acceleration is at the wheels' rim "
        "(max_wheel_accel = a / wheel radius), for both robots.",
        "",
        "| decision period (s) | acceleration (m/s^2) | lands on the hex move's tile "
        + ("(95% interval over the brains)" if data["seeds"] > 1 else "(one brain: no interval)")
        + " | on it or a neighbour | decisions per episode | cap (s) "
        "| escaped within the cap | time-out share | restricted mean time to escape (s) |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for c in data["cells"]:
        lo, hi = c["landing_ci"]
        ci = "" if lo is None else f" [{lo:.3f}, {hi:.3f}]"
        lines.append(f"| {c['decision_dt']:g} | {c['accel']:g} | {c['landing']:.3f}{ci} | "
                     f"{c['near']:.3f} | {c['decisions']:.1f} | {data['cap'] * c['decision_dt']:g} | "
                     f"{c['escape_rate']:.3f} | {c['timeout_share']:.3f} | {c['rmst']:.1f} |")  # fmt: skip
    chosen = data["chosen"]
    lines += ["", (f"The shortest decision period at which the prey lands on the hex move's tile in "
                   f"at least {data['landing_goal']:.0%} of mid-episode decisions at "
                   f"{data['cited_accel']:g} m/s^2: "
                   + (f"{chosen['decision_dt']:g} s." if chosen else "none in the sweep."))]  # fmt: skip
    return "\n".join(lines) + "\n"


def figure(data: dict[str, Any], path: Path) -> str:
    """Heat maps over (decision period, acceleration): landing, decisions, escape, RMST."""
    plt = pyplot()
    dts = sorted({c["decision_dt"] for c in data["cells"]})
    accels = sorted({c["accel"] for c in data["cells"]})
    panels = (("landing", "lands on the hex move's tile", "viridis", "{:.2f}"),
              ("decisions", "decisions per episode", "viridis_r", "{:.0f}"),
              ("escape_rate", f"escaped within the cap ({data['cap']} decisions)", "viridis", "{:.2f}"),
              ("rmst", "restricted mean time to escape (s, to the cap)", "viridis_r", "{:.0f}"))  # fmt: skip
    fig, axes = plt.subplots(1, len(panels), figsize=(3.4 * len(panels), 3.0), squeeze=False)
    for ax, (key, title, cmap, fmt) in zip(axes[0], panels, strict=True):
        g = np.full((len(dts), len(accels)), math.nan)
        for c in data["cells"]:
            g[dts.index(c["decision_dt"]), accels.index(c["accel"])] = c[key]
        im = ax.imshow(g, origin="lower", cmap=cmap, aspect="auto")
        for i, j in np.ndindex(g.shape):
            r, gr, bl, _ = im.cmap(im.norm(g[i, j]))
            ink = "black" if 0.299 * r + 0.587 * gr + 0.114 * bl > 0.5 else "white"
            ax.text(j, i, fmt.format(g[i, j]), ha="center", va="center", fontsize=7, color=ink)
        ax.set_xticks(range(len(accels)), [f"{a:g}" for a in accels], fontsize=7)
        ax.set_yticks(range(len(dts)), [f"{d:g}" for d in dts], fontsize=7)
        ax.set_xlabel("acceleration (m/s^2)", fontsize=8)
        ax.set_ylabel("decision period (s)", fontsize=8)
        ax.set_title(title, fontsize=8)
        ax.grid(False)
        fig.colorbar(im, ax=ax, shrink=0.8)
    fig.suptitle(f"pace sweep, {data['map']} map (brighter is better in every panel; hex grid: "
                 f"{data['hex']['decisions']:.1f} decisions per episode, escaped "
                 f"{data['hex']['escape_rate']:.2f})\nthe cap is {data['cap']} decisions, so in "
                 "seconds it grows with the decision period: the rows of the two right panels "
                 "have different time limits", fontsize=9)  # fmt: skip
    fig.tight_layout()
    return save_figure(fig, path)


def report(out: Path, map_name: str = "paper", quick: bool = False, progress: bool = True,
           base: PhysicsConfig | None = None) -> str:  # fmt: skip
    """The sweep into ``out/pace.json``, ``pace.md`` and ``pace.png``; returns the Markdown."""
    # quick: 1 brain of 300 hex episodes, 20 starts, the old and the chosen pace's corners
    kw: dict[str, Any] = dict(seeds=1, train_episodes=300, starts=20, decision_dts=(0.5, 1.5),
                              accels=(9.0, 2.5)) if quick else {}  # fmt: skip
    data = sweep(WorldConfig(map=map_name), base, progress=progress, **kw)
    out.mkdir(parents=True, exist_ok=True)
    text = markdown(data)
    write_text_atomic(out / "pace.json", json.dumps(data, indent=1))
    write_text_atomic(out / "pace.md", text)
    figure(data, out / "pace.png")
    return text
