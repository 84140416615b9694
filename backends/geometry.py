"""The robot's rigid parts, derived once from RobotSpec for every engine.

Backends turn these parts into engine objects; none of them computes a dimension itself.

Body tree: ``chassis`` (free, its frame is the centroid G) carries the main-track axles and two
flipper pairs hinged on the main track's end axles.  Each flipper's frame sits at its pivot with x
pointing to the tip; the rear one is turned half a turn about z, so that a positive angle about the
frame's -y raises either tip.  Each axle is one body with a left and a right capsule wheel.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from benchmark.spec import RobotSpec


@dataclass(frozen=True)
class Wheel:
    """One axle: a left and a right capsule wheel spinning about the parent frame's y axis."""

    name: str
    parent: str
    x: float
    radius: float
    track_y: float
    half_width: float
    mass: float
    axis_y: float  # +1 or -1: the sign of the parent-frame y axis about which it rolls forward


@dataclass(frozen=True)
class Flipper:
    name: str
    pivot_x: float
    yaw: float
    length: float
    plate_y: float
    plate_half_width: float
    mass: float


@dataclass(frozen=True)
class Chassis:
    half_extents: tuple[float, float, float]
    offset_z: float
    mass: float


def chassis(robot: RobotSpec) -> Chassis:
    """The hull between the main tracks; its belly sits 3 cm above the track bottom."""
    inner = robot.main_track_y - robot.track_width / 2 - 0.01
    return Chassis((robot.track_length / 2, inner, 0.07), 0.01, robot.chassis_mass)


def flippers(robot: RobotSpec) -> tuple[Flipper, Flipper]:
    half_l = robot.track_length / 2
    common = dict(length=robot.flipper_length, plate_y=robot.flipper_track_y,
                  plate_half_width=robot.flipper_track_width / 4, mass=robot.flipper_mass)
    return (Flipper("front_flipper", half_l, 0.0, **common),
            Flipper("rear_flipper", -half_l, math.pi, **common))


def wheels(robot: RobotSpec) -> list[Wheel]:
    """Main-track axles first, then each flipper's axles from pivot to tip."""
    out = [
        Wheel(f"main_wheel{i}", "chassis", x, robot.wheel_radius, robot.main_track_y,
              robot.track_width / 2, robot.axle_mass, +1.0)
        for i, x in enumerate(robot.main_wheel_x)
    ]
    for flip in flippers(robot):
        axis = +1.0 if flip.yaw == 0.0 else -1.0
        out += [
            Wheel(f"{flip.name}_wheel{j}", flip.name, s, robot.flipper_wheel_radius(s),
                  robot.flipper_track_y, robot.flipper_track_width / 2, robot.axle_mass, axis)
            for j, s in enumerate(robot.flipper_wheel_s)
        ]
    return out
