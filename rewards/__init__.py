"""Reward variants.  Importing this package registers the paper's three."""

from stairbench.rewards.registry import REWARDS, StepMeasures, make_reward, register_reward
from stairbench.rewards import paper as _paper  # noqa: F401  (registers default, nesm, sp)

__all__ = ["REWARDS", "StepMeasures", "make_reward", "register_reward"]

from stairbench.benchmark.entry_points import load_entry_points  # noqa: E402

load_entry_points("stairbench.rewards")
