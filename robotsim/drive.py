"""Differential-drive robots: kinematics, wheel limits and the low-level controller (pure functions).

A robot has two wheels of radius ``r`` a distance ``b`` apart. Wheel speeds
(rad/s) map to the body's forward speed and turn rate by

    v = r (w_right + w_left) / 2,        omega = r (w_right - w_left) / b.

The low-level controller turns "head for that point" into wheel speeds for one
control period: turn in place while the heading error is large, otherwise drive
at full speed with a proportional heading correction.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from robotsim.config import ConfigError, check_range


@dataclass(frozen=True)
class RobotConfig:
    """A round differential-drive robot."""

    radius: float = 0.12
    """Body radius (m)."""
    mass: float = 1.0
    """Body mass (kg)."""
    wheel_radius: float = 0.03
    """Wheel radius r (m)."""
    wheel_base: float = 0.2
    """Distance b between the wheels (m)."""
    max_wheel_speed: float = 33.0
    """Wheel speed limit (rad/s); 33 rad/s x 0.03 m ~ 1 m/s top speed."""
    max_wheel_accel: float = 200.0
    """Wheel acceleration limit (rad/s^2)."""
    friction_force: float = 40.0
    """Maximum force of the ground on the body (N): the pivot joint's max_force."""
    friction_torque: float = 4.0
    """Maximum torque of the ground on the body (N m): the gear joint's max_force."""

    def __post_init__(self) -> None:
        for name in ("radius", "mass", "wheel_radius", "wheel_base", "max_wheel_speed", "max_wheel_accel",
                     "friction_force", "friction_torque"):  # fmt: skip
            check_range(self, name, 0.0, low_open=True)

    @property
    def top_speed(self) -> float:
        """Forward speed with both wheels at the limit (m/s)."""
        return self.max_wheel_speed * self.wheel_radius


def wheels_to_twist(
    w_left: float, w_right: float, wheel_radius: float, wheel_base: float
) -> tuple[float, float]:
    """Forward speed (m/s) and turn rate (rad/s, counter-clockwise) of wheel speeds (rad/s)."""
    return wheel_radius * (w_right + w_left) / 2.0, wheel_radius * (w_right - w_left) / wheel_base


def twist_to_wheels(
    v: float, omega: float, wheel_radius: float, wheel_base: float
) -> tuple[float, float]:
    """Inverse of :func:`wheels_to_twist`: (w_left, w_right)."""
    half = omega * wheel_base / 2.0
    return (v - half) / wheel_radius, (v + half) / wheel_radius


def limit_wheels(
    target: tuple[float, float],
    current: tuple[float, float],
    max_speed: float,
    max_accel: float,
    dt: float,
) -> tuple[float, float]:
    """Clamp wheel speeds to +-``max_speed`` and their change to ``max_accel * dt``."""
    step = max_accel * dt
    out = []
    for want, now in zip(target, current, strict=True):
        want = min(max(want, -max_speed), max_speed)
        out.append(min(max(want, now - step), now + step))
    return out[0], out[1]


def wrap_angle(a: float) -> float:
    """An angle in [-pi, pi)."""
    return (a + math.pi) % (2.0 * math.pi) - math.pi


@dataclass(frozen=True)
class HeadingControl:
    """Parameters of the "head for a point" controller."""

    turn_in_place: float = math.radians(60.0)
    """Heading error (rad) above which the robot turns on the spot."""
    gain: float = 3.0
    """Proportional gain on the heading error (rad/s per rad)."""

    def __post_init__(self) -> None:
        check_range(self, "turn_in_place", 0.0, math.pi, low_open=True)
        if self.gain <= 0:
            raise ConfigError(f"HeadingControl.gain must be > 0, got {self.gain}")


def head_for(
    x: float, y: float, heading: float, tx: float, ty: float, robot: RobotConfig, control: HeadingControl,
    speed_scale: float = 1.0, arrive: float = 0.0,
) -> tuple[float, float]:  # fmt: skip
    """Wheel speeds that drive a robot at (x, y, heading) toward (tx, ty).

    Turns in place when the heading error exceeds ``control.turn_in_place``; else
    drives at ``speed_scale`` of top speed with a proportional correction. Within
    ``arrive`` metres of the point it stops.
    """
    dx, dy = tx - x, ty - y
    if dx * dx + dy * dy <= arrive * arrive:
        return 0.0, 0.0
    err = wrap_angle(math.atan2(dy, dx) - heading)
    omega_max = 2.0 * robot.top_speed / robot.wheel_base
    omega = max(-omega_max, min(omega_max, control.gain * err))
    v = 0.0 if abs(err) > control.turn_in_place else robot.top_speed * speed_scale * math.cos(err)
    w_left, w_right = twist_to_wheels(v, omega, robot.wheel_radius, robot.wheel_base)
    # keep the turn: scale both wheels down together if one exceeds the limit
    m = max(abs(w_left), abs(w_right))
    if m > robot.max_wheel_speed:
        w_left, w_right = w_left * robot.max_wheel_speed / m, w_right * robot.max_wheel_speed / m
    return w_left, w_right
