"""stairbench: the stair-climbing task of Mitriakov et al. (FUZZ-IEEE 2020) in several engines.

Importing the package registers the Gymnasium id ``StairClimb-v0``.
"""

import gymnasium as gym

if "StairClimb-v0" not in gym.registry:
    gym.register(id="StairClimb-v0", entry_point="benchmark.env:StairClimbEnv")
