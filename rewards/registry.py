"""The reward registry: a reward maps one control step's measures to named reward terms.

The env sums the terms into the step reward and reports each in ``info`` as ``reward_<term>``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable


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
                over the control period (``stairbench.backends.base.Motion``)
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
REWARDS: dict[str, RewardFn] = {}


def check_name(kind: str, name: str) -> None:
    """A registered name is a path component of every run directory: a non-empty string without
    '/' or whitespace.  Hyphens are allowed; conditions are parsed with the registries."""
    if not (isinstance(name, str) and name and "/" not in name and not any(c.isspace() for c in name)):
        raise ValueError(f"{kind} name {name!r} must be a non-empty string without '/' or whitespace")


def register_reward(name: str):
    """Function decorator: make a reward available to the env and the runner under ``name``."""
    check_name("reward", name)

    def decorate(fn: RewardFn) -> RewardFn:
        if name in REWARDS and REWARDS[name] is not fn:
            from stairbench.benchmark.provenance import origin

            raise ValueError(f"reward {name!r} is registered twice: by {origin(REWARDS[name].__module__)} and by "
                             f"{origin(fn.__module__)}")
        REWARDS[name] = fn
        return fn

    return decorate


def make_reward(name: str) -> RewardFn:
    if name not in REWARDS:
        raise ValueError(f"unknown reward {name!r}; valid rewards: {sorted(REWARDS)}")
    return REWARDS[name]
