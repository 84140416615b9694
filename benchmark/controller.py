"""Hand-written flipper rules of (p_x, p_y): the reference policies and the tests' climber and descender.

Each reads only the observation the learner gets, so what it achieves is achievable by a policy of
the same inputs.  Each task names its rule (``Task.scripted``).  Ascent's, :class:`AscentController`,
has three phases, told apart by where the next nosing is relative to the chassis origin O:

* the nosing is high above O (``p_y > mount_height``) and near (``p_x < mount_reach``): raise the
  front flipper so that its driven underside, not its tip, meets the nosing and hauls the front up;
* otherwise keep the front flipper nearly flat (slightly raised, so that it meets the next nosing
  with its underside), and the robot rides on the nosings;
* O is above the next nosing (``p_y < push_height``): push the rear flipper down so that the rear
  is lifted and the centroid is carried over the nosing instead of see-sawing on it.

The thresholds were searched on the Table I staircases in MuJoCo and PyBullet (162 rules,
the engineering log) and taken where the rule climbs all three in both with the closest episode lengths,
its neighbouring values doing so too.  A robot on which that rule fails gets thresholds of its own
(:data:`ROBOT_RULES`, chosen by :mod:`stairbench.benchmark.rule_search`).  Descent has its own
rule, :class:`DescentController`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from stairbench.core.robots import get_robot
from stairbench.core.spec import RobotSpec


@dataclass(frozen=True)
class AscentController:
    """Flipper targets in rad; call with an observation, get ``(psi_front, psi_rear)``."""

    mount_height: float = 0.2
    mount_reach: float = 0.7
    front_mount: float = 0.5
    front_rest: float = 0.2
    push_height: float = 0.0
    rear_push: float = -0.6
    rear_rest: float = 0.0

    def angles(self, obs: np.ndarray) -> tuple[float, float]:
        p_x, p_y = float(obs[0]), float(obs[1])
        mounting = p_y > self.mount_height and p_x < self.mount_reach
        front = self.front_mount if mounting else self.front_rest
        rear = self.rear_push if p_y < self.push_height else self.rear_rest
        return front, rear

    def __call__(self, obs: np.ndarray, env) -> np.ndarray:
        """The normalised action for ``env`` (a TraversalEnv, possibly wrapped)."""
        return env.unwrapped.angles_to_action(np.array(self.angles(obs)))


@dataclass(frozen=True)
class DescentController:
    """The scripted descent: both flippers held lowered, the front one raised to flat while the next
    nosing is more than ``reach`` ahead.  Lowered flippers reach the tread below before the centroid
    crosses a nosing, which shortens the fall that pitches the robot; near a nosing the front one
    drops to meet it.

    Chosen from 48 rules (16 fixed postures and 32 of this form) as the one with the lowest mean
    peak pitch rate that descends all of the first 30 tuning staircases (seeds 0-29) in MuJoCo
    (docs/descent-preregistration.md, v0): 2.59 rad/s, against 2.62 for both flippers held at -0.4 rad;
    under v1's episode it still descends all of them (2.47 rad/s), so it was kept.
    """

    reach: float = 0.3
    front_near: float = -0.4
    front_far: float = 0.0
    rear: float = -0.4

    def angles(self, obs: np.ndarray) -> tuple[float, float]:
        return (self.front_near if float(obs[0]) < self.reach else self.front_far), self.rear

    def __call__(self, obs: np.ndarray, env) -> np.ndarray:
        return env.unwrapped.angles_to_action(np.array(self.angles(obs)))


# Robots on which the default robot's ascent rule fails, and the rule each got instead.  Absolem's,
# from rule_search's 324 rules on tuning staircases 0-29 in MuJoCo (results/calibration/
# mujoco-absolem_rules.csv): it climbs 23 of them, the default's rule 9; it keeps its front
# flippers level between nosings and its rear flippers 0.3 rad down.
ROBOT_RULES: dict[RobotSpec, AscentController] = {
    get_robot("absolem"): AscentController(front_rest=0.0, rear_rest=-0.3),
}


def ascent_rule(robot: RobotSpec) -> AscentController:
    """Ascent's scripted rule for ``robot``: its own where it has one, else the default robot's."""
    return ROBOT_RULES.get(robot, AscentController())


def descent_rule(robot: RobotSpec) -> DescentController:
    """Descent's scripted rule, the same for every robot."""
    return DescentController()
