"""Ascent, the paper's task: climb a five-step staircase from the ground to its upper landing."""

from __future__ import annotations

import numpy as np

from stairbench.benchmark.controller import ascent_rule
from stairbench.benchmark.tasks import DEFAULT_TASK, Task, register_task
from stairbench.core.spec import Layout, RobotSpec


def observation_bounds(robot: RobotSpec) -> tuple[np.ndarray, np.ndarray]:
    """p_x in [0, 1] m, the paper's horizon; p_y within ``RobotSpec.py_bounds``; the joint ranges."""
    py_lo, py_hi = robot.py_bounds
    return (np.array([0.0, py_lo, robot.phi_min, robot.phi_min]), np.array([1.0, py_hi, robot.phi_max, robot.phi_max]))


def on_the_landing(layout: Layout, chassis, footprint, backend, motion) -> bool:
    """O is D4 beyond the last nosing and above it, on the upper landing (paper IV)."""
    return float(chassis.pos[0]) >= layout.goal_x and float(chassis.pos[2]) > layout.stair.top_height


ASCENT = register_task(
    Task(
        name=DEFAULT_TASK,
        env_id="StairClimb-v1",
        descending=False,
        observation_bounds=observation_bounds,
        succeeded=on_the_landing,
        scripted=ascent_rule,
        analysis="stairbench.analysis.ascent",
    )
)
