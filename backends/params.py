"""Everything that must differ between engines, in one place.

The geometry comes from :mod:`benchmark.spec` for every engine; what is here is how each engine is
asked to simulate it.  Change an engine's numbers here and nowhere else.

============================  ==================================  ==================================
quantity                      MuJoCo                              PyBullet
============================  ==================================  ==================================
friction combining            max of the two geoms: both get mu   product: robot 1.0, terrain mu
physics timestep              4 ms, implicit-fast integrator      10 ms, sequential impulse
solver iterations             Newton, 50 iterations               40 iterations
track servo                   velocity actuator kv, force cap     VELOCITY_CONTROL, force cap
flipper servo                 position actuator kp + joint damp.  POSITION_CONTROL gains, force cap
flipper speed limit           setpoint ramped every 5 substeps    POSITION_CONTROL maxVelocity
============================  ==================================  ==================================
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class MujocoParams:
    timestep: float = 0.012
    iterations: int = 50
    wheel_kv: float = 4.0
    wheel_armature: float = 0.02
    flipper_kp: float = 600.0
    flipper_damping: float = 30.0
    flipper_armature: float = 0.1
    ramp_substeps: int = 1


@dataclass(frozen=True)
class PybulletParams:
    """``iterations``: at 20 the sequential-impulse solver leaves the 24-link robot slipping on the
    nosings (scripted climbs of 43/53/72 steps against MuJoCo's 35/40/48); at 40 it climbs in
    35/39/47, for about 10% more time per control step (102 against 112 steps/s, one noisy
    measurement of the scripted climbs)."""

    timestep: float = 0.02
    iterations: int = 50
    robot_friction: float = 1.0
    flipper_position_gain: float = 0.6
    flipper_velocity_gain: float = 1.0


MUJOCO = MujocoParams()
PYBULLET = PybulletParams()
