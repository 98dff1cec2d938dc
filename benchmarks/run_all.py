"""Run every benchmark and write ``benchmarks/RESULTS.md`` (machine, date, figures, ratios).

Run: ``make bench`` (or ``python -m benchmarks.run_all``).
"""

from __future__ import annotations

import contextlib
import datetime as dt
import io
import os
import platform
import subprocess
from pathlib import Path
from typing import Any

from benchmarks import brain, evolution, hexworld, multi, physics, render

OUT = Path(__file__).resolve().parent / "RESULTS.md"


def _quiet(fn: Any, argv: list[str]) -> Any:
    with contextlib.redirect_stdout(io.StringIO()):
        return fn(argv)


def _cpu() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown"


def main() -> None:
    print("benchmarks: hexworld, brain, evolution, physics, render, multi (a few minutes)")
    res: dict[str, Any] = {}
    for name, mod, argv in (
        ("hexworld", hexworld, ["--json"]),
        ("brain", brain, ["--json"]),
        ("evolution", evolution, ["--json"]),
        ("physics", physics, ["--json"]),
        ("render", render, ["--json"]),
        ("multi", multi, ["--json"]),
    ):
        print(f"  {name} ...", flush=True)
        res[name] = _quiet(mod.main, argv)
    commit = subprocess.run(
        ["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True, check=False
    ).stdout.strip()
    h, b, e, p, r = res["hexworld"], res["brain"], res["evolution"], res["physics"], res["render"]
    lines = [
        "# Benchmark results",
        "",
        f"- date: {dt.datetime.now(dt.UTC).strftime('%Y-%m-%d %H:%M UTC')}",
        f"- machine: {_cpu()}, {os.cpu_count()} cores, {platform.system()} {platform.machine()}, Python {platform.python_version()}",
        f"- commit: {commit or 'unknown'}",
        "- every ratio is against a baseline measured in the same run",
        "",
        "| benchmark | figure | baseline | ratio | target |",
        "|---|---|---|---|---|",
        f"| HexWorld.step (`benchmarks/hexworld.py`) | {h['hexworld_decisions_per_s']:,.0f} decisions/s (best of 7; median {h['hexworld_median_decisions_per_s']:,.0f}) | Gymnasium env {h['env_steps_per_s']:,.0f} steps/s | env/raw {h['env_over_raw']:.2f} | >= 500,000 raw |",
        f"| native vector env, N = {h['vector_num_envs']} (`hexworld.py`) | {h['vector_env_steps_per_s']:,.0f} sub-env steps/s | SyncVectorEnv {h['sync_vector_env_steps_per_s']:,.0f} | {h['vector_over_sync']:.1f}x | >= 10x at N = 64 |",
        f"| model-free agent on HexWorld, fused (`brain.py`) | {b['mf_agent_fused']:,.0f} decisions/s | objects {b['mf_agent_objects']:,.0f} | {b['mf_agent_fused'] / b['mf_agent_objects']:.1f}x | >= 300,000 |",
        f"| Monte-Carlo planner (`brain.py`) | {b['planner_numba']:,.0f} decisions/s | reference transcription {b['planner_reference']:,.0f} | {b['planner_speedup']:.1f}x | >= 20,000 |",
        f"| three-system agent, fused (`brain.py`) | {b['three_system_fused']:,.0f} decisions/s | objects {b['three_system_objects']:,.0f} | {b['three_system_fused'] / b['three_system_objects']:.1f}x | >= 20,000 |",
        f"| GA generation, evolved population (`evolution.py`) | {e['evolved_generation_s'] * 1000:.1f} ms | step-by-step {e['evolved_step_by_step_s']:.2f} s | {e['evolved_speedup']:.0f}x | full 500 x 15000 run <= 300 s (the shipped run: {e['shipped_run_s']:.0f} s) |",
        f"| GA generation, initial population (`evolution.py`) | {e['initial_generation_s'] * 1000:.1f} ms | step-by-step {e['initial_step_by_step_s']:.2f} s | {e['initial_speedup']:.0f}x | |",
        f"| PhysicsWorld (`physics.py`) | {p['world_sim_s_per_s']:,.0f} simulated s per wall s ({p['world_decisions_per_s']:,.0f} decisions/s) | raw pymunk, same bodies, API calls {p['raw_sim_s_per_s']:,.0f} | raw/world {p['raw_over_world']:.2f} | <= 1.5 |",
        f"| PhysicsWorld against its recorded speed (`physics.py`) | {p['world_sim_s_per_s']:,.0f} simulated s per wall s ({p['world_decisions_per_s']:,.0f} decisions/s of {physics.PhysicsConfig().decision_dt:g} s) | 1,607 recorded at 5a06333 (3,214 decisions/s of 0.5 s); same world through pymunk's Python API {p['world_python_loop_decisions_per_s']:,.0f} decisions/s | {p['sim_over_recorded']:.1f}x | >= 2x |",
        f"| Learning on the robots, fused engine (`physics.py`) | {p['learning_fused_sim_s_per_s']:,.0f} simulated s per wall s ({p['learning_fused_decisions_per_s']:,.0f} decisions/s) | world + agent objects {p['learning_objects_sim_s_per_s']:,.0f} ({p['learning_objects_decisions_per_s']:,.0f} decisions/s) | {p['fused_over_objects']:.2f}x | |",
        f"| Chipmunk stepping alone, from numba, both robots driving (`physics.py`) | {p['stepping_floor_sim_s_per_s']:,.0f} simulated s per wall s | PhysicsWorld | stepping/world {p['floor_over_world']:.2f} | |",
        f"| Chipmunk stepping alone, both robots at rest (`physics.py`) | {p['stepping_at_rest_sim_s_per_s']:,.0f} simulated s per wall s | driving {p['stepping_floor_sim_s_per_s']:,.0f} | at rest/driving {p['stepping_at_rest_sim_s_per_s'] / p['stepping_floor_sim_s_per_s']:.2f} | |",
        f"| RL env, one env, wheels + vector observation (`physics.py`) | {p['rl_single_vector']:,.0f} steps/s ({p['rl_single_vector'] * p['rl_hold_time']:,.0f} simulated s per wall s) | the step in Python as before issue 25 {p['rl_single_vector_before']:,.0f} | {p['rl_single_vector'] / p['rl_single_vector_before']:.2f}x | >= 3x |",
        f"| RL env, vector observation's share of a wheels step (`physics.py`) | {p['rl_observation_share']:.0%} ({p['rl_observation_us']:.1f} us compiled) | discrete observation {p['rl_single_discrete']:,.0f} steps/s | | <= 20% |",
        f"| native physics vector env, N = 16, {p['rl_threads']:.0f} threads (`physics.py`) | {p['rl_native16_threads' + str(int(p['rl_threads']))]:,.0f} sub-env steps/s | SyncVectorEnv of 16 envs {p['rl_sync16']:,.0f} (before issue 25: {p['rl_sync16_before']:,.0f}) | {p['rl_native16_threads' + str(int(p['rl_threads']))] / p['rl_sync16']:.1f}x ({p['rl_native16_threads' + str(int(p['rl_threads']))] / p['rl_sync16_before']:.1f}x before) | >= 10x |",
        f"| Chipmunk's stepping alone in a native N = 16 step, 1 thread (`physics.py`) | {p['rl_chipmunk_share']:.0%} | | | |",
        f"| native physics vector env, N = 1 / 4 / 16 / 64, 1 thread (`physics.py`) | {p['rl_native1_threads1']:,.0f} / {p['rl_native4_threads1']:,.0f} / {p['rl_native16_threads1']:,.0f} / {p['rl_native64_threads1']:,.0f} sub-env steps/s | | | |",
        f"| Gymnasium env, backend physics vs MPE2 simple_tag 1v1, 2 obstacles (`physics.py`) | {p['env_sim_s_per_s']:,.0f} simulated s per wall s | MPE {p['mpe_sim_s_per_s']:,.0f} ({p['mpe_source']}) | {p['env_over_mpe']:.1f}x | >= 3x |",
    ]
    for size, v in r.items():
        lines.append(
            f"| render + H.264 encode {size} (`render.py`) | {v['both']:.0f} frames/s end to end | render alone {v['render']:.0f}, encode alone {v['encode']:.0f} | both/encode {v['both'] / v['encode']:.2f} | {'>= 300 at 640x640' if size == '640x640' else ''} |"
        )
    for row in res["multi"]["rows"]:
        ours, theirs = row["robotsim_steps_per_s"], row["mpe2_steps_per_s"]
        sim = f" ({row['robotsim_sim_s_per_s']:,.0f} simulated s per wall s)" if row["robotsim_sim_s_per_s"] else ""
        base = f"MPE2 simple_tag {theirs:,.0f} steps/s ({row['mpe2_sim_s_per_s']:,.0f} simulated s per wall s)" if theirs else "MPE2 not measured"
        lines.append(
            f"| multi-agent ParallelEnv, {row['world']}, prey + {row['predators']} predator(s) (`multi.py`) | {ours:,.0f} steps/s{sim} | {base} | {f'{ours / theirs:.2f}x steps' if theirs else ''} | |"
        )
    lines += [
        "",
        "Physics figures are real-time factors (simulated seconds per wall-clock second): our",
        "worlds step 1/120 s, MPE 0.1 s, so steps against steps would compare unlike units.",
        "",
    ]
    OUT.write_text("\n".join(lines))
    print(f"wrote {OUT}")


if __name__ == "__main__":
    main()
