"""One decision of the physics world, every control period and physics step, in numba.

Per control period, :func:`tick` reads both poses, runs both robots' waypoint
followers (:func:`robotsim.physics.drive.follow`), the predator's standoff and the
prey's brake, actuation latency, wheel noise, wheel limits and slip, and returns
the velocities of the two control bodies; the physics then takes ``substeps``
steps. :func:`run_ticks` does all of that for a run of control periods inside one
compiled call, talking to Chipmunk through :mod:`robotsim.physics.chipmunk`;
:func:`run_ticks_python` is the same loop through pymunk's Python API (platforms
where the direct calls are not available, and the test that both agree bit for bit).

State that lives across calls is kept in small arrays owned by the world
(:class:`KernelState`), so the kernel itself holds none.
"""

from __future__ import annotations

import math
from typing import Any, NamedTuple

import numba
import numpy as np

from robotsim.physics import chipmunk as C
from robotsim.physics import faults as F
from robotsim.physics.drive import follow, limit_twist, twist_wheels, wheels_to_twist

#: Gap (m) below which two bodies count as touching (Chipmunk lets resting shapes
#: overlap by ``collision_slop``, and a robot pressed on a wall sits within it).
CONTACT_GAP = 0.005

# Rows of KernelState.acc
ACC_CONTACT, ACC_TOUCH, ACC_MIN_GAP, ACC_ON_OBSTACLE, ACC_OBSTACLE_CONTACTS = 0, 1, 2, 3, 4
# Columns of KernelState.meta (int64): the control period within the decision, the
# episode's steps, the tile the prey's move ends on (-1: a wheel command), the
# termination code, the percept's tiles (-1 before the first reset)
M_TICK, M_STEPS, M_DEST, M_REASON, M_PREY_TILE, M_PRED_TILE = 0, 1, 2, 3, 4, 5
N_META = 6
# Columns of KernelState.seen (float64): the percept's distance and reward, the prey's
# sensed pose at it, the point the last area action headed for
S_DISTANCE, S_REWARD, S_X, S_Y, S_H, S_TARGET_X, S_TARGET_Y = 0, 1, 2, 3, 4, 5, 6
N_SEEN = 7
#: The arrays of a KernelState, in the order a batch stacks them.
STATE_FIELDS = ("wheels", "waypoints", "n_waypoints", "index", "queue", "queue_pos", "acc",
                "command", "estimate", "faults", "clock", "fix", "meta", "seen")  # fmt: skip


class Params(NamedTuple):
    """Everything the kernel reads and never writes (one per world and episode)."""

    sim_dt: float
    substeps: int
    ticks: int
    ctrl_dt: float
    side: float
    # prey
    r0: float
    wheel_r0: float
    base0: float
    wmax0: float
    accel0: float
    top0: float
    turn0: float
    decel0: float
    # predator (speeds already scaled by the episode's predator-speed noise)
    r1: float
    wheel_r1: float
    base1: float
    wmax1: float
    accel1: float
    top1: float
    turn1: float
    decel1: float
    # control
    gain: float
    turn_in_place: float
    reach: float
    arrive: float
    reverse: bool
    predict_latency: bool
    brake_gap: float
    standoff: float
    # noise
    wheel_noise: float
    slip_long: float
    slip_lat: float
    latency: int
    # what the noise acts on, and the controller's own model
    wheel_noise_prey: bool
    wheel_noise_predator: bool
    slip_prey: bool
    slip_predator: bool
    assumed_latency: int
    """Control periods the prey's controller predicts over (0: no prediction)."""
    odometry: bool
    """The prey's controller steers from dead reckoning (``KernelState.estimate``)."""
    turn_accel0: float
    """Turning deceleration (rad/s^2) the heading loops brake with; 0: they do not."""
    turn_accel1: float
    pace1: float
    """The predator's pace: it covers its chase path in the decision's time / this."""
    # the controllers' model of their robots (the plant's unless miscalibrated)
    model_r0: float
    model_base0: float
    model_r1: float
    model_base1: float
    # which faults the episode has (``KernelState.faults``)
    wheel_faults: bool
    spikes: bool
    pose_faults: bool
    triggers: bool
    """A fault waits for the robots to come close (``F_TRIGGER``)."""
    predator_wheels: bool = False
    """The predator's wheels take ``KernelState.command[2:]`` (rad/s) instead of its
    waypoint follower (a predator played by a policy, :mod:`robotsim.multi`)."""


class KernelState:
    """The arrays the kernel updates: wheel speeds, waypoints, latency queue, tallies."""

    def __init__(
        self, latency: int, assumed_latency: int = -1, capacity: int = 0, n_faults: int = 0
    ) -> None:
        self.wheels = np.zeros((2, 2))
        """Current wheel speeds (rad/s) of [prey, predator] x [left, right]."""
        self.waypoints = np.zeros((2, 3, 2))
        """Up to three waypoints (x, y) per robot for the current decision."""
        self.n_waypoints = np.ones(2, dtype=np.int64)
        self.index = np.zeros(2, dtype=np.int64)
        """The waypoint each robot is heading for."""
        assumed = latency if assumed_latency < 0 else assumed_latency
        self.queue = np.zeros((max(latency, assumed, capacity, 1), 2))
        """The prey's last wheel commands (a ring): the latency's wait and the prediction's
        history."""
        self.queue_pos = np.zeros(1, dtype=np.int64)
        self.acc = np.zeros(5)
        """Per episode: seconds of prey contact with walls/obstacles, seconds of prey
        and predator touching, the smallest gap between the two bodies (m), whether
        the prey touched an obstacle at the last period (0/1), and how many times it
        came into contact with one."""
        self.command = np.zeros(4)
        """Direct wheel commands (rad/s), used instead of the waypoints: the prey's left and
        right, then the predator's (``Params.predator_wheels``)."""
        self.estimate = np.zeros(3)
        """The prey controller's dead-reckoned pose (x, y, heading) in odometry mode."""
        self.faults = np.zeros((max(n_faults, 1), F.F_COLUMNS))
        """This episode's fault table (:func:`robotsim.physics.faults.fault_table`; one
        placeholder row that never starts when there is no fault)."""
        self.faults[:, F.F_START] = self.faults[:, F.F_END] = F.FOREVER
        self.clock = np.zeros(1, dtype=np.int64)
        """Control periods since the episode's reset."""
        self.fix = np.zeros(6)
        """The last pose fix the prey's sensing received (prey x, y, heading, predator x, y,
        heading), kept by the kernel when the episode has pose faults."""
        self.meta = np.array([0, 0, -1, 0, -1, -1], dtype=np.int64)
        """The episode's counters and the percept's tiles (columns ``M_*``)."""
        self.seen = np.zeros(N_SEEN)
        """The percept's distance and reward, the prey's sensed pose, the target (``S_*``)."""

    def set_faults(self, table: np.ndarray) -> None:
        """This episode's fault table, written into the array the kernel holds (a batch's
        row stays its row) when it has the same shape."""
        if table.shape == self.faults.shape:
            self.faults[...] = table
        else:
            self.faults = table

    def reset(self, x_prey: float, y_prey: float, x_pred: float, y_pred: float) -> None:
        """Clear the wheel speeds, waypoints and latency queue and park both robots at
        the given positions (m), for a new episode."""
        self.wheels[:] = 0.0
        self.waypoints[0, 0] = x_prey, y_prey
        self.waypoints[1, 0] = x_pred, y_pred
        self.n_waypoints[:] = 1
        self.index[:] = 0
        self.queue[:] = 0.0
        self.queue_pos[0] = 0
        self.acc[:] = 0.0
        self.acc[ACC_MIN_GAP] = math.inf
        self.estimate[:] = 0.0
        self.clock[0] = 0


@numba.njit(cache=True)
def obstacle_gap(x: float, y: float, r: float, edges: np.ndarray) -> float:
    """Distance between a disc's rim and the nearest obstacle edge (m; inf without any)."""
    d = math.inf
    for k in range(edges.shape[0]):
        x0, y0, x1, y1 = edges[k, 0], edges[k, 1], edges[k, 2], edges[k, 3]
        ex, ey = x1 - x0, y1 - y0
        ll = ex * ex + ey * ey
        t = 0.0 if ll == 0.0 else max(0.0, min(1.0, ((x - x0) * ex + (y - y0) * ey) / ll))
        dx, dy = x - (x0 + t * ex), y - (y0 + t * ey)
        d = min(d, math.sqrt(dx * dx + dy * dy))
    return d - r


@numba.njit(cache=True, inline="always")
def tally(px: float, py: float, gap: float, p: Params, edges: np.ndarray, acc: np.ndarray) -> None:
    """The episode's tallies (``acc``) of the state a control period starts from: the
    prey at ``(px, py)`` touching a wall or an obstacle, coming into contact with one,
    touching the predator (``gap``: between the bodies), the smallest gap. Computed here
    rather than in a Chipmunk collision callback: a Python callback from inside the
    compiled kernel would swallow a KeyboardInterrupt that arrives while it runs."""
    on_obstacle = obstacle_gap(px, py, p.r0, edges) < CONTACT_GAP
    on_wall = min(px, p.side - px, py, p.side - py) - p.r0 < CONTACT_GAP
    if on_obstacle or on_wall:
        acc[0] += p.ctrl_dt
    if on_obstacle and acc[3] == 0.0:
        acc[4] += 1.0
    acc[3] = 1.0 if on_obstacle else 0.0
    if gap < CONTACT_GAP:
        acc[1] += p.ctrl_dt
    acc[2] = min(acc[2], gap)


@numba.njit(cache=True, inline="always")
def brake(
    v: float, om: float, ex: float, ey: float, eh: float, sx0: float, sy0: float, sh0: float,
    px: float, py: float, ph: float, pvx: float, pvy: float, qx: float, qy: float, gap: float,
    p: Params,
) -> float:  # fmt: skip
    """The prey's forward speed after the brake: moving toward the predator at ``(qx, qy)``
    (along the heading at either end of the period, as the robot turns in it, or as the
    body actually moves), it must be able to stop ``brake_gap`` short. A proximity reflex:
    on odometry it reads where the predator is relative to the body (as a range sensor
    does), not the pose estimate ``(ex, ey, eh)`` (which started the period at ``(sx0,
    sy0, sh0)``); the motion the latency predicts is carried over, turned into the body's
    frame. ``(px, py, ph)``, ``(pvx, pvy)``: the body's pose and velocity; ``gap``: the gap
    between the bodies."""
    if p.odometry:
        dh = ph - sh0
        mx, my = ex - sx0, ey - sy0
        ex = px + mx * math.cos(dh) - my * math.sin(dh)
        ey = py + mx * math.sin(dh) + my * math.cos(dh)
        eh = ph + (eh - sh0)
    fx, fy = qx - ex, qy - ey
    fd = math.sqrt(fx * fx + fy * fy)
    he = eh + om * p.ctrl_dt
    toward = max(
        v * (fx * math.cos(eh) + fy * math.sin(eh)),
        v * (fx * math.cos(he) + fy * math.sin(he)),
        pvx * fx + pvy * fy,  # the body's own motion: sliding along a wall counts
    ) / max(fd, 1e-9)
    if p.brake_gap > 0.0 and toward > 0.0:
        free = max(0.0, min(gap, fd - p.r0 - p.r1) - p.brake_gap)
        room = min(math.sqrt(2.0 * p.decel0 * free), free / p.ctrl_dt)
        # the whole speed, not only its part toward the predator: a robot that turns
        # as it passes would otherwise swing its speed toward it faster than it brakes
        if abs(v) > room:
            v = math.copysign(room, v)
    return v


@numba.njit(cache=True)
def tick(
    px: float,
    py: float,
    ph: float,
    pvx: float,
    pvy: float,
    qx: float,
    qy: float,
    qh: float,
    time_left: float,
    p: Params,
    wheels: np.ndarray,
    waypoints: np.ndarray,
    n_waypoints: np.ndarray,
    index: np.ndarray,
    queue: np.ndarray,
    queue_pos: np.ndarray,
    acc: np.ndarray,
    command: np.ndarray,
    use_command: bool,
    edges: np.ndarray,
    rng: np.random.Generator,
    estimate: np.ndarray,
    faults: np.ndarray,
    period: int,
) -> tuple[float, float, float, float, float, float]:
    """One control period (``period`` of the episode): the two control bodies' (vx, vy,
    omega) from the two poses."""
    gx, gy = qx - px, qy - py
    d = math.sqrt(gx * gx + gy * gy)
    gap = d - p.r0 - p.r1
    if p.triggers:  # a fault armed to strike once the predator is close
        for k in range(faults.shape[0]):
            if faults[k, F.F_TRIGGER] > 0.0 and d < faults[k, F.F_TRIGGER]:
                faults[k, F.F_TRIGGER] = 0.0
                faults[k, F.F_START] = period + faults[k, F.F_DELAY]
                faults[k, F.F_END] = faults[k, F.F_START] + faults[k, F.F_LENGTH]
    tally(px, py, gap, p, edges, acc)

    # the prey: its waypoints (or a direct wheel command), the brake, latency
    if use_command:
        wl, wr = command[0], command[1]
    else:
        # With actuation latency the controller acts on the pose it will have when this
        # command takes effect: its own last commands (as many as the latency it
        # assumes), integrated from the current pose (a Smith predictor).
        if p.odometry:
            ex, ey, eh = estimate[0], estimate[1], estimate[2]
        else:
            ex, ey, eh = px, py, ph
        sx0, sy0, sh0 = ex, ey, eh
        size = queue.shape[0]
        for j in range(p.assumed_latency):
            k = (queue_pos[0] + size - p.assumed_latency + j) % size
            qv, qw = wheels_to_twist(queue[k, 0], queue[k, 1], p.model_r0, p.model_base0)
            mid = eh + 0.5 * qw * p.ctrl_dt
            ex += qv * p.ctrl_dt * math.cos(mid)
            ey += qv * p.ctrl_dt * math.sin(mid)
            eh += qw * p.ctrl_dt
        v, om, i = follow(
            ex, ey, eh, waypoints[0], n_waypoints[0], index[0], time_left, p.top0, p.turn0,
            p.gain, p.turn_in_place, p.reach, p.arrive, p.reverse, p.turn_accel0, p.ctrl_dt,
        )  # fmt: skip
        index[0] = i
        # The brake: moving toward the predator (along the heading at either end of the
        # period, as the robot turns in it, or as the body actually moves), the prey must
        # be able to stop brake_gap short. A proximity reflex: on odometry it reads where
        # the predator is relative to the body (as a range sensor does), not the pose
        # estimate; the motion the latency predicts is carried over, turned into the
        # body's frame.
        v = brake(v, om, ex, ey, eh, sx0, sy0, sh0, px, py, ph, pvx, pvy, qx, qy, gap, p)
        wl, wr = twist_wheels(v, om, p.model_r0, p.model_base0, p.wmax0)
    latency = p.latency
    if p.spikes:  # a latency spike the controller does not know of
        for k in range(faults.shape[0]):
            if faults[k, F.F_KIND] == F.LATENCY_SPIKE and faults[k, F.F_START] <= period < faults[k, F.F_END]:
                latency += int(faults[k, F.F_MAG])
    if latency > 0 or p.assumed_latency > 0 or p.spikes:
        size = queue.shape[0]
        k = queue_pos[0]
        old_l, old_r = wl, wr
        if latency > 0:  # the command given ``latency`` periods ago takes effect now
            j = (k + size - latency) % size
            old_l, old_r = queue[j, 0], queue[j, 1]
        queue[k, 0], queue[k, 1] = wl, wr
        queue_pos[0] = (k + 1) % size
        wl, wr = old_l, old_r

    # the predator: its chase waypoint, stopping at the standoff distance (or a policy's
    # wheel command)
    if p.predator_wheels:
        ql, qr = command[2], command[3]
    else:
        v, om, i = follow(
            qx, qy, qh, waypoints[1], n_waypoints[1], index[1], time_left / p.pace1, p.top1,
            p.turn1, p.gain, p.turn_in_place, p.reach, p.arrive, False, p.turn_accel1, p.ctrl_dt,
        )  # fmt: skip
        index[1] = i
        free = max(0.0, d - p.standoff)
        v = min(v, math.sqrt(2.0 * p.decel1 * free), free / p.ctrl_dt)
        ql, qr = twist_wheels(v, om, p.model_r1, p.model_base1, p.wmax1)

    # noise on the commands (prey, then predator), then the wheels' own limits
    s0l = s0t = s1l = s1t = 0.0
    if p.wheel_noise > 0.0:
        if p.wheel_noise_prey:
            wl *= rng.normal(1.0, p.wheel_noise)
            wr *= rng.normal(1.0, p.wheel_noise)
        if p.wheel_noise_predator:
            ql *= rng.normal(1.0, p.wheel_noise)
            qr *= rng.normal(1.0, p.wheel_noise)
    if p.slip_long > 0.0:
        if p.slip_prey:
            s0l = rng.uniform(0.0, p.slip_long)
        if p.slip_predator:
            s1l = rng.uniform(0.0, p.slip_long)
    if p.slip_lat > 0.0:
        if p.slip_prey:
            s0t = rng.normal(0.0, p.slip_lat)
        if p.slip_predator:
            s1t = rng.normal(0.0, p.slip_lat)
    before_l, before_r = wheels[0, 0], wheels[0, 1]
    if p.wheel_faults:  # a weak motor: the wheel turns at a share of its command
        for k in range(faults.shape[0]):
            if faults[k, F.F_KIND] == F.WHEEL_AUTHORITY and faults[k, F.F_START] <= period < faults[k, F.F_END]:
                if faults[k, F.F_WHEEL] == 0.0:
                    wl *= 1.0 - faults[k, F.F_MAG]
                else:
                    wr *= 1.0 - faults[k, F.F_MAG]
    wheels[0, 0], wheels[0, 1] = limit_twist(
        wl, wr, wheels[0, 0], wheels[0, 1], p.model_r0, p.model_base0, p.wmax0, p.accel0, p.ctrl_dt
    )
    wheels[1, 0], wheels[1, 1] = limit_twist(
        ql, qr, wheels[1, 0], wheels[1, 1], p.model_r1, p.model_base1, p.wmax1, p.accel1, p.ctrl_dt
    )
    if p.wheel_faults:  # a stuck wheel turns at its held speed whatever it is told (the encoders see it)
        for k in range(faults.shape[0]):
            if faults[k, F.F_KIND] == F.WHEEL_STUCK and faults[k, F.F_START] <= period < faults[k, F.F_END]:
                side = int(faults[k, F.F_WHEEL])
                if math.isnan(faults[k, F.F_HELD]):  # held at its speed as the fault struck
                    held = before_l if side == 0 else before_r
                    faults[k, F.F_HELD] = 0.0 if faults[k, F.F_HOLD] else held
                wheels[0, side] = faults[k, F.F_HELD]
    v0, om0 = wheels_to_twist(wheels[0, 0], wheels[0, 1], p.wheel_r0, p.base0)
    v1, om1 = wheels_to_twist(wheels[1, 0], wheels[1, 1], p.wheel_r1, p.base1)
    if p.odometry:
        # dead reckoning: the encoders see the wheels turn, not the slip; the velocity is
        # held along the period's first heading, as the drive below holds it; the wheels'
        # geometry is the controller's model of it
        ev, eom = wheels_to_twist(wheels[0, 0], wheels[0, 1], p.model_r0, p.model_base0)
        estimate[0] += ev * p.ctrl_dt * math.cos(estimate[2])
        estimate[1] += ev * p.ctrl_dt * math.sin(estimate[2])
        estimate[2] += eom * p.ctrl_dt
    c0, n0, c1, n1 = math.cos(ph), math.sin(ph), math.cos(qh), math.sin(qh)
    f0, t0 = v0 * (1.0 - s0l), s0t * v0
    f1, t1 = v1 * (1.0 - s1l), s1t * v1
    return f0 * c0 - t0 * n0, f0 * n0 + t0 * c0, om0, f1 * c1 - t1 * n1, f1 * n1 + t1 * c1, om1


@numba.njit(cache=True)
def run_ticks(
    handles: np.ndarray,
    fns: np.ndarray,
    first: int,
    n: int,
    p: Params,
    wheels: np.ndarray,
    waypoints: np.ndarray,
    n_waypoints: np.ndarray,
    index: np.ndarray,
    queue: np.ndarray,
    queue_pos: np.ndarray,
    acc: np.ndarray,
    command: np.ndarray,
    use_command: bool,
    edges: np.ndarray,
    rng: np.random.Generator,
    estimate: np.ndarray,
    faults: np.ndarray,
    clock: np.ndarray,
    fix: np.ndarray,
    fault_rng: np.random.Generator,
) -> None:
    """Control periods ``first .. first + n - 1`` of a decision, Chipmunk called directly.

    ``handles``: space, prey body, prey control body, predator body, predator control
    body. ``fns``: step, get position, get angle, set velocity, set angular velocity, get
    velocity.
    """
    space, prey, prey_ctl, pred, pred_ctl = (
        handles[0],
        handles[1],
        handles[2],
        handles[3],
        handles[4],
    )
    f_step, f_pos, f_angle, f_vel, f_omega = fns[0], fns[1], fns[2], fns[3], fns[4]
    f_get_vel = fns[5]
    for t in range(first, first + n):
        px, py = C.call_get_vec(f_pos, prey)
        pvx, pvy = C.call_get_vec(f_get_vel, prey)
        ph = C.call_get_double(f_angle, prey)
        qx, qy = C.call_get_vec(f_pos, pred)
        qh = C.call_get_double(f_angle, pred)
        vx0, vy0, om0, vx1, vy1, om1 = tick(
            px, py, ph, pvx, pvy, qx, qy, qh, (p.ticks - t) * p.ctrl_dt, p, wheels, waypoints,
            n_waypoints, index, queue, queue_pos, acc, command, use_command, edges, rng, estimate,
            faults, clock[0],
        )  # fmt: skip
        C.call_set_vec(f_vel, prey_ctl, vx0, vy0)
        C.call_set_double(f_omega, prey_ctl, om0)
        C.call_set_vec(f_vel, pred_ctl, vx1, vy1)
        C.call_set_double(f_omega, pred_ctl, om1)
        for _ in range(p.substeps):
            C.call_set_double(f_step, space, p.sim_dt)
        clock[0] += 1
        if p.pose_faults and fix_arrives(faults, clock[0], fault_rng):
            fix[0], fix[1] = C.call_get_vec(f_pos, prey)
            fix[2] = C.call_get_double(f_angle, prey)
            fix[3], fix[4] = C.call_get_vec(f_pos, pred)
            fix[5] = C.call_get_double(f_angle, pred)


@numba.njit(cache=True)
def fix_arrives(faults: np.ndarray, period: int, fault_rng: np.random.Generator) -> bool:
    """Whether the prey's pose fix at the end of a control period (``period`` periods into
    the episode) arrives: not while a pose freeze is on, and with a pose dropout on, with
    probability 1 - its magnitude."""
    ok = True
    for k in range(faults.shape[0]):
        if faults[k, F.F_START] <= period < faults[k, F.F_END]:
            kind = faults[k, F.F_KIND]
            if kind == F.POSE_FREEZE:
                ok = False
            elif kind == F.POSE_DROPOUT and fault_rng.random() < faults[k, F.F_MAG]:
                ok = False
    return ok


FUNCTIONS = np.array(
    [
        C.SPACE_STEP,
        C.BODY_GET_POSITION,
        C.BODY_GET_ANGLE,
        C.BODY_SET_VELOCITY,
        C.BODY_SET_ANGULAR_VELOCITY,
        C.BODY_GET_VELOCITY,
    ],
    dtype=np.uintp,
)


def run_ticks_python(
    space: Any,
    prey: Any,
    pred: Any,
    first: int,
    n: int,
    p: Params,
    s: KernelState,
    use_command: bool,
    edges: np.ndarray,
    rng: np.random.Generator,
    fault_rng: np.random.Generator,
) -> None:
    """:func:`run_ticks` through pymunk's Python API (same numbers, slower)."""
    for t in range(first, first + n):
        px, py, ph = prey.pose()
        pvx, pvy = prey.body.velocity
        qx, qy, qh = pred.pose()
        vx0, vy0, om0, vx1, vy1, om1 = tick(
            px, py, ph, pvx, pvy, qx, qy, qh, (p.ticks - t) * p.ctrl_dt, p, s.wheels, s.waypoints,
            s.n_waypoints, s.index, s.queue, s.queue_pos, s.acc, s.command, use_command,
            edges, rng, s.estimate, s.faults, int(s.clock[0]),
        )  # fmt: skip
        prey.control.velocity = (vx0, vy0)
        prey.control.angular_velocity = om0
        pred.control.velocity = (vx1, vy1)
        pred.control.angular_velocity = om1
        for _ in range(p.substeps):
            space.step(p.sim_dt)
        s.clock[0] += 1
        if p.pose_faults and fix_arrives(s.faults, int(s.clock[0]), fault_rng):
            s.fix[:3] = prey.pose()
            s.fix[3:] = pred.pose()
