"""The control periods of a prey and ``k`` predator robots, in numba.

The physics world's kernel (:func:`robotsim.physics.kernel.tick`) drives two robots; this
one drives the prey and ``k`` predators through the same Chipmunk calls and the same
controllers (:func:`robotsim.physics.drive.follow`, the prey's brake, the wheels'
limits), for a world without noise, latency or faults (:class:`MultiRobotWorld
<robotsim.multi.robots.MultiRobotWorld>` refuses those). The prey brakes for, and its
tallies (contact, touch, the smallest gap) count, the nearest predator; each predator
follows its waypoint, stopping ``Params.standoff`` short of the prey (0 for a predator
played by a policy), or its wheel command.
With one predator the arithmetic is :func:`~robotsim.physics.kernel.tick`'s, operation
for operation, so the numbers are the physics world's (``tests/test_multi.py``).
"""

from __future__ import annotations

import math

import numba
import numpy as np

from robotsim.physics import chipmunk as C
from robotsim.physics.drive import follow, limit_twist, twist_wheels, wheels_to_twist
from robotsim.physics.kernel import Params, brake, tally


@numba.njit(cache=True)
def run_decision(
    h: np.ndarray, fns: np.ndarray, first: int, n: int, p: Params, k: int, wheels: np.ndarray, waypoints: np.ndarray,
    n_waypoints: np.ndarray, index: np.ndarray, command: np.ndarray, commanded: bool,
    acc: np.ndarray, edges: np.ndarray, estimate: np.ndarray, pose: np.ndarray,
) -> None:  # fmt: skip
    """Control periods ``first .. first + n - 1`` of a decision period (``p.ticks`` in all:
    a whole decision is ``first = 0, n = p.ticks``). ``h``: the space, then body and
    control body of the prey and of each predator; ``fns``: the kernel's Chipmunk
    functions (``robotsim.physics.kernel.FUNCTIONS``). Row 0 of ``wheels``,
    ``waypoints``, ``n_waypoints``, ``index`` is the prey's, row 1 + i predator i's;
    ``command[2 + 2 i : 4 + 2 i]``: predator i's wheel speeds when ``commanded``;
    ``estimate``: the prey's dead-reckoned pose; ``pose``: scratch, ``(k, 3)``."""
    f_step, f_pos, f_angle, f_vel, f_omega, f_get_vel = fns[0], fns[1], fns[2], fns[3], fns[4], fns[5]
    for t in range(first, first + n):
        time_left = (p.ticks - t) * p.ctrl_dt
        px, py = C.call_get_vec(f_pos, h[1])
        pvx, pvy = C.call_get_vec(f_get_vel, h[1])
        ph = C.call_get_double(f_angle, h[1])
        near, d = 0, math.inf
        for i in range(k):
            pose[i, 0], pose[i, 1] = C.call_get_vec(f_pos, h[3 + 2 * i])
            pose[i, 2] = C.call_get_double(f_angle, h[3 + 2 * i])
            gx, gy = pose[i, 0] - px, pose[i, 1] - py
            di = math.sqrt(gx * gx + gy * gy)
            if di < d:
                near, d = i, di
        qx, qy = pose[near, 0], pose[near, 1]
        gap = d - p.r0 - p.r1
        tally(px, py, gap, p, edges, acc)
        # the prey: its waypoints (steering from dead reckoning on odometry), then the
        # brake for the nearest predator, read from the body (tick's, without latency)
        if p.odometry:
            ex, ey, eh = estimate[0], estimate[1], estimate[2]
        else:
            ex, ey, eh = px, py, ph
        sx0, sy0, sh0 = ex, ey, eh
        v, om, j = follow(
            ex, ey, eh, waypoints[0], n_waypoints[0], index[0], time_left, p.top0, p.turn0,
            p.gain, p.turn_in_place, p.reach, p.arrive, p.reverse, p.turn_accel0, p.ctrl_dt,
        )  # fmt: skip
        index[0] = j
        v = brake(v, om, ex, ey, eh, sx0, sy0, sh0, px, py, ph, pvx, pvy, qx, qy, gap, p)
        wl, wr = twist_wheels(v, om, p.model_r0, p.model_base0, p.wmax0)
        wheels[0, 0], wheels[0, 1] = limit_twist(
            wl, wr, wheels[0, 0], wheels[0, 1], p.model_r0, p.model_base0, p.wmax0, p.accel0, p.ctrl_dt
        )
        v0, om0 = wheels_to_twist(wheels[0, 0], wheels[0, 1], p.wheel_r0, p.base0)
        if p.odometry:  # the encoders' dead reckoning, on the controller's model of the wheels
            ev, eom = wheels_to_twist(wheels[0, 0], wheels[0, 1], p.model_r0, p.model_base0)
            estimate[0] += ev * p.ctrl_dt * math.cos(estimate[2])
            estimate[1] += ev * p.ctrl_dt * math.sin(estimate[2])
            estimate[2] += eom * p.ctrl_dt
        c0, n0 = math.cos(ph), math.sin(ph)
        f0, t0 = v0 * (1.0 - 0.0), 0.0 * v0
        C.call_set_vec(f_vel, h[2], f0 * c0 - t0 * n0, f0 * n0 + t0 * c0)
        C.call_set_double(f_omega, h[2], om0)
        # each predator: its waypoint (the scripted chase keeps the standoff) or its wheels
        for i in range(k):
            r = 1 + i
            ix, iy, ih = pose[i, 0], pose[i, 1], pose[i, 2]
            if commanded:
                ql, qr = command[2 * r], command[2 * r + 1]
            else:
                v, om, j = follow(
                    ix, iy, ih, waypoints[r], n_waypoints[r], index[r], time_left / p.pace1, p.top1,
                    p.turn1, p.gain, p.turn_in_place, p.reach, p.arrive, False, p.turn_accel1, p.ctrl_dt,
                )  # fmt: skip
                index[r] = j
                # stopping at the standoff from the prey (0 for a played predator)
                gx, gy = ix - px, iy - py
                free = max(0.0, math.sqrt(gx * gx + gy * gy) - p.standoff)
                v = min(v, math.sqrt(2.0 * p.decel1 * free), free / p.ctrl_dt)
                ql, qr = twist_wheels(v, om, p.model_r1, p.model_base1, p.wmax1)
            wheels[r, 0], wheels[r, 1] = limit_twist(
                ql, qr, wheels[r, 0], wheels[r, 1], p.model_r1, p.model_base1, p.wmax1, p.accel1, p.ctrl_dt
            )
            v1, om1 = wheels_to_twist(wheels[r, 0], wheels[r, 1], p.wheel_r1, p.base1)
            c1, n1 = math.cos(ih), math.sin(ih)
            f1, t1 = v1 * (1.0 - 0.0), 0.0 * v1
            C.call_set_vec(f_vel, h[4 + 2 * i], f1 * c1 - t1 * n1, f1 * n1 + t1 * c1)
            C.call_set_double(f_omega, h[4 + 2 * i], om1)
        for _ in range(p.substeps):
            C.call_set_double(f_step, h[0], p.sim_dt)
