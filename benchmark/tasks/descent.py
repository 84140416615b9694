"""Descent, the follow-up's task (Mitriakov et al., IEEE RAM 2021): the same staircases, descended.

The robot starts on the upper landing facing the stairs, as far before the top nosing as an ascent
starts before the first riser, and drives along +x down to the ground (``StairSpec.descending``).
Its p_y is negative (the next nosing is below O), so its bounds are the ascent's mirrored, widened
by the wheel radius at which O rides over the nosing it is measured to; the noise keeps the
ascent's scale.

Success is the robot off the staircase (:func:`off_the_staircase`): the last drop, when the rear
comes off the last step, is inside the episode and its peaks.  Version history of
``StairDescent`` (a change that can move learning results gets a new version, as in Gymnasium):

* v1: success once the robot has come off the last step and rests on the ground (before: when O
  was D4 past the last nosing, where the rear flipper only reaches it); the chassis's motion read
  through one IMU model in every engine (``stairbench.backends.base.MotionTrace``: 20 ms
  samples, each the mean rate over its period; before: each engine's own step, 12 ms in MuJoCo and
  20 ms elsewhere).
* v0: removed; asking for it raises Gymnasium's ``DeprecatedEnv``, which names v1.
"""

from __future__ import annotations

import numpy as np

from stairbench.benchmark.controller import descent_rule
from stairbench.benchmark.tasks import PAPER_CONDITIONS, Task, register_task
from stairbench.core.spec import Layout, RobotSpec

# Declared before the v1 runs (docs/descent-preregistration.md).  Resting: the IMU's largest
# |pitch rate| over the control period below a quarter of the smallest drop's peak (about 2 rad/s in
# every engine), where rolling on the ground reads below 0.05 rad/s.  On the ground: every contact
# within 1 cm of z = 0, where the lowest tread of any generated staircase is 0.5 H_critical above.
SETTLED_PITCH_RATE = 0.5  # rad/s
GROUND_CONTACT_Z = 0.01  # m
# descent's safety is in its shocks: the episode statistics its runs store beyond ascent's
METRICS = ("peak_pitch_rate", "peak_vertical_accel", "tipped_over")


def observation_bounds(robot: RobotSpec) -> tuple[np.ndarray, np.ndarray]:
    """Ascent's p_y bounds mirrored and widened by the wheel radius (see the module docstring)."""
    py_lo, py_hi = robot.py_bounds
    py_lo, py_hi = -(py_hi + robot.wheel_radius), -py_lo
    return (np.array([0.0, py_lo, robot.phi_min, robot.phi_min]), np.array([1.0, py_hi, robot.phi_max, robot.phi_max]))


def off_the_staircase(layout: Layout, chassis, footprint: np.ndarray, backend, motion) -> bool:
    """The robot has come off the last step and rests on the ground: O is D4 beyond the last nosing
    (the cheap test first); every track and flipper is past the last riser (each footprint corner,
    an axle's end, more than the largest wheel's radius beyond the riser's x); it touches
    the terrain only on the ground (``GROUND_CONTACT_Z``); and it has settled
    (``SETTLED_PITCH_RATE``), so the drop's rebound is inside the episode."""
    if float(chassis.pos[0]) < layout.goal_x or motion.peak_pitch_rate > SETTLED_PITCH_RATE:
        return False
    riser_x = layout.stair.last_nosing_x
    if float(footprint[:, 0].min()) - backend.robot.wheel_radius <= riser_x:
        return False
    contacts = backend.contacts().points
    return len(contacts) > 0 and bool((contacts[:, 2] < GROUND_CONTACT_Z).all() and (contacts[:, 0] > riser_x).all())


DESCENT = register_task(
    Task(
        name="descent",
        env_id="StairDescent-v1",
        descending=True,
        observation_bounds=observation_bounds,
        succeeded=off_the_staircase,
        scripted=descent_rule,
        rewards=("pitch-rate", "shock"),
        metrics=METRICS,
        reads_motion=True,
        conditions=(*PAPER_CONDITIONS, "pitch-rate-none", "shock-none"),
        calibration="stairbench.benchmark.tasks.descent_calibration",
        analysis="stairbench.analysis.descent",
    )
)
