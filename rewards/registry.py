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
    ==========  ===============================================================  =====
    """

    progress: float
    instability: float
    projection: float
    on_incline: bool


RewardFn = Callable[[StepMeasures], dict[str, float]]
REWARDS: dict[str, RewardFn] = {}


def register_reward(name: str):
    """Function decorator: make a reward available to the env and the runner under ``name``."""

    def decorate(fn: RewardFn) -> RewardFn:
        if name in REWARDS and REWARDS[name] is not fn:
            raise ValueError(f"reward {name!r} is already registered")
        REWARDS[name] = fn
        return fn

    return decorate


def make_reward(name: str) -> RewardFn:
    if name not in REWARDS:
        raise ValueError(f"unknown reward {name!r}; valid rewards: {sorted(REWARDS)}")
    return REWARDS[name]
