"""The fused physics engine: a whole episode of the robots and the brain in one numba call.

:func:`run_physics` plays episodes of a :class:`~robotsim.physics.world.PhysicsWorld` with an
:class:`~controllers.agent.Agent` as ``world.step`` + ``agent.act``/``observe`` do, with
the same numbers (a test proves the episodes and step logs equal): each decision's
prey path and waypoints, the predator's chase tile, every control period and physics
step (:func:`robotsim.physics.kernel.run_ticks`, Chipmunk called directly), the escape
tests (the line of sight through ``cpShapeSegmentQuery`` on the obstacle shapes), the
sensed poses and their tiles, and the brain's choice and learning
(:func:`scenarios.engines.brain.brain_act` / :func:`~scenarios.engines.brain.brain_learn`, shared
with the hex engine). Only the reset (a fresh pymunk space, the start draw) stays in
Python, once per episode. About 2.5x faster than the objects, which is what lets the
physics reproduction run the paper's experiments until the model-free curve is flat.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from controllers.agent import Agent
from controllers.arbitration import R_RING, ReliabilityArbitrator, System
from robotsim import areas as A
from robotsim import hexkernel as HK
from robotsim.interrupts import critical
from robotsim.percept import Termination
from robotsim.physics import chipmunk as C
from robotsim.physics import kernel as K
from robotsim.physics import step as S
from robotsim.physics.world import PhysicsWorld
from scenarios.engines.brain import brain_act, brain_learn, log_step, reliability_params
from scenarios.engines.hex import pavlovian_table
from scenarios.engines.tables import DrawLog, EpisodeTable, StepTable

FEAR_EDGES = np.array(A.FEAR_EDGES)


@numba.njit(cache=True)
def _episode(
    handles, fns, p, wheels, waypoints, n_waypoints, index, queue, queue_pos, acc, command,
    edges, rng, seg_fn, shapes, aim0, aim1, grid, index_of, centres, tiles, pairs, target,
    levels, side, escape, max_steps, prey_moves, alternating, pos_sd, head_sd,
    pose_prey, pose_predator, chase_destination, estimate, faults, clock, fix, fault_rng,
    prey_tile, pred_tile, last_r,
    flags, learning, ac_rng, mb_state, ac_params, mb_params, mb_eps, kappas, filters,
    rel_state, rel_params, v, pref, mem_next, mem_r, mem_n, mem_head, mem_mean, greedy,
    pav_table, e, ep_steps, ep_reward, ep_system, log_system, log_delta, log_dpos, log_dneg,
    log_reward, log_same, t, out,
):  # fmt: skip
    """One episode from its reset percept (tiles, last reward): returns the log position.
    ``out`` gets the final (prey tile, predator tile, termination code, distance).
    ``estimate`` holds the prey's sensed pose at the reset (its odometry's first fix)."""
    log_steps = flags[5]
    d_pos, d_neg = filters[0], filters[1]
    values = np.zeros(9)
    s = HK.state_of(tiles, prey_tile, pairs[prey_tile, pred_tile])
    steps = 0
    total = 0.0
    code = 0
    distance = 0.0
    odometry = p.odometry
    fx, fy, fh = estimate[0], estimate[1], estimate[2]
    while code == 0:
        pav_index = tiles[prey_tile, 0] * A.N_AREAS + tiles[pred_tile, 0]
        system, a = brain_act(
            flags, mb_state, ac_rng, ac_params, mb_params, mb_eps, kappas, d_pos, d_neg, last_r,
            rel_state, pref, mem_next, mem_r, mem_n, greedy, pav_table, pav_index, s, values,
        )  # fmt: skip
        # the prey's waypoints: the tiles the hex world's prey would visit (WorldTables.prey_path)
        cur, k = S.prey_waypoints(tiles, target, aim0, prey_tile, pred_tile, a, prey_moves, waypoints)
        n_waypoints[0] = k
        index[0] = 0
        if odometry:
            estimate[0], estimate[1], estimate[2] = fx, fy, fh
        # the predator's waypoint: the chase tile (PhysicsWorld._plan_predator)
        qx, qy = C.call_get_vec(fns[1], handles[3])
        index[1] = 0
        n_waypoints[1] = 1
        if alternating and not steps & 1:
            waypoints[1, 0, 0], waypoints[1, 0, 1] = qx, qy
        else:
            px, py = C.call_get_vec(fns[1], handles[1])
            sqx, sqy = qx, qy
            if pose_predator:
                px, py, _ = S.sensed(px, py, 0.0, pos_sd, head_sd, rng)
                sqx, sqy, _ = S.sensed(qx, qy, 0.0, pos_sd, head_sd, rng)
            q = S.pose_to_tile(sqx, sqy, grid, index_of, centres)
            pp = cur if chase_destination else S.pose_to_tile(px, py, grid, index_of, centres)
            chase = pairs[q, pp] >> HK.CHASE_SHIFT
            if chase == q:
                waypoints[1, 0, 0], waypoints[1, 0, 1] = qx, qy
            else:
                waypoints[1, 0, 0], waypoints[1, 0, 1] = aim1[chase, 0], aim1[chase, 1]
        K.run_ticks(
            handles, fns, 0, p.ticks, p, wheels, waypoints, n_waypoints, index, queue, queue_pos,
            acc, command, False, edges, rng, estimate, faults, clock, fix, fault_rng,
        )  # fmt: skip
        steps += 1
        # observe (PhysicsWorld._observe): the escape tests on the true poses ...
        x, y = C.call_get_vec(fns[1], handles[1])
        qx, qy = C.call_get_vec(fns[1], handles[3])
        distance = math.hypot(x - qx, y - qy)
        if distance > escape:
            code = HK.ESCAPED_DISTANCE
        else:
            for j in range(len(shapes)):
                if C.call_segment_query(seg_fn, shapes[j], x, y, qx, qy, 0.0):
                    code = HK.ESCAPED_HIDDEN
                    break
            if code == 0 and steps == max_steps:
                code = HK.TIMEOUT
        # ... the percept from the sensed poses (the last pose fix when a fault holds it back)
        h = C.call_get_double(fns[2], handles[1]) if odometry else 0.0
        ox, oy, oqx, oqy = x, y, qx, qy
        if p.pose_faults:
            ox, oy, oqx, oqy = fix[0], fix[1], fix[3], fix[4]
            if odometry:
                h = fix[2]
        if pose_prey:
            sx, sy, fh = S.sensed(ox, oy, h, pos_sd, head_sd, rng)
            sqx, sqy, _ = S.sensed(oqx, oqy, 0.0, pos_sd, head_sd, rng)
        else:
            sx, sy, fh, sqx, sqy = ox, oy, h, oqx, oqy
        fx, fy = sx, sy
        prey_tile = S.pose_to_tile(sx, sy, grid, index_of, centres)
        pred_tile = S.pose_to_tile(sqx, sqy, grid, index_of, centres)
        band = 0
        for edge in FEAR_EDGES:
            if distance >= edge * side:
                band += 1
        r = levels[band]
        s2 = HK.state_of(tiles, prey_tile, pairs[prey_tile, pred_tile])
        terminal = code == HK.ESCAPED_DISTANCE or code == HK.ESCAPED_HIDDEN
        delta, d_pos, d_neg = brain_learn(
            flags, learning, ac_params, kappas, rel_state, rel_params, d_pos, d_neg, v, pref,
            mem_next, mem_r, mem_n, mem_head, mem_mean, greedy, s, a, r, s2, terminal,
        )  # fmt: skip
        ep_system[e, system] += 1
        if log_steps:
            log_step(
                log_system, log_delta, log_dpos, log_dneg, log_reward, log_same, t, system,
                delta, d_pos, d_neg, r, s2 == s and not terminal,
            )  # fmt: skip
        t += 1
        total += r
        s = s2
        last_r = r
    ep_steps[e] = steps
    ep_reward[e] = total
    filters[0], filters[1] = d_pos, d_neg
    out[0], out[1], out[2], out[3] = prey_tile, pred_tile, code, distance
    return t


def supported(world: PhysicsWorld) -> bool:
    """Whether the fused loop can run this world (direct Chipmunk calls, no per-tick hook,
    the paper's chase: a predator played by a policy steps through the objects loop)."""
    return not world.python_loop and world.on_tick is None and world.predator_control == "chase"


def run_physics(
    agent: Agent, world: PhysicsWorld, episodes: int, log_steps: bool = False
) -> tuple[EpisodeTable, StepTable | None]:
    """Play ``episodes`` episodes of ``world`` with ``agent`` (learning unless
    ``agent.learning`` is False), as ``scenarios.engines.objects.play_objects`` does, fused."""
    if not supported(world):
        raise ValueError("run_physics needs direct Chipmunk calls and no on_tick hook")
    static, _ = world.compiled_tables  # (the world keeps them out of its pickle: C addresses)
    table = pavlovian_table(agent, world.config)
    ac, arb = agent.actor_critic, agent.arbitrator
    a_cfg, rel = arb.config, arb.config.reliability
    reliability = isinstance(arb, ReliabilityArbitrator)
    flags = (
        System.PAVLOVIAN in agent.systems, System.MODEL_FREE in agent.systems,
        System.MODEL_BASED in agent.systems, a_cfg.second_test == "literal", a_cfg.reset_filters,
        log_steps, ac.config.terminal_value == "zero", reliability, rel.choice == "sample",
        rel.reset_each_episode, rel.zero_bin == "lee",
    )  # fmt: skip
    if agent.planner is not None:
        pl = agent.planner
        mem = (pl.mem_next, pl.mem_r, pl.mem_n, pl.mem_head, pl.mem_mean, pl.greedy)
        mb_params, mb_eps = (
            (pl.config.rollouts, pl.config.horizon),
            (pl.config.epsilon_m, pl.config.epsilon_g, pl.config.gamma_m),
        )
        mb_state = pl.rng_state
    else:
        mem = (np.zeros((1, 1, 1), np.int32), np.zeros((1, 1, 1)), np.zeros((1, 1), np.int32),
               np.zeros((1, 1), np.int32), np.zeros((1, 1)), np.zeros((1, 10), np.int32))  # fmt: skip
        mb_params, mb_eps, mb_state = (1, 1), (0.0, 0.0, 0.0), np.ones(4, np.uint64)
    acc = ac.config
    ac_params = (acc.alpha, acc.beta, acc.gamma, acc.epsilon)
    kappas = (
        a_cfg.rho,
        a_cfg.pav_dneg_threshold,
        a_cfg.kappa_pav_r,
        a_cfg.kappa_modb_neg,
        a_cfg.kappa_modb_pos,
    )
    rel_state = arb.state if reliability else np.zeros(R_RING + 1)  # type: ignore[attr-defined]
    rel_params = reliability_params(arb)
    cfg, noise = world.config, world.physics.noise
    ep_steps = np.zeros(episodes, np.int64)
    ep_reward = np.zeros(episodes)
    ep_reason = np.zeros(episodes, np.int64)
    ep_system = np.zeros((episodes, 3), np.int64)
    contacts = np.zeros(episodes, np.int64)
    cap = max(cfg.max_steps, 1) if log_steps else 1
    logs = (
        np.zeros(cap, np.int8),
        np.zeros(cap),
        np.zeros(cap),
        np.zeros(cap),
        np.zeros(cap),
        np.zeros(cap, np.int8),
    )
    blocks: list[list[np.ndarray]] = []
    filters = np.zeros(2)
    out = np.zeros(4)
    draws = DrawLog(episodes)
    for e in range(episodes):
        percept = world.reset()
        draws.add(e, world.episode_draws)
        agent.episode_start()
        filters[0], filters[1] = arb.d_pos, arb.d_neg
        st, prm = world.state, world.kernel_params
        st.estimate[:] = world.sensed_prey
        with critical:
            n = _episode(
                world.kernel_handles, K.FUNCTIONS, prm, st.wheels, st.waypoints, st.n_waypoints, st.index,
                st.queue, st.queue_pos, st.acc, st.command, world.geometry.edges, world.noise_rng,
                C.SHAPE_SEGMENT_QUERY, static.obstacles, static.aim0, static.aim1, static.grid,
                static.index_of, static.centres, static.tiles, static.pairs, static.target,
                static.levels, float(world.side), world.escape_radius, int(cfg.max_steps),
                world.prey_moves, cfg.schedule == "alternating", float(noise.pose_position),
                float(noise.pose_heading), noise.pose_on != "predator", noise.pose_on != "prey",
                world.physics.predator_chases == "destination", st.estimate, st.faults,
                st.clock, st.fix, world.fault_rng, percept.prey_tile, percept.predator_tile, percept.reward,
                flags, agent.learning, ac.rng, mb_state, ac_params, mb_params, mb_eps, kappas,
                filters, rel_state, rel_params, ac.v, ac.pref, *mem, table, e, ep_steps,
                ep_reward, ep_system, *logs, 0, out,
            )  # fmt: skip
        arb.d_pos, arb.d_neg = float(filters[0]), float(filters[1])
        if world.physics.faults:  # when each fault struck
            draws.add(e, world.struck_times())
        ep_reason[e] = int(out[2])
        contacts[e] = world.contacts
        if log_steps:
            blocks.append([x[:n].copy() for x in logs])
        # the world's own record of the episode's end (no draws: the percept from the kernel's tiles)
        world.steps = int(ep_steps[e])
        world.reason = Termination(int(out[2]))
        world.percept = world.tables.percept(
            int(out[0]), int(out[1]), world.reward_of_distance(float(out[3])),
            float(out[3]), world.reason, world.steps,
        )  # fmt: skip
    steps = (
        StepTable(*(np.concatenate([b[i] for b in blocks]) for i in range(len(logs))))
        if log_steps
        else None
    )
    return EpisodeTable(ep_steps, ep_reward, ep_reason, ep_system, contacts, draws.columns), steps
