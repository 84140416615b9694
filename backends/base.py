"""What a physics engine must answer for the stair-climbing task, and nothing about rewards.

A backend knows physics only (dm_control's *physics* half): it builds a world from a
:class:`~stairbench.core.spec.RobotSpec` and a :class:`~stairbench.core.spec.StairSpec`, takes flipper targets,
advances one control period and answers physical queries.  Observation, reward and termination are
the task's, in :mod:`stairbench.benchmark.env`, written once above every backend.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass

import numpy as np

from stairbench.core.registry import Registry, check_name
from stairbench.core.spec import RobotSpec, StairSpec


@dataclass(frozen=True)
class Pose:
    """A body frame in the world: position (3,) and rotation matrix (3, 3), columns = body axes."""

    pos: np.ndarray
    rot: np.ndarray


# The inertial measurement unit every engine is read through.  Xsens's MTi, an IMU common on
# tracked robots of this class, outputs strapdown-integrated increments, dq and dv, at a configurable
# rate: each sample is the angle turned and the velocity gained over its own sample period, so the
# reading is the mean rate over that period (a box filter, -3 dB at 0.44 / period).  We sample at
# 50 Hz, an output rate of the MTi and the step of the coarsest engine here (PyBullet's and DART's
# 20 ms), so that no engine reads the motion at a rate or a bandwidth another cannot: 22 Hz.
IMU_PERIOD = 0.02  # s


@dataclass(frozen=True)
class Motion:
    """How the chassis moved over the last control period, as the IMU read it (``IMU_PERIOD``
    samples, each the mean over its 20 ms): a shock is shorter than a control period, so the values
    at control steps alone would miss it.

    ===================  ======================================================================  ======
    field                meaning                                                                 unit
    ===================  ======================================================================  ======
    pitch_rate           the period's last sample of d(pitch)/dt, pitch positive nose up         rad/s
    mean_pitch_rate      the mean of |d(pitch)/dt| over the period's samples                     rad/s
    peak_pitch_rate      the largest |d(pitch)/dt| of them                                       rad/s
    peak_vertical_accel  the largest |dv_z/dt| of the chassis over them (gravity removed: 0 at    m/s^2
                         rest, 9.81 in free fall)
    ===================  ======================================================================  ======
    """

    pitch_rate: float
    mean_pitch_rate: float
    peak_pitch_rate: float
    peak_vertical_accel: float


class MotionTrace:
    """The IMU over an engine: collects the chassis's velocities after each engine step into
    ``IMU_PERIOD`` samples and those into the control period's :class:`Motion`.

    An engine that steps by semi-implicit Euler moves its bodies over a step with the velocity at
    the step's end, so over a step of ``timestep`` the pitch rate is that velocity and the
    acceleration is the velocity's change over the step.  A sample integrates both over its 20 ms,
    splitting an engine step that straddles two samples (MuJoCo's 12 ms), as an IMU integrates
    its sensors' signal between outputs.  Times are kept in whole microseconds, so that the
    samples fall on the same instants in every engine.
    """

    def __init__(self, timestep: float, period: float = IMU_PERIOD):
        self.timestep = timestep
        self._step_us, self._period_us = round(timestep * 1e6), round(period * 1e6)
        if self._step_us < 1:
            raise ValueError(f"MotionTrace needs an engine timestep of at least 1 us, got {timestep!r} s")
        self.restart()

    def restart(self) -> None:
        """At rest after a reset, at the start of a sample: the first acceleration is taken from v_z = 0."""
        self._vz = 0.0
        self._filled = 0  # microseconds of the current sample already integrated
        self._angle = self._dv = 0.0
        self.begin()

    def begin(self) -> None:
        self._n = 0
        self._sum = self._peak = self._accel = self._last = 0.0

    def add(self, pitch_rate: float, vertical_speed: float) -> None:
        accel = (vertical_speed - self._vz) / self.timestep
        self._vz = vertical_speed
        left = self._step_us
        while left:
            take = min(left, self._period_us - self._filled)
            self._angle += pitch_rate * take
            self._dv += accel * take
            self._filled += take
            left -= take
            if self._filled == self._period_us:
                self._sample(self._angle / self._period_us, self._dv / self._period_us)
                self._angle = self._dv = 0.0
                self._filled = 0

    def _sample(self, rate: float, accel: float) -> None:
        size = abs(rate)
        self._n += 1
        self._sum += size
        self._peak = max(self._peak, size)
        self._accel = max(self._accel, abs(accel))
        self._last = rate

    def motion(self) -> Motion:
        return Motion(self._last, self._sum / self._n if self._n else 0.0, self._peak, self._accel)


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
    reset(x, phi)       place the robot at rest on the surface under x (``start_height``), its
                        chassis origin O at x and its flipper angles phi; rebuilds the world so
                        that a seeded episode is bit-identical to a previous one
    set_flippers(psi)   flipper position targets (front, rear) in rad, inside [psi_min, psi_max]
    set_track_drive(b)  whether the tracks are driven (force-capped velocity servos) or free
    step()              advance one control period
    launch(h, rate)     after a reset: lift the robot h straight up and turn its chassis at
                        ``rate`` (pitch, nose up > 0), nothing else moving: a known motion for
                        the IMU's test
    motion()            the chassis's pitch rate and vertical acceleration over that period,
                        read after every engine step while ``read_motion`` is true (the env sets
                        it from its task; reading changes no state, it only costs time)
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
    read_motion: bool = True

    def __init__(self, robot: RobotSpec, control_period: float):
        self.robot = robot
        self.control_period = control_period

    _stair: StairSpec | None = None  # what ``build`` was last given

    @property
    def stair(self) -> StairSpec:
        """The staircase of the last ``build``."""
        if self._stair is None:
            raise RuntimeError(f"backend {self.name!r}: build(stair) comes before anything else")
        return self._stair

    def start_height(self, stair: StairSpec, x: float) -> float:
        """Where O is placed at a reset: one wheel radius, and 2 mm to settle, over the surface at x
        (the ground before an ascent, the upper landing before a descent)."""
        return stair.surface_height(x) + self.robot.wheel_radius + 0.002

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
    def launch(self, height: float, pitch_rate: float) -> None: ...

    @abstractmethod
    def motion(self) -> Motion: ...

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

    def render(self, width: int = 640, height: int = 480) -> np.ndarray:
        """An RGB image of the scene from the shared camera (``stairbench.backends.look``)."""
        raise RuntimeError(f"backend {self.name!r} draws no images: it has no render(width, height)")

    def close(self) -> None:  # noqa: B027  (a default, not a duty: an engine without resources keeps it)
        """Release engine resources; the default has none to release."""


BACKENDS: Registry[type[Backend]] = Registry("backend", describe=lambda cls: f" ({cls.__qualname__})")


def register_backend(name: str):
    """Class decorator: make a Backend available to the env and the runner under ``name``."""
    check_name("backend", name)

    def decorate(cls: type[Backend]) -> type[Backend]:
        BACKENDS.add(name, cls, cls.__module__)
        cls.name = name
        return cls

    return decorate


def make_backend(name: str, robot: RobotSpec, control_period: float) -> Backend:
    """Instantiate the registered backend ``name``."""
    return BACKENDS[name](robot, control_period)
