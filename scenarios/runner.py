"""Runs of experiments: specs, content-addressed storage, and local / Ray backends.

A :class:`RunSpec` is one learning run (a brain, a world, how long, optional
reward reversal, a seed). Its key is a hash of its config plus the seed, so the
same run requested by several figures is computed once, and an interrupted
reproduction reuses every finished run. Results are written atomically
(``.npz`` under a temporary name, then renamed), so a kill never leaves a
half-written result. A failing run is reported and does not lose the others.
"""

from __future__ import annotations

import contextlib
import dataclasses
import hashlib
import json
import os
import sys
import time
import traceback
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from dataclasses import dataclass, field
from multiprocessing import get_context
from pathlib import Path
from typing import Any, Literal

import numpy as np

from controllers.agent import Agent, BrainConfig, agent_rngs
from robotsim.config import to_mapping
from robotsim.files import atomic_path
from robotsim.hexworld import WorldConfig
from robotsim.physics import NoiseConfig, PhysicsConfig

RESULT_FORMAT = "robotsim-run/3"  # 2: the mech_* summaries of the step log; 3: the planner's own generator


@dataclass(frozen=True)
class RunSpec:
    """One learning run: ``episodes`` under ``world``, then ``reversal_episodes`` under ``reversal``."""

    brain: BrainConfig
    world: WorldConfig
    episodes: int
    seed: int
    reversal_episodes: int = 0
    reversal: WorldConfig | None = None
    label: str = ""
    """For progress messages only (not part of the key)."""
    physics: PhysicsConfig | None = None
    """Run in the physics world (the objects) instead of the hex grid."""
    pretrain_episodes: int = 0
    """Physics runs: episodes of learning on the hex grid (fused engine, ``world``'s task)
    before the physics episodes (0: the brain learns from scratch on the robots). Only
    the physics episodes are stored."""
    eval_episodes: int = 0
    """Physics runs: episodes played after the learning (and reversal) episodes with the
    brain as ``evaluation`` says; stored after them."""
    evaluation: Literal["frozen", "learning"] = "frozen"
    """``frozen``: the critic, actor and planner memory stay fixed during the evaluation
    episodes (the arbitrator's filters still follow the TD error); ``learning``: the
    brain goes on learning while it is measured."""
    initial: str = ""
    """The digest of the tables the brain starts from (``""``: a fresh brain). The arrays
    themselves are passed to :func:`execute` beside the spec (a stored run's
    ``keep_tables`` result or a ``tables.npz``)."""
    keep_tables: bool = False
    """Store the brain's tables at the end of the run (``table_*`` arrays), so that other
    runs can start from them."""

    def __post_init__(self) -> None:
        for name in ("episodes", "reversal_episodes", "pretrain_episodes", "eval_episodes"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or value < 0:
                raise ValueError(f"RunSpec.{name} must be an integer >= 0, got {value!r}")
        if self.eval_episodes and self.physics is None:
            raise ValueError("RunSpec.eval_episodes: evaluation episodes need the physics world")
        if self.episodes + self.reversal_episodes + self.eval_episodes == 0:
            raise ValueError("RunSpec: a run plays at least one episode (episodes, reversal or eval)")
        if self.evaluation not in ("frozen", "learning"):
            raise ValueError(f"RunSpec.evaluation must be 'frozen' or 'learning', got {self.evaluation!r}")

    @property
    def config_hash(self) -> str:
        """A content hash of everything that determines the run except its seed.

        Parameters the run cannot read are left out, so that adding an option does not
        orphan the runs stored before it: the reliability-based arbitrator's table and
        kind when the paper's arbitrator decides."""
        brain = to_mapping(self.brain)
        if self.brain.arbitrator.kind == "paper":
            for key in ("kind", "reliability"):
                brain["arbitrator"].pop(key, None)
        noisy = self.physics is not None and self.physics.noise != NoiseConfig()
        d = {
            "physics": to_mapping(self.physics) if self.physics is not None else None,
            # the disturbances draw from their own generator (PhysicsWorld.noise_rng) since
            # this marker; runs without noise draw nothing from it and keep their keys
            **({"noise_rng": "own"} if noisy else {}),
            **({"pretrain_episodes": self.pretrain_episodes} if self.pretrain_episodes else {}),
            **(
                {"eval_episodes": self.eval_episodes, "evaluation": self.evaluation}
                if self.eval_episodes
                else {}
            ),
            **({"initial": self.initial} if self.initial else {}),
            **({"keep_tables": True} if self.keep_tables else {}),
            "brain": brain,
            "world": to_mapping(self.world),
            "episodes": self.episodes,
            "reversal_episodes": self.reversal_episodes,
            "reversal": to_mapping(self.reversal) if self.reversal is not None else None,
            "map_digest": self.world.arena.digest,
            "format": RESULT_FORMAT,
        }
        return hashlib.sha256(json.dumps(d, sort_keys=True).encode()).hexdigest()[:16]

    @property
    def key(self) -> str:
        """The run's name in the store: config hash and seed."""
        return f"{self.config_hash}-s{self.seed}"

    @property
    def cost(self) -> float:
        """A rough relative cost, to start the longest runs first."""
        planner = "mb" in self.brain.systems
        if self.physics is not None:
            n = self.episodes + self.reversal_episodes + self.eval_episodes
            return n * (600.0 if planner else 400.0) + self.pretrain_episodes * (30.0 if planner else 1.0)
        return (self.episodes + 4 * self.reversal_episodes) * (30.0 if planner else 1.0)


def execute(spec: RunSpec, initial: dict[str, np.ndarray] | None = None) -> dict[str, np.ndarray]:
    """Run ``spec`` (in any process) and return its per-episode and per-step arrays.

    ``initial``: the tables the brain starts from, when ``spec.initial`` names some."""
    from scenarios.engine import run_hex

    if bool(spec.initial) != (initial is not None):
        raise ValueError(
            f"run {spec.label or spec.key}: spec.initial is {spec.initial!r} but "
            f"{'no' if initial is None else ''} initial tables were passed"
        )
    if spec.physics is not None:
        return _execute_physics(spec, initial)
    agent, rng = _agent_and_world_rng(spec, initial)
    parts = []
    phases = [(spec.world, spec.episodes)]
    if spec.reversal_episodes:
        assert spec.reversal is not None
        phases.append((spec.reversal, spec.reversal_episodes))
    t0 = time.perf_counter()
    for world, n in phases:
        left = n
        while left:
            k = min(left, 2000)
            ep, steps = run_hex(agent, world, rng, k, log_steps=True)
            assert steps is not None
            parts.append((ep, steps))
            left -= k
    return _result(parts, spec, t0, agent)


def _agent_and_world_rng(
    spec: RunSpec, initial: dict[str, np.ndarray] | None
) -> tuple[Agent, np.random.Generator]:
    """The run's brain (from ``initial`` when given) and its world's generator.

    A brain that starts from stored tables draws from streams split off ``[seed, 1]``,
    not ``seed``: the run that made those tables used ``seed``'s, and reusing them would
    replay its random choices."""
    from controllers.agent import apply_tables

    root = np.random.SeedSequence([spec.seed, 1] if initial is not None else spec.seed)
    world_ss, agent_ss = root.spawn(2)
    agent = Agent(spec.brain, agent_rngs(agent_ss), record=False)
    if initial is not None:
        apply_tables(agent, initial, f"the initial tables of run {spec.label or spec.key}")
    return agent, np.random.default_rng(world_ss)


def _result(
    parts: list[tuple[Any, Any]], spec: RunSpec, t0: float, agent: Agent
) -> dict[str, np.ndarray]:
    """A run's stored arrays from its phases' (episode table, step table) parts: the
    per-episode results, the mechanism summaries, for physics runs the contacts, and
    with ``keep_tables`` the brain's tables (``table_<name>``)."""
    from scenarios.engine import StepTable
    from scenarios.mechanism import summarise

    log = {
        f.name: np.concatenate([getattr(p[1], f.name) for p in parts])
        for f in dataclasses.fields(StepTable)
    }
    out = {
        "steps": np.concatenate([p[0].steps for p in parts]),
        "reward_sum": np.concatenate([p[0].reward_sum for p in parts]),
        "reason": np.concatenate([p[0].reason for p in parts]).astype(np.int8),
        "system_steps": np.concatenate([p[0].system_steps for p in parts]).astype(np.int32),
        "step_system": log["system"].astype(np.int8),
        "seconds": np.array(time.perf_counter() - t0),
    }
    if spec.physics is not None:
        out["contacts"] = np.concatenate([p[0].contacts for p in parts]).astype(np.int32)
    out.update(summarise(out["steps"], **log, arbitrator=spec.brain.arbitrator))
    if spec.keep_tables:
        from controllers.agent import table_arrays

        out.update({f"table_{k}": v for k, v in table_arrays(agent).items()})
    return out


def tables_of(result: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    """The brain's tables stored in a ``keep_tables`` run's result."""
    tables = {k[len("table_") :]: v for k, v in result.items() if k.startswith("table_")}
    if not tables:
        raise ValueError("this run's result holds no tables (it was not run with keep_tables)")
    return tables


def _execute_physics(spec: RunSpec, initial: dict[str, np.ndarray] | None) -> dict[str, np.ndarray]:
    """A physics run with the objects (after ``pretrain_episodes`` on the hex grid): the
    per-episode results and the mechanism summaries, as for a hex run, plus obstacle
    contacts; the evaluation episodes last."""
    from robotsim.physics import PhysicsWorld
    from scenarios.engine import run_hex
    from scenarios.physics_engine import run_physics
    from scenarios.physics_engine import supported as physics_fused
    from scenarios.train import _python_world

    assert spec.physics is not None
    agent, rng = _agent_and_world_rng(spec, initial)
    t0 = time.perf_counter()
    if spec.pretrain_episodes:  # a hex-trained brain: the fused engine, its own stream
        hex_rng = np.random.default_rng(np.random.SeedSequence([spec.seed, 99]))
        left = spec.pretrain_episodes
        while left:
            k = min(left, 2000)
            run_hex(agent, spec.world, hex_rng, k)
            left -= k
    phases = [(spec.world, spec.episodes)]
    if spec.reversal_episodes:
        assert spec.reversal is not None
        phases.append((spec.reversal, spec.reversal_episodes))
    if spec.eval_episodes:
        phases.append((phases[-1][0], spec.eval_episodes))
    parts = []
    for i, (world_cfg, n) in enumerate(phases):
        if not n:
            continue
        agent.learning = not (spec.eval_episodes and i == len(phases) - 1 and spec.evaluation == "frozen")
        world = PhysicsWorld(world_cfg, spec.physics, rng)
        play = run_physics if physics_fused(world) else _python_world  # the same numbers
        ep, log = play(agent, world, n, log_steps=True)
        assert log is not None
        parts.append((ep, log))
    agent.learning = True
    return _result(parts, spec, t0, agent)


class RunStore:
    """Finished runs as ``DIR/runs/<key>.npz``; writes are atomic."""

    def __init__(self, folder: Path) -> None:
        self.folder = folder / "runs"
        if self.folder.exists() and not self.folder.is_dir():
            raise OSError(f"cannot store runs in {self.folder}: it exists and is not a folder")
        self.folder.mkdir(parents=True, exist_ok=True)
        self._checked: set[str] = set()

    def path(self, spec: RunSpec) -> Path:
        """Where the run's ``.npz`` lives."""
        return self.folder / f"{spec.key}.npz"

    def has(self, spec: RunSpec) -> bool:
        """True when the run is stored and reads back; a damaged file (truncated, empty,
        another format) is named on stderr, removed, and the run counts as not done."""
        path = self.path(spec)
        if not path.exists():
            return False
        if spec.key in self._checked:
            return True
        try:
            with np.load(path, allow_pickle=False) as z:
                ok = "format" in z.files and str(z["format"]) == RESULT_FORMAT
                for name in z.files:
                    z[name]  # reads (and CRC-checks) every array
        except Exception as exc:  # any failure to read it back means: compute it again
            ok, why = False, f"{type(exc).__name__}: {exc}"
        else:
            why = "not a robotsim run file"
        if not ok:
            print(
                f"robotsim: stored run {path} is damaged ({why}); discarding and recomputing it",
                file=sys.stderr,
            )
            path.unlink(missing_ok=True)
        else:
            self._checked.add(spec.key)
        return ok

    def save(self, spec: RunSpec, arrays: dict[str, np.ndarray]) -> None:
        """Store a finished run's arrays (atomically, with the result format)."""
        target = self.path(spec)
        with atomic_path(target) as tmp, tmp.open("wb") as fh:
            np.savez_compressed(fh, format=np.array(RESULT_FORMAT), **arrays)  # type: ignore[arg-type]

    def load(self, spec: RunSpec) -> dict[str, np.ndarray]:
        """A stored run's arrays."""
        with np.load(self.path(spec), allow_pickle=False) as z:
            return {k: np.array(z[k]) for k in z.files if k != "format"}


@dataclass
class RunReport:
    """What a batch of runs did."""

    computed: list[str] = field(default_factory=list)
    reused: list[str] = field(default_factory=list)
    failed: dict[str, str] = field(default_factory=dict)


def run_all(
    specs: Sequence[RunSpec],
    store: RunStore,
    backend: str = "local",
    workers: int | None = None,
    address: str | None = None,
    progress: bool = True,
    on_done: Callable[[RunSpec], None] | None = None,
    initial_of: Callable[[RunSpec], dict[str, np.ndarray] | None] | None = None,
    desc: str = "runs",
) -> RunReport:
    """Compute every spec not yet in ``store``, longest first, on local processes or Ray.

    ``initial_of(spec)``: the tables a run with ``spec.initial`` starts from (read in this
    process and sent with the run, so Ray workers need no shared files)."""
    from robotsim.progress import bar as tqdm

    unique: dict[str, RunSpec] = {}
    for s in specs:
        unique.setdefault(s.key, s)
    report = RunReport()
    todo = []
    for s in unique.values():
        if store.has(s):
            report.reused.append(s.key)
        else:
            todo.append(s)
    todo.sort(key=lambda s: -s.cost)
    bar = tqdm(
        total=len(unique), initial=len(report.reused), desc=desc, unit="run", disable=not progress
    )

    def finish(spec: RunSpec, result: dict[str, np.ndarray] | None, error: str | None) -> None:
        if error is not None:
            report.failed[spec.key] = error
            bar.write(f"run {spec.label or spec.key} failed: {error.strip().splitlines()[-1]}")
        else:
            assert result is not None
            store.save(spec, result)
            report.computed.append(spec.key)
            if on_done is not None:
                on_done(spec)
        bar.update(1)

    if not todo:
        bar.close()
        return report
    def job(spec: RunSpec) -> tuple[RunSpec, dict[str, np.ndarray] | None]:
        return spec, (initial_of(spec) if initial_of is not None and spec.initial else None)

    if backend == "ray":
        _run_ray(todo, finish, address, workers, job)
    elif backend == "local":
        _run_local(todo, finish, workers, job)
    else:
        raise ValueError(f"unknown backend {backend!r}; use 'local' or 'ray'")
    bar.close()
    return report


Job = Callable[[RunSpec], tuple[RunSpec, "dict[str, np.ndarray] | None"]]


def _safe_execute(
    spec: RunSpec, initial: dict[str, np.ndarray] | None = None
) -> tuple[dict[str, np.ndarray] | None, str | None]:
    try:
        return execute(spec, initial), None
    except Exception:
        return None, traceback.format_exc()


def _die_with_parent(parent: int) -> None:
    """Worker initializer: exit when the parent process dies (even by kill -9), so no
    worker (each holds hundreds of MB) outlives a killed run.

    Linux delivers SIGKILL on the parent's death (``PR_SET_PDEATHSIG``); elsewhere a
    daemon thread polls the parent's pid.
    """
    import signal
    import threading

    if sys.platform.startswith("linux"):
        import ctypes

        libc = ctypes.CDLL(None, use_errno=True)
        libc.prctl(1, signal.SIGKILL, 0, 0, 0)  # PR_SET_PDEATHSIG = 1
    if os.getppid() != parent:  # the parent died before the signal was armed
        os._exit(1)

    def watch() -> None:
        while os.getppid() == parent:
            time.sleep(1.0)
        os._exit(1)

    threading.Thread(target=watch, daemon=True, name="robotsim-parent-watch").start()


def _run_local(
    todo: list[RunSpec], finish: Callable[..., None], workers: int | None, job: Job
) -> None:
    n = workers or os.cpu_count() or 1
    if n == 1 or len(todo) == 1:
        for spec in todo:
            finish(spec, *_safe_execute(*job(spec)))
        return
    # "spawn": the numba threading layer is not fork-safe; workers load the numba cache.
    import signal

    pool = ProcessPoolExecutor(
        max_workers=min(n, len(todo)),
        mp_context=get_context("spawn"),
        initializer=_die_with_parent,
        initargs=(os.getpid(),),
    )
    try:
        # Workers start with Ctrl-C ignored (a disposition they inherit): the parent alone
        # handles it and stops them, so no worker prints a KeyboardInterrupt traceback.
        previous = signal.signal(signal.SIGINT, signal.SIG_IGN)
        try:
            pending: dict[Future[Any], RunSpec] = {
                pool.submit(_safe_execute, *job(s)): s for s in todo
            }
        finally:
            signal.signal(signal.SIGINT, previous)
        while pending:
            done, _ = wait(pending, return_when=FIRST_COMPLETED)
            for fut in done:
                spec = pending.pop(fut)
                try:
                    result, error = fut.result()
                except Exception:
                    result, error = None, traceback.format_exc()
                finish(spec, result, error)
    except BaseException:
        # Interrupted: stop the workers now instead of waiting for their runs to end
        # (finished runs are stored; the others are recomputed on the next call).
        procs = list(getattr(pool, "_processes", {}).values())
        for proc in procs:
            proc.terminate()
        for proc in procs:
            proc.join(timeout=5)
        pool.shutdown(wait=True, cancel_futures=True)
        raise
    pool.shutdown(wait=True)


@contextlib.contextmanager
def ray_session(backend: str, address: str | None, workers: int | None) -> Iterator[None]:
    """One Ray connection for several :func:`run_all` calls (``backend == "ray"``; a
    no-op otherwise or when Ray is already initialised)."""
    if backend != "ray":
        yield
        return
    ray = _import_ray()
    if ray.is_initialized():
        yield
        return
    _init_ray(ray, address, workers)
    try:
        yield
    finally:
        ray.shutdown()


def _import_ray() -> Any:
    try:
        import ray
    except ImportError:
        raise RuntimeError("the Ray backend needs ray: pip install 'robotsim[ray]'") from None
    return ray


def _init_ray(ray: Any, address: str | None, workers: int | None) -> None:
    import logging

    # WARNING: Ray's "Started a local Ray instance." would land among the progress bars
    kwargs: dict[str, Any] = {"include_dashboard": False, "log_to_driver": False,
                              "logging_level": logging.WARNING}  # fmt: skip
    if address:
        kwargs["address"] = address
    elif workers:
        kwargs["num_cpus"] = workers
    ray.init(**kwargs)


def _run_ray(
    todo: list[RunSpec],
    finish: Callable[..., None],
    address: str | None,
    workers: int | None,
    job: Job,
) -> None:
    ray = _import_ray()
    started = False
    if not ray.is_initialized():
        _init_ray(ray, address, workers)
        started = True
    try:
        remote = ray.remote(_safe_execute)
        shared: dict[int, Any] = {}  # each distinct set of initial tables is put once

        def submit(spec: RunSpec) -> Any:
            _, initial = job(spec)
            if initial is None:
                return remote.remote(spec)
            if id(initial) not in shared:
                shared[id(initial)] = (ray.put(initial), initial)
            return remote.remote(spec, shared[id(initial)][0])

        refs = {submit(s): s for s in todo}
        while refs:
            ready, _ = ray.wait(list(refs), num_returns=1)
            for ref in ready:
                spec = refs.pop(ref)
                try:
                    result, error = ray.get(ref)
                except Exception:
                    result, error = None, traceback.format_exc()
                finish(spec, result, error)
    finally:
        if started:
            ray.shutdown()
