"""Reward variants.  Importing this package registers the paper's three and descent's two
(``pitch-rate``, ``shock``), in that order, then the plugins' (entry-point group ``stairbench.rewards``)."""

from stairbench.rewards import paper as _paper  # noqa: F401  (registers default, nesm, sp)

# isort: split
from stairbench.rewards import descent as _descent  # noqa: F401  (registers pitch-rate and shock)
from stairbench.rewards.registry import REWARDS, StepMeasures, make_reward, reads_motion, register_reward

__all__ = ["REWARDS", "StepMeasures", "make_reward", "reads_motion", "register_reward"]

from stairbench.core.entry_points import load_entry_points

load_entry_points("stairbench.rewards")
