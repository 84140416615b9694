"""The reward registry: a reward maps one control step's measures to named reward terms.

The env sums the terms into the step reward and reports each in ``info`` as ``reward_<term>``.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

from stairbench.core.registry import Registry, check_name


@dataclass(frozen=True)
class StepMeasures:
    """What one control step gives a reward to work with.

    ==========  ===============================================================  =====
    field       meaning                                                          unit
    ==========  ===============================================================  =====
    progress    Delta x / ||D_max|| over new ground only (paper Eq. 4's term)    -
    instability I, the height of G over A' beyond flat (0 off the incline)       m
    projection  P / P_max, the projected support-polygon ratio                   -
    on_incline  whether G's projection lies between the first and last nosing    -
    pitch_rate  |d(pitch)/dt| of the chassis, the mean of the IMU's samples      rad/s
                over the control period (``stairbench.backends.base.Motion``);
                NaN unless the task or the reward reads the motion
    tipped_over whether the robot tipped over in this step                       -
    peak_pitch  the largest |d(pitch)/dt| of the IMU's samples over the period    rad/s
    ==========  ===============================================================  =====
    """

    progress: float
    instability: float
    projection: float
    on_incline: bool
    pitch_rate: float = 0.0
    tipped_over: bool = False
    peak_pitch: float = 0.0


RewardFn = Callable[[StepMeasures], dict[str, float]]
REWARDS: Registry[RewardFn] = Registry("reward")


MOTION_READERS: set[str] = set()  # the rewards registered with reads_motion=True


def register_reward(name: str, *, reads_motion: bool = False):
    """Function decorator: make a reward available to the env and the runner under ``name``.

    A reward that reads ``pitch_rate`` or ``peak_pitch`` says so with ``reads_motion=True``: the
    engine feeds the IMU only when the task or the reward reads it, and the env stops an episode
    whose reward is not finite (an unread motion is NaN), naming the reward."""
    check_name("reward", name)

    def decorate(fn: RewardFn) -> RewardFn:
        REWARDS.add(name, fn, fn.__module__)
        if reads_motion:
            MOTION_READERS.add(name)
        return fn

    return decorate


def make_reward(name: str) -> RewardFn:
    return REWARDS[name]


def reads_motion(name: str) -> bool:
    return name in MOTION_READERS
