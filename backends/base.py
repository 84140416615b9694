"""What a physics engine must answer for the stair-climbing task, and nothing about rewards.

A backend knows physics only (dm_control's *physics* half): it builds a world from a
:class:`~stairbench.benchmark.spec.RobotSpec` and a :class:`~stairbench.benchmark.spec.StairSpec`, takes flipper targets,
advances one control period and answers physical queries.  Observation, reward and termination are
the task's, in :mod:`stairbench.benchmark.env`, written once above every backend.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass

import numpy as np

from stairbench.benchmark.spec import RobotSpec, StairSpec


@dataclass(frozen=True)
class Pose:
    """A body frame in the world: position (3,) and rotation matrix (3, 3), columns = body axes."""

    pos: np.ndarray
    rot: np.ndarray


@dataclass(frozen=True)
class Contacts:
    """Robot-terrain contacts after the last step: world points (n, 3) and normal forces (n,) in N."""

    points: np.ndarray
    normal_forces: np.ndarray


class Backend(ABC):
    """A physics engine running the robot on a staircase.

    ==================  ==========================================================================
    method              contract
    ==================  ==========================================================================
    build(stair)        (re)build the world for this staircase; the robot is not yet placed
    reset(x, phi)       place the robot at rest, its chassis origin O at x and its flipper angles
                        phi; rebuilds the world so that a seeded episode is bit-identical to a
                        previous one
    set_flippers(psi)   flipper position targets (front, rear) in rad, inside [psi_min, psi_max]
    set_track_drive(b)  whether the tracks are driven (force-capped velocity servos) or free
    step()              advance one control period
    chassis_pose()      Pose of the chassis frame (origin mid-way along the main axle line, x
                        forward along the robot, z up)
    centre_of_mass()    world position (3,) of the whole robot's centre of mass, the centroid G
    flipper_poses()     (front, rear) Poses at the pivots, x along the flipper towards its tip
    flipper_angles()    measured (front, rear) angles in the flipper frames, rad
    contacts()          robot-terrain Contacts
    close()             release engine resources
    ==================  ==========================================================================
    """

    name: str = ""

    def __init__(self, robot: RobotSpec, control_period: float):
        self.robot = robot
        self.control_period = control_period

    def substeps(self, timestep: float) -> int:
        """Physics steps of ``timestep`` seconds in one control period (at least one)."""
        return max(1, round(self.control_period / timestep))

    @abstractmethod
    def build(self, stair: StairSpec) -> None: ...

    @abstractmethod
    def reset(self, x: float, flipper_angles: tuple[float, float]) -> None: ...

    @abstractmethod
    def set_flippers(self, front: float, rear: float) -> None: ...

    @abstractmethod
    def set_track_drive(self, on: bool) -> None: ...

    @abstractmethod
    def step(self) -> None: ...

    @abstractmethod
    def chassis_pose(self) -> Pose: ...

    @abstractmethod
    def centre_of_mass(self) -> np.ndarray: ...

    @abstractmethod
    def flipper_poses(self) -> tuple[Pose, Pose]: ...

    @abstractmethod
    def flipper_angles(self) -> tuple[float, float]: ...

    @abstractmethod
    def contacts(self) -> Contacts: ...

    def close(self) -> None:
        """Release engine resources; the default has none to release."""


BACKENDS: dict[str, type[Backend]] = {}


def register_backend(name: str):
    """Class decorator: make a Backend available to the env and the runner under ``name``."""

    from stairbench.rewards.registry import check_name

    check_name("backend", name)

    def decorate(cls: type[Backend]) -> type[Backend]:
        if name in BACKENDS and BACKENDS[name] is not cls:
            from stairbench.benchmark.provenance import origin

            raise ValueError(f"backend {name!r} is registered twice: by {origin(BACKENDS[name].__module__)} "
                             f"({BACKENDS[name].__qualname__}) and by {origin(cls.__module__)} ({cls.__qualname__})")
        cls.name = name
        BACKENDS[name] = cls
        return cls

    return decorate


def make_backend(name: str, robot: RobotSpec, control_period: float) -> Backend:
    """Instantiate the registered backend ``name``."""
    if name not in BACKENDS:
        raise ValueError(f"unknown backend {name!r}; valid backends: {sorted(BACKENDS)}")
    return BACKENDS[name](robot, control_period)
