"""Everything that must differ between engines, in one place.

The geometry comes from :mod:`benchmark.spec` for every engine; what is here is how each engine is
asked to simulate it.  Change an engine's numbers here and nowhere else.

==================  ==========================  ===========================  ==========================
quantity            MuJoCo                      PyBullet                     DART
==================  ==========================  ===========================  ==========================
friction combining  max of the pair: both mu    product: robot 1, terrain    min of the pair: both mu
                                                mu
collision           built-in, capsule-box       built-in                     ODE detector
timestep            12 ms, implicit-fast        20 ms                        20 ms
contact solver      Newton, 50 iterations       sequential impulse, 50       NSGS, Coulomb cone, 100
                                                iterations, cone friction    sweeps
track servo         velocity actuator kv,       VELOCITY_CONTROL, force cap  SERVO joint (velocity
                    force cap                                                constraint), force cap
flipper servo       position actuator kp,       POSITION_CONTROL gains,      SERVO joint commanded
                    joint damping               force cap                    gain x error, force cap
flipper speed       setpoint ramped every       POSITION_CONTROL             the commanded speed
limit               substep                     maxVelocity                  clipped every substep
robot motion        3-D (free joint)            3-D (free base)              sagittal plane (planar
                                                                             joint), see DartParams
==================  ==========================  ===========================  ==========================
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


@dataclass(frozen=True)
class DartParams:
    """DART 6.20 (dartpy); each choice measured on the scripted climbs of Table I and the held-out
    4 x 4 grid (REPRODUCE.md, "DART", gives the sweep):

    * Contact solver: NSGS with the exact Coulomb cone (``NsgsFrictionSolver``).  DART's default,
      the Dantzig boxed LCP (with its PGS fallback), is three times as fast but climbs 1 of the 16
      held-out staircases and fails medium and big: the driven tip wheels spin against a riser
      face without lifting the front.  The same rule climbs there in MuJoCo, Bullet and with NSGS.  DART's PGS solver has no
      Python constructor.
    * ``contact_sweeps``: NSGS's Gauss-Seidel sweeps per step (``contact_tolerance`` would end a
      step's sweeps earlier; it rarely does).  A wheel's spin inertia is tiny beside the chassis
      (7e-4 kg m^2 against 18 kg) and the track drives are force-capped velocity constraints, so
      the problem is ill-conditioned and NSGS does not converge: the climbs change with the sweeps,
      not monotonically.  40 climb 1 of 16 held-out staircases and fail medium and big; 80 fail big;
      100 climb Table I in 33/37/46 control steps (MuJoCo: 32/38/45) and all 16; 150 in 28/33/42 and
      all 16; 200 fail big; 300 climb in 27/30/37 and 15 of 16; at 61, 68, 52-60, 51, 42 and 31
      control steps/s.  100 is the fewest with which the rule climbs all 19 staircases.  Even there
      a step's solve is mixed: in a scripted climb of big, 125 of 690 solves converged, 478 stopped
      at the cap (NSGS accepts those) and 87 failed and were solved again by the constraint
      solver's fallback, PGS (``NsgsFrictionSolver.getStats``).  Prescribing the wheel speeds
      instead (DART's VELOCITY actuators, no force cap) converges at 40 sweeps but makes the task
      trivial (the untrained policy climbs 60 %, the mid-range posture 30 %).  MuJoCo's rotor
      inertia (armature) has no DART joint equivalent; ``wheel_rotor_inertia`` puts a rotor into
      the wheel bodies, and MuJoCo's 0.02 there would be more pitch inertia than the hull has.
    * ``timestep``: 20 ms, 15 substeps of the 0.3 s control period, as Bullet; at 15 ms the rule
      climbs 15 of the 16 held-out staircases, at 25 ms 13 and not big.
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
    * ``wheel_rotor_inertia``: a rotor on every axle (kg m^2 about its axis), the pitch inertia it
      carries taken off the hull; 0, none.  0.01 conditions the problem so that NSGS converges (no
      failed solve, 34 sweeps on average under a cap of 40, 102-133 control steps/s), but the
      converged task is easier than the calibration anchors allow: Table I in 27/31/42 steps, 15-18%
      shorter than MuJoCo's on small and medium, and 19% untrained success.  DART's track servo is a
      hard velocity constraint up to its cap, where MuJoCo's velocity actuator (kv 4 N m s/rad)
      lets its loaded wheels run at 76-90% of the belt speed on the nosings.  Emulating that damper
      with DART's implicit joint damping fails: on flat ground the robot needs 1.5 s to reach 0.5
      m/s, where MuJoCo's reaches the belt speed within one control step (the damping is implicit
      in DART's forward dynamics but, it seems, not in its contact solve).  REPRODUCE.md ("DART,
      the third engine") has the measurements.
    """

    timestep: float = 0.02
    contact_sweeps: int = 100
    contact_tolerance: float = 1e-4
    flipper_gain: float = 10.0
    wheel_rotor_inertia: float = 0.0


MUJOCO = MujocoParams()
PYBULLET = PybulletParams()
DART = DartParams()
