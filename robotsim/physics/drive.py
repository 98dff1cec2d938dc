"""Differential-drive robots: kinematics, wheel limits and the waypoint follower (pure functions).

A robot has two wheels of radius ``r`` a distance ``b`` apart. Wheel speeds
(rad/s) map to the body's forward speed and turn rate by

    v = r (w_right + w_left) / 2,        omega = r (w_right - w_left) / b.

The low-level controller turns "drive through these waypoints by the end of the
decision" into a twist for one control period (:func:`follow`): it aims at the
current waypoint (turning on the spot while the heading error is large, else
driving with a proportional heading correction) and paces its speed so that the
remaining path is covered in the remaining time, so a robot arrives at its last
waypoint as the decision ends instead of racing there and waiting. The functions
are compiled with numba because the physics kernel runs them every control period;
they are plain functions of floats and can be called from Python too.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import numba
import numpy as np

from robotsim.config import check_choice, check_range


@dataclass(frozen=True)
class RobotConfig:
    """A round differential-drive robot."""

    radius: float = 0.1
    """Body radius (m). 0.1 m fits a robot inside one hex tile of the default grid
    (inradius 0.119 m), so robots on neighbouring tiles do not overlap."""
    mass: float = 1.0
    """Body mass (kg)."""
    wheel_radius: float = 0.03
    """Wheel radius r (m)."""
    wheel_base: float = 0.2
    """Distance b between the wheels (m)."""
    max_wheel_speed: float = 50.0
    """Wheel speed limit (rad/s); the prey's default 50 rad/s x 0.03 m = 1.5 m/s top speed
    (the predator's default: half of it)."""
    max_wheel_accel: float = 2.5 / 0.03
    """Wheel acceleration limit (rad/s^2): 83.3 rad/s^2 is 2.5 m/s^2 at the rim of the
    default 0.03 m wheel, what TurtleBot3 Burger's navigation stack plans with
    (``acc_lim_x``); set it as ``a / wheel_radius`` for a rim acceleration ``a``. Until
    issue 31 the default was 300 (9 m/s^2, more than a small robot has; docs/physics.md,
    "A pace the robots can follow")."""
    friction_force: float = 40.0
    """Maximum force of the ground on the body (N): the pivot joint's max_force."""
    friction_torque: float = 4.0
    """Maximum torque of the ground on the body (N m): the gear joint's max_force."""

    def __post_init__(self) -> None:
        for name in ("radius", "mass", "wheel_radius", "wheel_base", "max_wheel_speed",
                     "max_wheel_accel", "friction_force", "friction_torque"):  # fmt: skip
            check_range(self, name, 0.0, 1e6, low_open=True)

    @property
    def top_speed(self) -> float:
        """Forward speed with both wheels at the limit (m/s)."""
        return self.max_wheel_speed * self.wheel_radius

    @property
    def braking(self) -> float:
        """Deceleration (m/s^2) the controllers plan with: a quarter of the wheels' limit,
        so that a planned stop is within reach while the robot also turns."""
        return 0.25 * self.max_wheel_accel * self.wheel_radius

    @property
    def top_turn_rate(self) -> float:
        """Turn rate on the spot with the wheels at the limit (rad/s)."""
        return 2.0 * self.top_speed / self.wheel_base

    @property
    def turn_accel(self) -> float:
        """Turning acceleration (rad/s^2) of the wheels' limit: ``2 max_wheel_accel r / b``."""
        return 2.0 * self.max_wheel_accel * self.wheel_radius / self.wheel_base


@dataclass(frozen=True)
class HeadingControl:
    """Parameters of the waypoint follower (:func:`follow`)."""

    turn_in_place: float = math.radians(60.0)
    """Heading error (rad) above which the robot turns on the spot."""
    gain: float = 10.0
    """Proportional gain on the heading error (rad/s per rad)."""
    reach: float = 0.06
    """A waypoint other than the last counts as passed within this distance (m)."""
    arrive: float = 0.02
    """The robot stops within this distance (m) of its last waypoint."""
    reverse: bool = True
    """Drive backwards toward a waypoint behind the robot (a round robot can), so that
    no turn exceeds 90 degrees."""
    predict_latency: bool = True
    """With actuation latency, steer from the pose predicted at the time the command
    takes effect (the commands still queued, integrated); False steers from the
    current pose, as a controller that does not know its latency would."""
    brake_gap: float = 0.05
    """The prey does not drive toward the predator once the gap between the bodies is
    below this (m); 0 turns the brake off."""
    assumed_latency_s: float | None = None
    """The actuation latency (s) the prey's controller predicts over (with
    ``predict_latency``); ``None``: the true one (``NoiseConfig.latency_s``), a best case.
    A whole number of control periods."""
    pose: Literal["true", "odometry"] = "odometry"
    """The pose the prey's waypoint follower steers from: "odometry", dead reckoning from
    its wheels' speeds (wheel noise included, slip unseen), fixed at each decision to the
    pose the prey senses (pose noise included), so that it plans and steers from one
    belief, as a robot does; "true", the body's pose, an idealised controller that sees
    where it is while its brain does not (the default until issue 31: with pose noise it
    drives from its true position to a destination planned from its sensed one, farther
    than a hex move, and a random prey's escapes rose from 0.35 to 0.83 at 0.5 m)."""
    turn_braking: bool = True
    """Turn no faster than the heading error can be stopped within at the robot's turning
    acceleration (``RobotConfig.turn_accel``), so that a turn does not overshoot; off,
    the turn rate is the gain times the error and overshoots once the gain or a low
    acceleration limit asks for more than the wheels can brake (the default gain at the
    default 2.5 m/s^2: 11.8 degrees past a 90 degree turn, 0.04 with it)."""

    def __post_init__(self) -> None:
        check_range(self, "turn_in_place", 0.0, math.pi, low_open=True)
        check_range(self, "gain", 0.0, 1e4, low_open=True)
        check_range(self, "reach", 0.0, 100.0, low_open=True)
        check_range(self, "arrive", 0.0, 100.0, low_open=True)
        check_range(self, "brake_gap", 0.0, 100.0)
        if self.assumed_latency_s is not None:
            check_range(self, "assumed_latency_s", 0.0, 600.0)
        check_choice(self, "pose", ("true", "odometry"))


@numba.njit(cache=True)
def wheels_to_twist(
    w_left: float, w_right: float, wheel_radius: float, wheel_base: float
) -> tuple[float, float]:
    """Forward speed (m/s) and turn rate (rad/s, counter-clockwise) of wheel speeds (rad/s)."""
    return wheel_radius * (w_right + w_left) / 2.0, wheel_radius * (w_right - w_left) / wheel_base


@numba.njit(cache=True)
def twist_to_wheels(
    v: float, omega: float, wheel_radius: float, wheel_base: float
) -> tuple[float, float]:
    """Inverse of :func:`wheels_to_twist`: (w_left, w_right)."""
    half = omega * wheel_base / 2.0
    return (v - half) / wheel_radius, (v + half) / wheel_radius


@numba.njit(cache=True)
def wrap_angle(a: float) -> float:
    """An angle in [-pi, pi)."""
    return (a + math.pi) % (2.0 * math.pi) - math.pi


@numba.njit(cache=True)
def twist_wheels(
    v: float, omega: float, wheel_radius: float, wheel_base: float, max_wheel_speed: float
) -> tuple[float, float]:
    """Wheel speeds of a twist, both scaled down together when one exceeds the limit
    (so that the turn is kept and the robot slows instead)."""
    w_left, w_right = twist_to_wheels(v, omega, wheel_radius, wheel_base)
    m = max(abs(w_left), abs(w_right))
    if m > max_wheel_speed:
        w_left, w_right = w_left * max_wheel_speed / m, w_right * max_wheel_speed / m
    return w_left, w_right


@numba.njit(cache=True)
def limit_twist(
    want_left: float,
    want_right: float,
    now_left: float,
    now_right: float,
    wheel_radius: float,
    wheel_base: float,
    max_speed: float,
    max_accel: float,
    dt: float,
) -> tuple[float, float]:
    """Wheel speeds that move from ``now`` toward ``want`` within the robot's limits.

    The acceleration limit acts on the twist (forward: ``max_accel * r``; turning:
    ``2 max_accel r / b``), as a differential-drive base controller does, rather than
    on each wheel: clamping each wheel alone mixes the turn into the forward speed,
    so a robot that brakes while it turns would not slow down. Both wheels are then
    scaled together to within +-``max_speed``.
    """
    v_want, om_want = wheels_to_twist(want_left, want_right, wheel_radius, wheel_base)
    v_now, om_now = wheels_to_twist(now_left, now_right, wheel_radius, wheel_base)
    dv = max_accel * wheel_radius * dt
    dom = 2.0 * dv / wheel_base
    v = min(max(v_want, v_now - dv), v_now + dv)
    om = min(max(om_want, om_now - dom), om_now + dom)
    return twist_wheels(v, om, wheel_radius, wheel_base, max_speed)


@numba.njit(cache=True)
def follow(
    x: float,
    y: float,
    heading: float,
    waypoints: np.ndarray,
    n_waypoints: int,
    index: int,
    time_left: float,
    top_speed: float,
    top_turn: float,
    gain: float,
    turn_in_place: float,
    reach: float,
    arrive: float,
    reverse: bool,
    turn_accel: float = 0.0,
    dt: float = 0.0,
) -> tuple[float, float, int]:
    """The twist (v, omega) that drives a robot through ``waypoints[index:n_waypoints]``.

    Passes waypoint ``index`` once within ``reach`` (the last one: stops within
    ``arrive``); aims at it, turning on the spot above ``turn_in_place`` of heading
    error (measured from the back when ``reverse`` and the waypoint lies behind);
    drives at most at the speed that covers the remaining path in ``time_left``.
    With ``turn_accel`` > 0 (rad/s^2) the turn rate is at most the one that can still be
    braked to zero within the heading error at that deceleration, in steps of ``dt``
    (the control period): ``sqrt(2 a |err| + (a dt / 2)^2) - a dt / 2``.
    Returns the twist and the index of the waypoint now aimed at.
    """
    last = n_waypoints - 1
    dx, dy = waypoints[index, 0] - x, waypoints[index, 1] - y
    dist = math.sqrt(dx * dx + dy * dy)
    while index < last and dist < reach:
        index += 1
        dx, dy = waypoints[index, 0] - x, waypoints[index, 1] - y
        dist = math.sqrt(dx * dx + dy * dy)
    if index == last and dist < arrive:
        return 0.0, 0.0, index
    path = dist
    for k in range(index, last):
        ex = waypoints[k + 1, 0] - waypoints[k, 0]
        ey = waypoints[k + 1, 1] - waypoints[k, 1]
        path += math.sqrt(ex * ex + ey * ey)
    err = wrap_angle(math.atan2(dy, dx) - heading)
    sign = 1.0
    if reverse and abs(err) > 0.5 * math.pi:
        err = wrap_angle(err + math.pi)
        sign = -1.0
    omega = max(-top_turn, min(top_turn, gain * err))
    if turn_accel > 0.0:
        half = 0.5 * turn_accel * dt
        stop = math.sqrt(2.0 * turn_accel * abs(err) + half * half) - half
        omega = max(-stop, min(stop, omega))
    v = 0.0
    if abs(err) <= turn_in_place:
        # the turn comes first: forward speed only from what the wheels have left
        room = top_speed * (1.0 - abs(omega) / top_turn)
        v = min(room * math.cos(err), path / time_left)
    return sign * v, omega, index
