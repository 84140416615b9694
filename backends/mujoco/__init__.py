"""MuJoCo backend: the robot and staircase generated as MJCF from the spec."""

from stairbench.backends.mujoco.backend import MujocoBackend, robot_mjcf

__all__ = ["MujocoBackend", "robot_mjcf"]
