"""The task and everything that runs it: the spec, the env, training, the runner and the run store.

Installed as ``stairbench.benchmark``; importing ``stairbench`` registers the environment.
"""

ENV_ID = "StairClimb-v1"  # the version history is in stairbench.benchmark.env's docstring
ENV_IDS = {"ascent": ENV_ID, "descent": "StairDescent-v0"}
