"""The tasks and everything that runs them: the spec, the task registry, the env, training, the
runner and the run store.

Installed as ``stairbench.benchmark``; importing ``stairbench`` registers every task's environment.
"""
