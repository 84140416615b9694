"""The robot's rigid parts, derived once from RobotSpec for every engine.

Backends turn these parts into engine objects; none of them computes a dimension itself.

Body tree: ``chassis`` (free, its frame's origin O the midpoint of the main axle line) carries the
main-track axles and two flipper pairs hinged on the main track's end axles. Each flipper's frame
sits at its pivot with x pointing to the tip; the rear one is turned half a turn about z, so that a
positive angle about the frame's -y raises either tip. Each axle is one body with a left and a right
capsule wheel.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

from stairbench.core.spec import RobotSpec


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
    offset_x: float = 0.0
    mass_centre: tuple[float, float] | None = None  # (x, z); None: the box's centre

    @property
    def centre_of_mass(self) -> tuple[float, float, float]:
        """Where the hull's mass sits in the chassis frame."""
        x, z = self.mass_centre if self.mass_centre is not None else (self.offset_x, self.offset_z)
        return (x, 0.0, z)


def chassis(robot: RobotSpec) -> Chassis:
    """The hull between the main tracks (``RobotSpec.hull``; by default the track's length, 1 cm
    inside each main track and 0.14 m tall, its belly 3 cm above the track bottom)."""
    if robot.hull is None:
        inner = robot.main_track_y - robot.track_width / 2 - 0.01
        half = (robot.track_length / 2, inner, 0.07)
    else:
        length, width, height = robot.hull
        half = (length / 2, width / 2, height / 2)
    return Chassis(half, robot.hull_z, robot.chassis_mass, robot.hull_x, robot.hull_mass_centre)


def flippers(robot: RobotSpec) -> tuple[Flipper, Flipper]:
    half_l = robot.track_length / 2

    def pair(name: str, pivot_x: float, yaw: float, which: str) -> Flipper:
        y, width = robot.flipper_track_y_of(which), robot.flipper_width_of(which)
        return Flipper(name, pivot_x, yaw, robot.flipper_length, y, width / 4, robot.flipper_mass)

    return pair("front_flipper", half_l, 0.0, "front"), pair("rear_flipper", -half_l, math.pi, "rear")


def wheels(robot: RobotSpec) -> list[Wheel]:
    """Main-track axles first, then each flipper's axles from pivot to tip."""
    out = [
        Wheel(
            f"main_wheel{i}",
            "chassis",
            x,
            robot.wheel_radius,
            robot.main_track_y,
            robot.track_width / 2,
            robot.axle_mass,
            +1.0,
        )
        for i, x in enumerate(robot.main_wheel_x)
    ]
    for flip, pair in zip(flippers(robot), ("front", "rear")):
        axis = +1.0 if flip.yaw == 0.0 else -1.0
        out += [
            Wheel(
                f"{flip.name}_wheel{j}",
                flip.name,
                s,
                robot.flipper_wheel_radius(s, pair),
                robot.flipper_track_y_of(pair),
                robot.flipper_width_of(pair) / 2,
                robot.flipper_wheel_mass,
                axis,
            )
            for j, s in enumerate(robot.flipper_wheel_s)
        ]
    return out


def _flipper_point(f: Flipper, s: float, phi: float) -> tuple[float, float]:
    """Chassis-frame (x, z) of the point s along flipper ``f`` raised by ``phi`` (the frame's
    hinge is about -y, so a positive angle lifts the tip of either flipper)."""
    direction = 1.0 if f.yaw == 0.0 else -1.0
    return f.pivot_x + direction * s * math.cos(phi), s * math.sin(phi)


def centre_of_mass(robot: RobotSpec, front: float, rear: float) -> tuple[float, float, float]:
    """The whole robot's centre of mass in the chassis frame, with the flippers at ``front`` and
    ``rear`` rad: what every backend must report (``Backend.centre_of_mass``) for this posture.

    The parts' masses sit where every engine puts them: the hull's at its box centre, each flipper
    pair's at its mid-length, each axle's on its axis.  The robot is symmetric about its x-z plane.
    """
    hull = chassis(robot)
    hull_x, _, hull_z = hull.centre_of_mass
    parts = [(hull.mass, hull_x, hull_z)]
    angles = dict(zip((f.name for f in flippers(robot)), (front, rear)))
    flips = {f.name: f for f in flippers(robot)}
    for f in flippers(robot):
        parts.append((f.mass, *_flipper_point(f, f.length / 2, angles[f.name])))
    for w in wheels(robot):
        parts.append(
            (w.mass, w.x, 0.0)
            if w.parent == "chassis"
            else (w.mass, *_flipper_point(flips[w.parent], w.x, angles[w.parent]))
        )
    total = sum(m for m, _, _ in parts)
    return (sum(m * x for m, x, _ in parts) / total, 0.0, sum(m * z for m, _, z in parts) / total)


@lru_cache(maxsize=8)
def resting_centroid_height(robot: RobotSpec) -> float:
    """Height of the centre of mass over a plane on which the robot lies flat, flippers flat: the
    zero of the instability I."""
    return robot.wheel_radius + centre_of_mass(robot, 0.0, 0.0)[2]
