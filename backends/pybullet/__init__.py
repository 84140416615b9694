"""PyBullet backend: the robot and staircase built with createMultiBody from the spec."""

from stairbench.backends.pybullet.backend import PybulletBackend

__all__ = ["PybulletBackend"]
