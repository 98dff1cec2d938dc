"""Configuration of the physics world: time steps, robots, control, noise, range sensor.

Frozen dataclasses, validated on construction (NaN and infinities included), loaded
from TOML by :func:`robotsim.config.from_mapping` like every other config.
"""

from __future__ import annotations

from dataclasses import dataclass, field, fields

from robotsim.config import ConfigError, check_nested, check_range
from robotsim.physics.drive import HeadingControl, RobotConfig


@dataclass(frozen=True)
class NoiseConfig:
    """Seeded disturbances, all zero by default. They act on top of the waypoint control."""

    wheel_speed: float = 0.0
    """Std of multiplicative wheel-speed noise, per wheel per control period."""
    slip_longitudinal: float = 0.0
    """Forward speed lost to slip: a fraction U[0, this] per control period."""
    slip_lateral: float = 0.0
    """Sideways slip velocity: N(0, this x forward speed) per control period."""
    pose_position: float = 0.0
    """Std (m) of the sensed x and y, applied before discretisation."""
    pose_heading: float = 0.0
    """Std (rad) of the sensed heading."""
    latency: int = 0
    """Actuation latency: wheel commands take effect this many control periods later."""
    predator_speed: float = 0.0
    """Predator top speed x (1 + U[-this, this]), drawn per episode."""
    range_sensor: float = 0.0
    """Std (m) of the range sensor's readings (the env's ``vector`` observation)."""

    def __post_init__(self) -> None:
        for name in (
            "wheel_speed",
            "slip_lateral",
            "pose_position",
            "pose_heading",
            "range_sensor",
        ):
            check_range(self, name, 0.0, 10.0)
        check_range(self, "slip_longitudinal", 0.0, 1.0)
        check_range(self, "predator_speed", 0.0, 0.99)
        check_range(self, "latency", 0, 1000)

    @property
    def any(self) -> bool:
        """Whether any noise source is on."""
        return any(getattr(self, f.name) for f in fields(self))


@dataclass(frozen=True)
class RangeSensorConfig:
    """A ring of range sensors on the prey (segment queries against walls and obstacles)."""

    beams: int = 16
    """Number of beams, evenly spaced around the robot, the first straight ahead."""
    max_range: float = 3.0
    """Longest reading (m); a beam that hits nothing reads this."""

    def __post_init__(self) -> None:
        check_range(self, "beams", 1, 360)
        check_range(self, "max_range", 0.0, 1000.0, low_open=True)


@dataclass(frozen=True)
class PhysicsConfig:
    """The physics world: time steps, the two robots, control and noise.

    The defaults make one decision mean what it means on the hex grid: the prey
    drives through the (up to) two tiles of the hex world's move, the predator
    through its one chase tile, each paced to arrive as the decision ends; the top
    speeds (prey 1.5 m/s, predator half of that) leave room for turning.
    """

    sim_dt: float = 1.0 / 120.0
    """Physics time step (s)."""
    ctrl_dt: float = 1.0 / 30.0
    """Wheel-control period (s): a multiple of ``sim_dt``."""
    decision_dt: float = 0.5
    """Brain decision period (s): a multiple of ``ctrl_dt``."""
    prey: RobotConfig = field(default_factory=RobotConfig)
    predator: RobotConfig = field(default_factory=lambda: RobotConfig(max_wheel_speed=25.0))
    """Half the prey's top speed by default (the paper's prey moves twice as often)."""
    control: HeadingControl = field(default_factory=HeadingControl)
    noise: NoiseConfig = field(default_factory=NoiseConfig)
    sensor: RangeSensorConfig = field(default_factory=RangeSensorConfig)
    standoff: float | None = None
    """Centre-to-centre distance (m) at which the predator stops short of the prey (the
    hex world's "never onto the prey"); ``None``: one tile spacing plus both radii."""
    clearance_margin: float = 0.05
    """Room (m) kept between a robot and walls or obstacles at every waypoint."""
    iterations: int = 10
    """Constraint-solver iterations per step."""
    collision_slop: float = 0.002
    """Overlap (m) that Chipmunk tolerates between shapes before pushing them apart
    (pymunk's default of 0.1 is in pixels; here the unit is the metre)."""
    penetration_tolerance: float = 0.03
    """Deepest allowed overlap of a robot with an obstacle or wall (m), checked in tests."""

    def __post_init__(self) -> None:
        check_nested(self)
        check_range(self, "sim_dt", 0.0, 1.0, low_open=True)
        check_range(self, "ctrl_dt", 0.0, 10.0, low_open=True)
        check_range(self, "decision_dt", 0.0, 600.0, low_open=True)
        check_range(self, "iterations", 1, 1000)
        check_range(self, "clearance_margin", 0.0, 1.0)
        check_range(self, "collision_slop", 0.0, 0.1)
        check_range(self, "penetration_tolerance", 0.0, 1.0, low_open=True)
        if self.standoff is not None:
            check_range(self, "standoff", 0.0, 1000.0, low_open=True)
            touch = self.prey.radius + self.predator.radius
            if self.standoff <= touch:
                raise ConfigError(
                    f"PhysicsConfig.standoff ({self.standoff}) must exceed the sum of the radii "
                    f"({touch}), or the predator would stop only once it touches the prey"
                )
        for outer, inner, a, b in (
            ("ctrl_dt", "sim_dt", self.ctrl_dt, self.sim_dt),
            ("decision_dt", "ctrl_dt", self.decision_dt, self.ctrl_dt),
        ):
            ratio = a / b
            if ratio < 1 - 1e-9 or abs(ratio - round(ratio)) > 1e-6:
                raise ConfigError(
                    f"PhysicsConfig.{outer} ({a}) must be a whole multiple of {inner} ({b}); ratio {ratio:.6g}"
                )
        if self.substeps * self.ticks > 10**6:
            raise ConfigError(
                f"PhysicsConfig: {self.substeps * self.ticks} physics steps per decision "
                "(decision_dt / sim_dt) is more than the limit of 10^6"
            )

    @property
    def substeps(self) -> int:
        """Physics steps per control period."""
        return round(self.ctrl_dt / self.sim_dt)

    @property
    def ticks(self) -> int:
        """Control periods per decision."""
        return round(self.decision_dt / self.ctrl_dt)

    def standoff_for(self, tile_spacing: float) -> float:
        """The predator's standoff distance (m) on a grid with this tile spacing."""
        if self.standoff is not None:
            return self.standoff
        return tile_spacing + self.prey.radius + self.predator.radius
