"""Hostile input through the command line: every case must end in exactly one clear line.

Each case builds its bad input in a fresh folder (large files are generated here, not
committed), runs ``robotsim ...`` in a subprocess and asserts: a non-zero exit that is
not a signal, exactly one line on stderr naming the problem, no traceback, nothing
new left in the folder, and an answer within the case's time limit.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest

TIME_LIMIT = 60.0  # s per case, on a busy 2-core machine


def _tables(tmp: Path, **change: object) -> str:
    """A tables.npz of the three-system agent with some arrays replaced."""
    from controllers.agent import Agent, BrainConfig, agent_rngs, save_tables

    agent = Agent(BrainConfig(), agent_rngs(np.random.SeedSequence(0)), record=False)
    good = tmp / "good.npz"
    save_tables(agent, good)
    with np.load(good) as z:
        arrays = {k: np.array(z[k]) for k in z.files}
    good.unlink()
    for name, value in change.items():
        arrays[name] = value(arrays[name]) if callable(value) else value  # type: ignore[operator]
    bad = tmp / "bad.npz"
    np.savez(bad, **arrays)  # type: ignore[arg-type]
    return str(bad)


def _genome(tmp: Path, **change: object) -> str:
    from controllers.pavlovian import shipped_weights_path

    with np.load(shipped_weights_path()) as z:
        arrays = {k: np.array(z[k]) for k in z.files}
    arrays.update({k: np.asarray(v) for k, v in change.items()})
    bad = tmp / "genome.npz"
    np.savez(bad, **arrays)  # type: ignore[arg-type]
    return str(bad)


def _nonempty(tmp: Path) -> str:
    (tmp / "f").mkdir()
    (tmp / "f" / "keep.txt").write_text("x")
    return str(tmp / "f")


def _write(tmp: Path, name: str, text: str) -> str:
    (tmp / name).write_text(text)
    return str(tmp / name)


def _big_polygon_map(tmp: Path) -> str:
    # ~10 MB, one polygon of 500,000 vertices (the pairwise self-intersection test
    # would take hours): refused by its size before it is parsed
    ang = np.linspace(0, 2 * np.pi, 500_000, endpoint=False)
    verts = ", ".join(f"[{5 + 4 * np.cos(a):.6f}, {5 + 4 * np.sin(a):.6f}]" for a in ang)
    return _write(
        tmp, "huge.toml", f'name = "huge"\nside = 10.0\n[[obstacles]]\nvertices = [{verts}]\n'
    )


def _npy_as_npz(tmp: Path) -> str:
    np.save(tmp / "x.npy", np.zeros(3))
    os.replace(tmp / "x.npy", tmp / "x.npz")
    return str(tmp / "x.npz")


def _checkpoint(tmp: Path) -> str:
    out = tmp / "evo"
    out.mkdir()
    (out / "checkpoint.npz").write_bytes(b"PK\x03\x04 not really a zip")
    return str(out)


def _fifo(tmp: Path) -> str:
    os.mkfifo(tmp / "c.toml")
    return str(tmp / "c.toml")


def _manifest(tmp: Path, text: str) -> str:
    out = tmp / "p"
    out.mkdir()
    (out / "manifest.json").write_text(text)
    return str(out)


def _tables_systems(tmp: Path, value: str) -> str:
    return _tables(tmp, systems=np.array(value))


def _checkpoint_at(tmp: Path, generation: int, population: int = 10) -> str:
    """A real checkpoint of a 2-generation GA, then resumed with other settings."""
    from controllers.evolution import EvolutionConfig, evolve

    out = tmp / "evo"
    evolve(EvolutionConfig(population=population, generations=generation), out, progress=False)
    return str(out)


@dataclass
class Case:
    name: str
    args: Callable[[Path], list[str]]
    needle: str
    """Text the one stderr line must contain (what is wrong, by name)."""


def _train_config(text: str) -> Callable[[Path], list[str]]:
    return lambda t: ["train", "--config", _write(t, "c.toml", text), "--episodes", "1",
                      "--out", str(t / "out")]  # fmt: skip


def _tiny_map_run(tmp: Path) -> list[str]:
    tiny = _write(tmp, "m.toml", 'name = "m"\nside = 1.0\n')
    cfg = _write(tmp, "c.toml", f'[world]\nmap = "{tiny}"\n')
    return [
        "train",
        "--world",
        "physics",
        "--config",
        cfg,
        "--episodes",
        "1",
        "--out",
        str(tmp / "o"),
    ]


def _rand_npz(tmp: Path) -> str:
    p = tmp / "junk.npz"
    p.write_bytes(np.random.default_rng(0).bytes(4096))
    return str(p)


def _bin(tmp: Path) -> Path:
    p = tmp / "b.toml"
    p.write_bytes(b"\xff\xfe\x00name")
    return p


def _npz_with_header(tmp: Path, shape: tuple[int, ...]) -> str:
    """An .npz whose one member's header claims ``shape`` (no data follows)."""
    import io
    import zipfile

    buf = io.BytesIO()
    np.lib.format.write_array_header_1_0(
        buf, {"descr": "<f8", "fortran_order": False, "shape": shape}
    )
    with zipfile.ZipFile(tmp / "h.npz", "w") as z:
        z.writestr("v.npy", buf.getvalue())
    return str(tmp / "h.npz")


def _zip_bomb(tmp: Path) -> str:
    """600 MiB of zeros that compress to under 1 MB."""
    import zipfile

    member = np.lib.format.header_data_from_array_1_0(np.zeros(1))
    member["shape"] = (600 * 2**20 // 8,)
    import io

    head = io.BytesIO()
    np.lib.format.write_array_header_1_0(head, member)
    with zipfile.ZipFile(tmp / "bomb.npz", "w", compression=zipfile.ZIP_DEFLATED) as z:
        with z.open("v.npy", "w", force_zip64=True) as fh:
            fh.write(head.getvalue())
            block = bytes(1 << 20)
            for _ in range(600):
                fh.write(block)
    return str(tmp / "bomb.npz")


def _object_npz(tmp: Path) -> str:
    np.savez(tmp / "o.npz", v=np.array([1, "a", None], dtype=object))
    return str(tmp / "o.npz")


def _checkpoint_rng(tmp: Path, state: object) -> str:
    """A real checkpoint whose generator state was edited."""
    import json

    from controllers.evolution import EvolutionConfig, evolve

    out = tmp / "evo"
    evolve(EvolutionConfig(population=10, generations=2), out, progress=False)
    with np.load(out / "checkpoint.npz") as z:
        arrays = {k: np.array(z[k]) for k in z.files}
    rng = json.loads(str(arrays["rng_state"]))
    rng["state"]["state"] = state
    arrays["rng_state"] = np.array(json.dumps(rng))
    np.savez(out / "checkpoint.npz", **arrays)  # type: ignore[arg-type]
    return str(out)


def _runs_is_a_file(tmp: Path) -> str:
    (tmp / "p").mkdir()
    (tmp / "p" / "runs").write_text("x")
    return str(tmp / "p")


CASES = [
    Case(
        "tables: mem_next out of range",
        lambda t: [
            "video",
            "--tables",
            _tables(t, mem_next=lambda a: a + 5000),
            "--out",
            str(t / "v.mp4"),
        ],
        "'mem_next' holds values outside -1..1175",
    ),
    Case(
        "tables: mem_head out of range",
        lambda t: [
            "video",
            "--tables",
            _tables(t, mem_head=lambda a: a - 7),
            "--out",
            str(t / "v.mp4"),
        ],
        "'mem_head' holds values outside 0..3",
    ),
    Case(
        "tables: mem_n as floats",
        lambda t: [
            "video",
            "--tables",
            _tables(t, mem_n=lambda a: a + 0.5),
            "--out",
            str(t / "v.mp4"),
        ],
        "'mem_n' must hold integers",
    ),
    Case(
        "tables: complex critic",
        lambda t: ["video", "--tables", _tables(t, v=lambda a: a + 1j), "--out", str(t / "v.mp4")],
        "'v' must hold real numbers",
    ),
    Case(
        "tables: NaN actor",
        lambda t: [
            "video",
            "--tables",
            _tables(t, pref=lambda a: a * np.nan),
            "--out",
            str(t / "v.mp4"),
        ],
        "'pref' holds NaN",
    ),
    Case(
        "tables: a .npy renamed .npz",
        lambda t: ["video", "--tables", _npy_as_npz(t), "--out", str(t / "v.mp4")],
        "single .npy array",
    ),
    Case(
        "tables: empty file",
        lambda t: ["video", "--tables", _write(t, "e.npz", ""), "--out", str(t / "v.mp4")],
        "e.npz: corrupted",
    ),
    Case(
        "genome: meta is a list",
        lambda t: [
            "assess-pavlovian",
            "--weights",
            _genome(t, meta=json.dumps([1, 2])),
            "--starts",
            "5",
        ],
        "'meta' must be a JSON object",
    ),
    Case(
        "genome: hidden sizes as floats",
        lambda t: [
            "assess-pavlovian",
            "--weights",
            _genome(t, hidden=np.array([10.7])),
            "--starts",
            "5",
        ],
        "'hidden' must hold integers",
    ),
    Case(
        "genome: meta names a path",
        lambda t: [
            "assess-pavlovian",
            "--weights",
            _genome(t, meta=json.dumps({"map": "/etc/passwd"})),
            "--starts",
            "5",
        ],
        "not a built-in map",
    ),
    Case(
        "assess-pavlovian --starts 0",
        lambda t: ["assess-pavlovian", "--starts", "0"],
        "--starts: must be in 1..",
    ),
    Case(
        "demo --episodes 0",
        lambda t: ["demo", "--episodes", "0", "--out", str(t / "d")],
        "--episodes: must be in 1..",
    ),
    Case(
        "map show --size 0",
        lambda t: ["map", "show", "paper", "--size", "0", "--out", str(t / "m.png")],
        "--size",
    ),
    Case(
        "map show --size 100000",
        lambda t: ["map", "show", "paper", "--size", "100000", "--out", str(t / "m.png")],
        "--size",
    ),
    Case(
        "map show --out m.txt",
        lambda t: ["map", "show", "paper", "--out", str(t / "m.txt")],
        "must end in .png",
    ),
    Case(
        "map show: 500k-vertex polygon",
        lambda t: ["map", "show", _big_polygon_map(t), "--out", str(t / "m.png")],
        "more than the limit of 1,048,576",
    ),
    Case(
        "map: side 1e300",
        lambda t: [
            "map",
            "show",
            _write(t, "s.toml", 'name = "s"\nside = 1e300\n'),
            "--out",
            str(t / "m.png"),
        ],
        "'side' must be a number of metres in 1..1000",
    ),
    Case(
        "map: side 5e-324",
        lambda t: [
            "map",
            "show",
            _write(t, "s.toml", 'name = "s"\nside = 5e-324\n'),
            "--out",
            str(t / "m.png"),
        ],
        "'side' must be a number of metres in 1..1000",
    ),
    Case(
        "map: binary file",
        lambda t: ["map", "show", str(_bin(t)), "--out", str(t / "m.png")],
        "not UTF-8",
    ),
    Case(
        "evolve --population 100000000",
        lambda t: ["evolve", "--population", "100000000", "--out", str(t / "e")],
        "--population",
    ),
    Case(
        "evolve --resume, corrupted checkpoint",
        lambda t: [
            "evolve",
            "--population",
            "10",
            "--generations",
            "2",
            "--resume",
            "--out",
            _checkpoint(t),
        ],
        "checkpoint.npz: corrupted",
    ),
    Case(
        "world.tiles_across = 200",
        _train_config("[world]\ntiles_across = 200\n"),
        "more than the limit of 4.0 GiB",
    ),
    Case(
        "noise.slip_lateral = inf",
        _train_config('backend = "physics"\n[physics.noise]\nslip_lateral = inf\n'),
        "slip_lateral must be a finite number",
    ),
    Case(
        "arbitrator.rho = nan",
        _train_config("[brain.arbitrator]\nrho = nan\n"),
        "rho must be a finite number",
    ),
    Case(
        "noise.wheel_speed = nan",
        _train_config('backend = "physics"\n[physics.noise]\nwheel_speed = nan\n'),
        "wheel_speed must be a finite number",
    ),
    Case(
        "physics.prey.radius = nan",
        _train_config('backend = "physics"\n[physics.prey]\nradius = nan\n'),
        "radius must be a finite number",
    ),
    Case(
        "physics.penetration_tolerance = nan",
        _train_config('backend = "physics"\n[physics]\npenetration_tolerance = nan\n'),
        "penetration_tolerance must be a finite number",
    ),
    Case(
        "physics.standoff = -1",
        _train_config('backend = "physics"\n[physics]\nstandoff = -1.0\n'),
        "standoff must be > 0",
    ),
    Case(
        "physics.sensor.beams = 0",
        _train_config('backend = "physics"\n[physics.sensor]\nbeams = 0\n'),
        "beams must be >= 1",
    ),
    Case("unknown key", _train_config("[world]\ntile_across = 42\n"), "unknown key 'tile_across'"),
    Case(
        "train --seed -1",
        lambda t: ["train", "--seed", "-1", "--out", str(t / "o")],
        "--seed must be >= 0, got -1",
    ),
    Case(
        "paper --workers -1",
        lambda t: ["paper", "--workers", "-1", "--out", str(t / "p")],
        "--workers",
    ),
    Case(
        "video --fps nan", lambda t: ["video", "--fps", "nan", "--out", str(t / "v.mp4")], "--fps"
    ),
    Case(
        "video --size 0x0",
        lambda t: ["video", "--size", "0x0", "--out", str(t / "v.mp4")],
        "--size must be 64..8192 pixels each way",
    ),
    Case("check --junit DIR", lambda t: ["check", "--junit", str(t)], "is a folder; give the name of a file"),
    Case(
        "check: threshold without bounds",
        lambda t: [
            "check",
            _write(
                t, "s.toml", '[[scenario]]\nname = "a"\n[scenario.thresholds]\nescape_rate = {}\n'
            ),
        ],
        "thresholds.escape_rate",
    ),
    Case(
        "robustness --config transfer_starts = 0",
        lambda t: [
            "robustness",
            "--config",
            _write(t, "r.toml", '[[arms]]\nname = "a"\nsystems = ["mf"]\n' + "[transfer]\nstarts = 0\n"),
            "--out",
            str(t / "r"),
        ],
        "starts must be >= 1",
    ),
    Case(
        "robustness --config bad noise level",
        lambda t: [
            "robustness",
            "--config",
            _write(t, "r.toml", '[[arms]]\nname = "a"\nsystems = ["mf"]\n' + "[noise.levels]\nwheel_speed = [0.1, -2.0]\n"),
            "--out",
            str(t / "r"),
        ],
        "r.toml: noise.levels.wheel_speed: levels must be > 0",
    ),
    Case(
        "config is a FIFO",
        lambda t: ["train", "--config", _fifo(t), "--out", str(t / "o")],
        "is not a regular file",
    ),
    Case(
        "config is a folder",
        lambda t: ["train", "--config", str(t), "--out", str(t / "o")],
        "is a folder",
    ),
    Case(
        "config is not UTF-8",
        lambda t: ["train", "--config", str(_bin(t)), "--out", str(t / "o")],
        "b.toml: not UTF-8",
    ),
    Case(
        "style is not UTF-8",
        lambda t: ["video", "--style", str(_bin(t)), "--out", str(t / "v.mp4")],
        "style file",
    ),
    Case(
        "genome: random bytes",
        lambda t: ["assess-pavlovian", "--weights", _rand_npz(t)],
        "neither a zip archive nor a .npy array",
    ),
    Case(
        "tables: 'systems' is a number",
        lambda t: ["video", "--tables", _tables_systems(t, "5"), "--out", str(t / "v.mp4")],
        "'systems' must be a JSON list",
    ),
    Case(
        "tables: 'systems' is a string",
        lambda t: ["video", "--tables", _tables_systems(t, '"pav"'), "--out", str(t / "v.mp4")],
        "'systems' must be a JSON list",
    ),
    Case(
        "tables: genome of the wrong length",
        lambda t: [
            "video",
            "--tables",
            _tables(t, pav_genome=lambda a: a[:-1]),
            "--out",
            str(t / "v.mp4"),
        ],
        "'pav_genome' has shape",
    ),
    Case(
        "tables: NaN genome",
        lambda t: [
            "video",
            "--tables",
            _tables(t, pav_genome=lambda a: a * np.nan),
            "--out",
            str(t / "v.mp4"),
        ],
        "'pav_genome' holds NaN",
    ),
    Case(
        "paper: manifest.json is a list",
        lambda t: ["paper", "--quick", "--out", _manifest(t, "[1, 2]")],
        "manifest.json is corrupted",
    ),
    Case(
        "paper: manifest.json is a number",
        lambda t: ["paper", "--quick", "--out", _manifest(t, "7")],
        "manifest.json is corrupted",
    ),
    Case(
        "paper --only ','",
        lambda t: ["paper", "--only", ",", "--out", str(t / "p")],
        "names no experiment",
    ),
    Case(
        "paper --address without ray",
        lambda t: ["paper", "--address", "1.2.3.4:6379", "--out", str(t / "p")],
        "needs --backend ray",
    ),
    Case(
        "robustness --address without ray",
        lambda t: ["robustness", "--address", "1.2.3.4:6379", "--out", str(t / "r")],
        "needs --backend ray",
    ),
    Case(
        "robustness seeds = 10**12",
        lambda t: [
            "robustness",
            "--config",
            _write(t, "r.toml", "seeds = 1000000000000\n" + '[[arms]]\nname = "a"\nsystems = ["mf"]\n'),
            "--out",
            str(t / "r"),
        ],
        "seeds must be <= 10000",
    ),
    Case(
        "robustness: a study without arms",
        lambda t: [
            "robustness",
            "--config",
            _write(t, "r.toml", 'name = "no arms"\n'),
            "--out",
            str(t / "r"),
        ],
        "a study needs at least one arm",
    ),
    Case(
        "check: eval_episodes = 10**12",
        lambda t: [
            "check",
            _write(
                t,
                "s.toml",
                'name = "s"\n[[scenario]]\nname = "a"\n'
                "eval_episodes = 1000000000000\nthresholds = { escape_rate = { min = 0.1 } }\n",
            ),
        ],
        "eval_episodes must be <=",
    ),
    Case(
        "train: seed beyond 2**63",
        _train_config("seed = 18446744073709551616\n"),
        "seed must be <=",
    ),
    Case(
        "train: [physics] with the hex backend",
        _train_config("[physics]\niterations = 20\n"),
        "the backend is 'hex'",
    ),
    Case(
        "train: starts beyond the escape distance",
        _train_config("[world]\nstart_max_distance = 0.8\n"),
        "must not exceed escape_distance",
    ),
    Case("train: robots on a 1 m map", _tiny_map_run, "wider than 3 hex tiles"),
    Case(
        "evolve --hidden abc",
        lambda t: ["evolve", "--hidden", "abc", "--out", str(t / "e")],
        "argument --hidden: must be an integer, got 'abc'",
    ),
    Case(
        "evolve --resume past --generations",
        lambda t: [
            "evolve",
            "--resume",
            "--population",
            "10",
            "--generations",
            "1",
            "--out",
            _checkpoint_at(t, 2),
        ],
        "resume with --generations 2 or more",
    ),
    Case(
        "evolve --resume with another population",
        lambda t: [
            "evolve",
            "--resume",
            "--population",
            "12",
            "--generations",
            "3",
            "--out",
            _checkpoint_at(t, 2),
        ],
        "holds a population of 10 genomes",
    ),
    Case(
        "video --frames into a non-empty folder",
        lambda t: ["video", "--frames", _nonempty(t), "--episodes", "1"],
        "must be a new or empty folder",
    ),
    Case(
        "tables: a header claiming 8 TB",
        lambda t: [
            "video",
            "--tables",
            _npz_with_header(t, (10**6, 10**6)),
            "--out",
            str(t / "v.mp4"),
        ],
        "declares shape (1000000, 1000000)",
    ),
    Case(
        "tables: a 600 MiB zip bomb",
        lambda t: ["video", "--tables", _zip_bomb(t), "--out", str(t / "v.mp4")],
        "more than 512 MiB once decompressed",
    ),
    Case(
        "genome: an object array",
        lambda t: ["assess-pavlovian", "--weights", _object_npz(t)],
        "holds Python objects",
    ),
    Case(
        "evolve --resume: generator state out of range",
        lambda t: [
            "evolve",
            "--resume",
            "--population",
            "10",
            "--generations",
            "3",
            "--out",
            _checkpoint_rng(t, -1),
        ],
        "unreadable generator state",
    ),
    Case(
        "evolve --resume: generator state too large",
        lambda t: [
            "evolve",
            "--resume",
            "--population",
            "10",
            "--generations",
            "3",
            "--out",
            _checkpoint_rng(t, 10**40),
        ],
        "unreadable generator state",
    ),
    Case(
        "evolve --hidden 1000000",
        lambda t: ["evolve", "--hidden", "1000000", "--out", str(t / "e")],
        "sizes of 1..1000 neurons",
    ),
    Case(
        "train --out ''",
        lambda t: ["train", "--out", "", "--episodes", "1"],
        "--out must not be empty",
    ),
    Case(
        "train --out /proc/x",
        lambda t: ["train", "--out", "/proc/robotsim_x", "--episodes", "1"],
        "does not take new files",
    ),
    Case(
        "video --out /proc/v.mp4",
        lambda t: ["video", "--out", "/proc/v.mp4"],
        "does not take new files",
    ),
    Case(
        "train --episode (an abbreviation)",
        lambda t: ["train", "--episode", "1", "--out", str(t / "o")],
        "unrecognized arguments: --episode",
    ),
    Case(
        "check: threshold min above max",
        lambda t: [
            "check",
            _write(
                t,
                "s.toml",
                'name = "s"\n[[scenario]]\nname = "a"\n'
                "thresholds = { escape_rate = { min = 0.9, max = 0.1 } }\n",
            ),
        ],
        "is above its max",
    ),
    Case(
        "check: negative seed",
        lambda t: [
            "check",
            _write(
                t,
                "s.toml",
                'name = "s"\n[[scenario]]\nname = "a"\nseed = -1\n'
                "thresholds = { escape_rate = { min = 0.1 } }\n",
            ),
        ],
        "seed must be >= 0",
    ),
    Case(
        "robustness: a level listed twice",
        lambda t: [
            "robustness",
            "--config",
            _write(t, "r.toml", '[[arms]]\nname = "a"\nsystems = ["mf"]\n' + "[noise.levels]\nwheel_speed = [0.1, 0.1]\n"),
            "--out",
            str(t / "r"),
        ],
        "lists a level twice",
    ),
    Case(
        "robustness: level 0 listed",
        lambda t: [
            "robustness",
            "--config",
            _write(t, "r.toml", '[[arms]]\nname = "a"\nsystems = ["mf"]\n' + "[noise.levels]\nwheel_speed = [0.0, 0.1]\n"),
            "--out",
            str(t / "r"),
        ],
        "level 0, no noise, is always",
    ),
    Case(
        "paper: runs/ is a file",
        lambda t: ["paper", "--quick", "--only", "fig4", "--out", _runs_is_a_file(t)],
        "exists and is not a folder",
    ),
    Case(
        "train: escape_distance 1.5",
        _train_config("[world]\nescape_distance = 1.5\n"),
        "escape_distance must be <= 1.4",
    ),
    Case(
        "train: empty Pavlovian weights",
        _train_config('[brain.pavlovian]\nweights = ""\n'),
        "brain.pavlovian.weights must be",
    ),
    Case(
        "train --pavlovian missing.npz (even without the Pavlovian system)",
        lambda t: [
            "train",
            "--systems",
            "mf",
            "--pavlovian",
            str(t / "nope.npz"),
            "--episodes",
            "1",
            "--out",
            str(t / "o"),
        ],
        "genome file not found",
    ),
    Case(
        "robustness: transfer_population 2 (its GA keeps 2 elites)",
        lambda t: [
            "robustness",
            "--config",
            _write(t, "r.toml", '[[arms]]\nname = "a"\nsystems = ["mf"]\n' + "[transfer]\npopulation = 2\n"),
            "--out",
            str(t / "r"),
        ],
        "population must be >= 3",
    ),
    Case(
        "evolve --population 4",
        lambda t: ["evolve", "--population", "4", "--out", str(t / "e")],
        "--population (4) must be larger than the 4 elites",
    ),
    Case(
        "check: a scenario without a name",
        lambda t: ["check", _write(t, "s.toml", 'name = "s"\n[[scenario]]\nseed = 1\n')],
        "missing required key 'name'",
    ),
    Case(
        "check: a physics metric on a hex scenario",
        lambda t: [
            "check",
            _write(
                t,
                "s.toml",
                'name = "s"\n[[scenario]]\nname = "a"\n'
                "thresholds = { max_penetration = { max = 0.01 } }\n",
            ),
        ],
        "measured in the physics world only",
    ),
    Case(
        "video --fps 1e-300",
        lambda t: ["video", "--fps", "1e-300", "--out", str(t / "v.mp4")],
        "0 (automatic) or 0.1..240",
    ),
]


@pytest.mark.parametrize("case", CASES, ids=[c.name for c in CASES])
def test_hostile_input_gets_one_clear_line(case: Case, tmp_path: Path) -> None:
    args = case.args(tmp_path)
    before = {p for p in tmp_path.rglob("*")}
    env = {**os.environ, "PYTHONWARNINGS": "ignore"}
    proc = subprocess.run(
        [sys.executable, "-m", "scenarios.cli", *args],
        capture_output=True, text=True, timeout=TIME_LIMIT, cwd=Path(__file__).parents[2], env=env,
    )  # fmt: skip
    lines = [ln for ln in proc.stderr.splitlines() if ln.strip()]
    assert proc.returncode > 0, (proc.returncode, proc.stderr)  # < 0 would be a signal
    assert "Traceback" not in proc.stderr, proc.stderr
    assert len(lines) == 1, proc.stderr
    assert case.needle in lines[0], lines[0]
    after = {p for p in tmp_path.rglob("*")}
    assert after == before, f"left behind: {sorted(map(str, after - before))}"


TABLE_CASES = {
    "mem_next out of range": ({"mem_next": lambda a: a + 5000}, "'mem_next' holds values outside"),
    "mem_next below TERMINAL": ({"mem_next": lambda a: a - 1}, "'mem_next' holds values outside"),
    "mem_head out of range": ({"mem_head": lambda a: a + 4}, "'mem_head' holds values outside"),
    "mem_n out of range": ({"mem_n": lambda a: a + 5}, "'mem_n' holds values outside"),
    "mem_n as floats": ({"mem_n": lambda a: a.astype(float)}, "'mem_n' must hold integers"),
    "wrong shape": ({"v": lambda a: a[:-1]}, "'v' has shape"),
    "complex critic": ({"v": lambda a: a + 0j}, "'v' must hold real numbers"),
    "inf rewards": ({"mem_r": lambda a: a + np.inf}, "'mem_r' holds NaN or infinite"),
    "strings": ({"pref": lambda a: np.full(a.shape, "x")}, "'pref' must hold real numbers"),
}


@pytest.mark.parametrize("name", list(TABLE_CASES))
def test_load_tables_checks_before_any_kernel_indexes(name: str, tmp_path: Path) -> None:
    from controllers.agent import Agent, BrainConfig, agent_rngs, load_tables
    from controllers.pavlovian import WeightsError

    change, needle = TABLE_CASES[name]
    path = _tables(tmp_path, **change)
    agent = Agent(BrainConfig(), agent_rngs(np.random.SeedSequence(1)), record=False)
    before = agent.planner.mem_next.copy()  # type: ignore[union-attr]
    with pytest.raises(WeightsError, match=needle):
        load_tables(agent, path)
    assert np.array_equal(agent.planner.mem_next, before)  # type: ignore[union-attr]


def _api_cases() -> dict[str, tuple[Callable[[], object], type[Exception], str]]:
    import gymnasium as gym

    import robotsim  # noqa: F401  (registers the env id)
    from controllers.agent import Agent, BrainConfig, agent_rngs

    def agent() -> Agent:
        return Agent(BrainConfig(), agent_rngs(np.random.SeedSequence(0)), record=False)

    from controllers.actor_critic import ActorCritic, ActorCriticConfig
    from controllers.base import Transition
    from controllers.evolution import EvolutionConfig
    from controllers.pavlovian_net import PavlovianNet
    from robotsim.hexworld import HexWorld, WorldConfig
    from robotsim.physics import PhysicsConfig
    from robotsim.style import RenderStyle

    def transition(
        action: object = 3, state: int | None = None, reward: float | None = None
    ) -> Transition:
        world = HexWorld(WorldConfig(), np.random.default_rng(0))
        p = world.reset()
        q = world.step(3)
        if state is not None:
            p = p._replace(state=state)
        if reward is not None:
            q = q._replace(reward=reward)
        return Transition(p, action, q)  # type: ignore[arg-type]

    def observe(**bad: object) -> Callable[[], object]:
        return lambda: agent().observe(transition(**bad))  # type: ignore[arg-type]

    def act(state: int) -> Callable[[], object]:
        return lambda: agent().act(transition().percept._replace(state=state))

    def critic_observe() -> object:
        return ActorCritic(ActorCriticConfig(), np.random.default_rng(0)).observe(
            transition(state=10**8)
        )

    def wheels(action: object) -> Callable[[], object]:
        def go() -> object:
            env = gym.make("robotsim/PredatorAvoidance-v0", backend="physics", action="wheels")
            env.reset(seed=0)
            return env.step(action)

        return go

    return {
        "gym.make(map=5)": (
            lambda: gym.make("robotsim/PredatorAvoidance-v0", map=5),
            ValueError,
            "map must be a built-in map name",
        ),
        "BrainConfig(systems='pav')": (
            lambda: BrainConfig(systems="pav"),
            ValueError,  # type: ignore[arg-type]
            "must be a list of names",
        ),
        "agent.act(None)": (lambda: agent().act(None), TypeError, "needs a Percept"),  # type: ignore[arg-type]
        "complex wheels action": (wheels([1 + 2j, 0.5]), ValueError, "must hold real numbers"),
        "string wheels action": (wheels(["a", "b"]), ValueError, "must hold real numbers"),
        "NaN wheels action": (wheels([np.nan, 0.0]), ValueError, "must be finite"),
        "agent_rngs(5)": (lambda: agent_rngs(5), TypeError, "needs a numpy.random.SeedSequence"),  # type: ignore[arg-type]
        "gym.make(map='')": (
            lambda: gym.make("robotsim/PredatorAvoidance-v0", map=""),
            ValueError,
            "map must be a built-in map name",
        ),
        "gym.make(map=..., world={'map': ...})": (
            lambda: gym.make("robotsim/PredatorAvoidance-v0", map="open", world={"map": "forest"}),
            ValueError,
            "disagree",
        ),
        "RenderStyle(prey=floats)": (
            lambda: RenderStyle(prey=(1.5, 2.2, 3.9)),
            ValueError,  # type: ignore[arg-type]
            "three integers 0..255",
        ),
        "Agent.observe, action 10**8 (was SIGSEGV)": (
            observe(action=10**8),
            ValueError,
            "action must be an integer in 0..8",
        ),
        "Agent.observe, state 10**8 (was SIGSEGV)": (
            observe(state=10**8),
            ValueError,
            "state must be an integer in 0..1175",
        ),
        "Agent.observe, NaN reward": (
            observe(reward=float("nan")),
            ValueError,
            "reward must be a finite number",
        ),
        "Agent.observe, float action": (
            observe(action=1.5),
            ValueError,
            "action must be an integer",
        ),
        "Agent.observe(None)": (lambda: agent().observe(None), TypeError, "expected a Transition"),  # type: ignore[arg-type]
        "Agent.act, state -1": (act(state=-1), ValueError, "state must be an integer in 0..1175"),
        "ActorCritic.observe, state 10**8": (
            critic_observe,
            ValueError,
            "state must be an integer",
        ),
        "Agent without generators": (
            lambda: Agent(BrainConfig(), None),
            TypeError,
            "Agent needs rngs",
        ),  # type: ignore[arg-type]
        "BrainConfig(planner=dict)": (
            lambda: BrainConfig(planner={"memory": 3}),
            ValueError,  # type: ignore[arg-type]
            "must be a PlannerConfig",
        ),
        "PhysicsConfig(noise=dict)": (
            lambda: PhysicsConfig(noise={"slip": 0.1}),
            ValueError,  # type: ignore[arg-type]
            "must be a NoiseConfig",
        ),
        "HexWorld(dict)": (
            lambda: HexWorld({"map": "paper"}, np.random.default_rng(0)),
            TypeError,  # type: ignore[arg-type]
            "needs a WorldConfig",
        ),
        "PavlovianNet(NaN genome)": (
            lambda: PavlovianNet(np.full(379, np.nan)),
            ValueError,
            "NaN or infinite",
        ),
        "EvolutionConfig(init_range=1e308)": (
            lambda: EvolutionConfig(init_range=1e308),
            ValueError,
            "init_range must be <=",
        ),
    }


API_CASES = list(_api_cases())


@pytest.mark.parametrize("name", API_CASES)
def test_api_misuse_is_refused_by_name(name: str) -> None:
    call, error, needle = _api_cases()[name]
    with pytest.raises(error, match=needle):
        call()


def test_tables_carry_their_pavlovian_net(tmp_path: Path) -> None:
    """`video --tables` used to keep the shipped net whatever net the tables were saved with."""
    from controllers.agent import (
        Agent,
        BrainConfig,
        PavlovianConfig,
        agent_rngs,
        load_tables,
        save_tables,
    )

    random_net = BrainConfig(pavlovian=PavlovianConfig(weights="random"))
    trained = Agent(random_net, agent_rngs(np.random.SeedSequence(3)), record=False)
    save_tables(trained, tmp_path / "t.npz")
    fresh = Agent(BrainConfig(), agent_rngs(np.random.SeedSequence(4)), record=False)
    assert fresh.pavlovian is not None and trained.pavlovian is not None
    assert not np.array_equal(fresh.pavlovian.genome(), trained.pavlovian.genome())
    load_tables(fresh, tmp_path / "t.npz")
    assert np.array_equal(fresh.pavlovian.genome(), trained.pavlovian.genome())
