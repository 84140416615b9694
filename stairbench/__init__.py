"""stairbench: the stair-climbing task of Mitriakov et al. (FUZZ-IEEE 2020) in MuJoCo, PyBullet and DART.

Importing the package registers the Gymnasium id ``StairClimb-v1`` (``gym.make("StairClimb-v1",
backend="mujoco")``; rl-zoo3: ``--gym-packages stairbench``).  Its parts:

==========================  ==========================================================================
``stairbench.benchmark``    the spec, the env, rewards' and noise's inputs, training, the runner, the run store
``stairbench.backends``     the physics engines behind one interface, and their registry
``stairbench.rewards``      the reward registry and the paper's three rewards
``stairbench.analysis``     tables, figures, claims and comparisons from a result tree
``stairbench.cli``          the ``stairbench`` command
==========================  ==========================================================================
"""

import gymnasium as gym

from stairbench.benchmark import ENV_ID

__all__ = ["ENV_ID"]

if ENV_ID not in gym.registry:
    gym.register(id=ENV_ID, entry_point="stairbench.benchmark.env:StairClimbEnv")
