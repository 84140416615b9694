"""Everything that must differ between engines, in one place.

The geometry comes from :mod:`stairbench.core.spec` for every engine; what is here is how each engine is
asked to simulate it.  Change an engine's numbers here and nowhere else.

==================  ==========================  ===========================  ==========================
quantity            MuJoCo                      PyBullet                     DART
==================  ==========================  ===========================  ==========================
friction combining  max of the pair: both mu    product: robot 1, terrain    min of the pair: both mu
                                                mu
collision           built-in, capsule-box       built-in                     ODE detector
timestep            12 ms, implicit-fast        20 ms                        20 ms
contact solver      Newton, 50 iterations       sequential impulse, 50       NSGS, Coulomb cone, 60
                                                iterations (Absolem 200),    sweeps
                                                cone friction
track servo         velocity actuator kv,       VELOCITY_CONTROL, force cap  SERVO joint (velocity
                    force cap                                                constraint), force cap,
                                                                             commanded MuJoCo's kv
                                                                             droop; axle rotors
flipper servo       position actuator kp,       POSITION_CONTROL gains,      SERVO joint commanded
                    joint damping               force cap                    gain x error, force cap
flipper speed       setpoint ramped every       POSITION_CONTROL             the commanded speed
limit               substep                     maxVelocity                  clipped every substep
robot motion        3-D (free joint)            3-D (free base)              sagittal plane (planar
                                                                             joint), see DartParams
==================  ==========================  ===========================  ==========================
"""

from __future__ import annotations

from dataclasses import dataclass, replace

from stairbench.core.robots import get_robot
from stairbench.core.spec import RobotSpec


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
    measurement of the scripted climbs).

    Some robots need more (:data:`PYBULLET_ITERATIONS`).  The solver has not converged when a
    loaded wheel stands still while its motor, commanding the belt speed (6.6-21 rad/s), pushes at
    under half its torque cap: a real motor there would turn the wheel or slip it.  On the default
    robot's and the Jaguar's scripted climbs (Table I and the 4 x 4 held-out grid) no wheel does so
    at 50.  On Absolem's (36 wheels, the lightest 0.075 kg, with a tenth of the default's smallest
    spin inertia) 41% of the loaded wheel-steps do at 50, and it climbs none of the 19 staircases,
    held at the first riser by its standing tip wheels; at 100, 3% and 9 climbs; at 150 and 200,
    none and 13, MuJoCo's outcomes on Table I (small and medium climbed, big tipped over
    backward).  Absolem gets 200: the climbs had stopped changing at 150, and a learning policy
    tries postures the rule does not."""

    timestep: float = 0.02
    iterations: int = 50
    robot_friction: float = 1.0
    flipper_position_gain: float = 0.6
    flipper_velocity_gain: float = 1.0


@dataclass(frozen=True)
class DartParams:
    """DART 6.20 (dartpy); each choice measured on the scripted climbs of Table I and the held-out
    4 x 4 grid (REPRODUCE.md, "DART", gives the sweep):

    * Contact solver: NSGS with the exact Coulomb cone (``NsgsFrictionSolver``).  DART's default,
      the Dantzig boxed LCP (with its PGS fallback), is three times as fast but climbs 1 of the 16
      held-out staircases and fails medium and big: the driven tip wheels spin against a riser
      face without lifting the front.  The same rule climbs there in MuJoCo, Bullet and with NSGS.
      DART's PGS solver has no Python constructor.
    * The track servo, ``wheel_kv``: a DART servo joint meets its commanded speed exactly (up to its
      force cap), where MuJoCo's velocity actuator is a proportional speed controller (kv 4 N m
      s/rad) whose loaded wheels run at 76-90% of the belt speed on the nosings.  Each substep a
      wheel is commanded ``belt speed / r - torque / wheel_kv`` with the torque its servo applied
      in the substep before: MuJoCo's law, one substep late.  With it DART's robot covers
      0.149 m in its first 0.3 s from rest (MuJoCo 0.150 m, the exact servo 0.158 m).  On flat
      ground its wheels then push against each other by up to 4 N m (hard contacts leave the load
      split open) and it cruises at 0.565 m/s, 94% of the belt speed (MuJoCo and Bullet 0.600).
      One command per track instead (the belt couples its wheels) climbs Table I in 27/32/41
      steps, 15% faster than MuJoCo on small, as the exact servo does.  DART's implicit joint
      damping as the controller fails: the robot needs 1.5 s to reach 0.5 m/s.  None: the exact
      servo.
    * ``wheel_rotor_inertia``: a rotor on every axle (kg m^2 about its axis, a gear motor's
      reflected inertia, MuJoCo's armature), the pitch inertia it carries taken off the hull so
      that the rigid robot's is the spec's.  Without it a wheel's spin inertia is tiny beside the
      chassis (7e-4 kg m^2 against 18 kg), the track constraints are ill-conditioned, and NSGS
      does not converge: in a scripted climb of big with 100 sweeps, 125 of 690 solves converged,
      478 stopped at the cap and 87 failed and were solved again by PGS, the fallback.  With 0.003
      and 60 sweeps, 347 converged, 358 stopped at the cap and none failed (48 sweeps on average).
      MuJoCo's 0.02 here would be more pitch inertia than the hull has.
    * ``contact_sweeps``: NSGS's Gauss-Seidel sweeps per step (``contact_tolerance`` ends a solve
      early).  With rotor 0.003 and the droop law: 60 sweeps climb Table I in 32/36/47 control
      steps (MuJoCo 32/38/45) and all 16 held-out staircases at about 120 control steps/s; 50 (and
      rotor 0.004) in 33/36/44 and 16; 40 (rotor 0.005) in 33/37/46 but 15 of 16.  With the exact
      servo, no rotor, the stored model until this one: 40 sweeps climbed 1 of 16 and failed
      medium and big, 100 climbed 33/37/46 and all 16 at about 85 control steps/s, 150-300 changed
      the climbs non-monotonically.  A rotor of 0.01 with 40 sweeps converges at 133 control
      steps/s but is an easier task: with the exact servo Table I in 27/31/42 and 19% untrained
      success; with the droop law one fixed posture climbs big, which no posture does in MuJoCo or
      Bullet (0.005 and 0.003 climb none).  Prescribing the wheel speeds (DART's VELOCITY
      actuators, no force cap) makes the task trivial (the untrained policy climbs 60%).
    * ``timestep``: 20 ms, 15 substeps of the 0.3 s control period, as Bullet; with the exact servo
      and 100 sweeps, at 15 ms the rule climbs 15 of the 16 held-out staircases, at 25 ms 13 and
      not big.
    * Detector: ODE.  FCL replaces capsules with spheres; Bullet's detector climbs the same at 25%
      less speed; DART's own climbs 14 of 16 held-out staircases at 40% of the speed.
    * Planar motion: NSGS resolves the statically indeterminate left/right load split unevenly (at
      rest on flat ground it puts all 233 N on the right wheels), which with a free root steers the
      symmetric robot sideways: it ends its scripted climbs 0.37 m off the centre line on average
      (with 40 sweeps 0.69 m, off the 2 m wide staircase on 4 of 16).  MuJoCo and Bullet keep |y|
      below 1 mm on the same climbs.  The task is symmetric, so DART's robot moves in the x-z plane
      (a planar root joint: x, z and pitch) and the artefact cannot steer it; contacts stay 3-D.
    * ``flipper_gain``: the servo's commanded speed is ``flipper_gain * (target - angle)`` clipped to
      the gear limit, so a flipper turns at the limit until within 0.055 rad and then settles with a
      0.1 s time constant.
    """

    timestep: float = 0.02
    contact_sweeps: int = 60
    contact_tolerance: float = 1e-4
    flipper_gain: float = 10.0
    wheel_rotor_inertia: float = 0.003
    wheel_kv: float | None = 4.0


MUJOCO = MujocoParams()
PYBULLET = PybulletParams()
DART = DartParams()

# The robots on which PyBullet's solver needs more than PYBULLET's iterations to converge (the
# measure and the counts: PybulletParams); every other robot, the default among them, has 50.
PYBULLET_ITERATIONS: dict[RobotSpec, int] = {get_robot("absolem"): 200}


def pybullet_params(robot: RobotSpec) -> PybulletParams:
    return replace(PYBULLET, iterations=PYBULLET_ITERATIONS.get(robot, PYBULLET.iterations))
