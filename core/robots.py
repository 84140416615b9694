"""The robot registry: named ``RobotSpec`` presets, as rewards and learners are named.

``--robot NAME`` on the command line and ``gym.make(..., robot=NAME)`` look a robot up here; a
plugin adds one with :func:`register_robot` from a module named in the entry-point group
``stairbench.robots`` (or given to ``--plugin``).  A run of any robot but ``default`` names its
robot in its path (``<task prefix><robot>/<backend>/...``) and in its hashed config.

Three presets are built in:

* ``default``, our Absolem-class robot (``RobotSpec()``), on which the paper's baselines were
  made; docs/robots.md sets its figures beside the authors' own Absolem model.
* ``jaguar``, the follow-up's second robot, the Dr Robot Jaguar V4, from its authors' model.
* ``absolem``, the follow-up's first robot, the NIFTi UGV, from its authors' model: what
  docs/robots.md measures the default against.
"""

from __future__ import annotations

import math

from stairbench.core.entry_points import load_entry_points
from stairbench.core.registry import Registry, caller_module
from stairbench.core.spec import DEFAULT_ROBOT, RobotSpec

DEFAULT_ROBOT_NAME = "default"
ROBOTS: Registry[RobotSpec] = Registry("robot")


def register_robot(name: str, robot: RobotSpec) -> RobotSpec:
    """Make ``robot`` available as ``--robot name``; a robot is a frozen ``RobotSpec``, whose own
    checks have run when it was made."""
    if not isinstance(robot, RobotSpec):
        raise TypeError(f"register_robot({name!r}, ...) needs a RobotSpec, got {type(robot).__name__}")
    return ROBOTS.add(name, robot, caller_module())


def get_robot(name: str) -> RobotSpec:
    return ROBOTS[name]


def robot_named(robot: str | RobotSpec) -> RobotSpec:
    """A robot given by name or as a spec (``gym.make``'s ``robot=``)."""
    if isinstance(robot, RobotSpec):
        return robot
    if not isinstance(robot, str):
        raise TypeError(f"robot must be a registered name or a RobotSpec, got {type(robot).__name__}")
    return ROBOTS[robot]


register_robot(DEFAULT_ROBOT_NAME, DEFAULT_ROBOT)

# The Jaguar V4 as its authors simulated it: gwaxG/robot_ws, simulation/models/jag.urdf (MIT-style
# licence, (c) 2021 Andrei Mitriakov).  Figures taken from the file, and where each goes:
#
#   base_link collision box 0.55 x 0.37 x 0.135 m at z 0.1, inertial 10.14 kg at z 0.1
#       -> hull (0.55, 0.37, 0.135), its centre on the main axle line (hull_z 0)
#   left/right_track at y = +-0.245, z 0.1, fixed to base_link; 3.03 kg each; box 0.46 x 0.18 x
#   0.06 m with end cylinders of radius 0.09, 0.06 wide, at x = +-0.23
#       -> track_length 0.46, wheel_radius 0.09, height 0.18 (2 r), track_width 0.06
#   four *_arm (flipper) joints at (+-0.23, +-0.315, 0.1): on the main end axles, outboard
#   0.5 kg each; wheels of radius 0.09 (at the pivot) and 0.035 (0.23 m on), 0.06 wide
#       -> flipper_length 0.23, flipper_tip_radius 0.035, flipper_track_width 0.06,
#          width 2 (0.315 + 0.03) = 0.69, track_gap (0.315 - 0.03) - (0.245 + 0.03) = 0.01
#
# Without the arm (arm_1..3, 1.0 + 0.5 + 0.5 kg, and the 2.0 kg ball): its joints are revolute and
# the follow-up does not say where it held them, so any fixed posture would be our guess, and a
# 2 kg mass 0.5 m up moves G more than any other choice here.  So 18.2 kg in all (22.2 with it).
#
# Masses: the tracks are fixed to base_link, so the hull carries them (10.14 + 6.06 kg), less the
# wheels' share; a flipper pair is 1.0 kg with its wheels.  The file does not split the wheels off
# the tracks and flippers, and our wheels take equal shares per axle (RobotSpec.axle_mass), so the
# share is ours to choose.  Rule: the hull may be no heavier against an axle than the default
# robot's is (18.0 / 0.170 = 106), the ratio every engine's settings were chosen at: an iterative
# contact solver converges more slowly as the masses of linked bodies grow apart.  (A first split,
# 0.05 kg an axle, ratio 311, left PyBullet's robot stuck at the first riser of every Table I
# staircase at its 50 solver iterations, and climbing them at 100; that is how the ratio came to
# matter.)  0.14 kg x 25 axles = 3.5 kg, 13 on the main track and 6 on each flipper pair: the hull
# is 16.2 - 1.82 = 14.38 kg (ratio 103) and a flipper pair 1.0 - 0.84 = 0.16 kg, so the file's
# track and flipper masses are kept exactly.
#
# wheel_spacing_max 0.04 m: the flipper tip wheel is 0.035 m, and at the default's 0.06 m the notch
# between its wheels would be 15 mm deep, where a nosing wedges; at 0.04 m it is 5.7 mm, below the
# default robot's 6.7 mm (RobotSpec.track_notch_depth).  Chosen by that rule, before any run.
#
# Flipper range: the authors' real-robot interface (AndreiMitriakov/jagcontrol) commands each pair
# within +-pi/4, so psi is [-pi/4, pi/4], and the joints have the default's 0.15 rad beyond it.
# Not in the file, so the default's: the track speed, the drives' torques and the flipper speed,
# so that the two robots differ in geometry and mass only.
JAGUAR = register_robot(
    "jaguar",
    RobotSpec(
        track_length=0.46,
        flipper_length=0.23,
        height=0.18,
        width=0.69,
        track_width=0.06,
        flipper_track_width=0.06,
        wheel_radius=0.09,
        flipper_tip_radius=0.035,
        wheel_spacing_max=0.04,
        chassis_mass=14.38,
        flipper_mass=0.16,
        wheels_mass=3.5,
        phi_min=-math.pi / 4 - 0.15,
        phi_max=math.pi / 4 + 0.15,
        psi_min=-math.pi / 4,
        psi_max=math.pi / 4,
        track_gap=0.01,
        hull=(0.55, 0.37, 0.135),
        hull_z=0.0,
    ),
)

# Absolem (the NIFTi UGV) as its authors simulated it: gwaxG/robot_ws,
# nifti_robot_description/urdf/nifti_robot.urdf (MIT-style licence, (c) 2021 Andrei Mitriakov).
# Figures taken from the file, and where each goes (x ahead, z up from the main axle line, which
# is the tracks' wheel axis at z 0.01855 in base_link):
#
#   left/right_track at y = +-0.1985: box 0.50 long, 0.09728 wide, 0.18094 tall, wheels of radius
#   0.09047 at x = +-0.25; 6.06 kg each, its centre at z 0.0141
#       -> track_length 0.50, wheel_radius 0.09047, height 0.18094 (2 r), track_width 0.09728
#   flippers hinged on the track ends 0.0735 outboard (y = +-0.272), 0.33 axle to axle, 0.75 kg
#   each; front: 0.08681 wide, centred 0.0185 inboard of the hinge, tip wheel radius 0.058;
#   rear: 0.04981 wide, on the hinge, tip wheel radius 0.029
#       -> flipper_length 0.33, flipper_track_width 0.08681, flipper_tip_radius 0.058,
#          rear_flipper_track_width 0.04981, rear_flipper_tip_radius 0.029; both pairs' outer
#          faces at y = +-0.2969, so width 0.59381; the rear pair flush against the main track
#          (0.1985 + 0.0486 = 0.2471 = 0.272 - 0.0249), so track_gap 0; the front pair reaches
#          0.037 m inboard over the main tracks' outer edges, as in the file
#   base_link collision box 0.50017 x 0.24093 x 0.139 m centred at x -0.122, z 0.118
#       -> hull (0.50017, 0.24093, 0.139), hull_x -0.122, hull_z 0.118 - 0.01855 = 0.09945
#   fixed to base_link: body 6.746, battery 3.18, laser 1.1, omnicam 2.414, top box 0.24, antenna
#   0.56 kg: 14.24 kg, their centre at x -0.0765, z 0.1732 (the camera mast lifts it)
#
# Masses, 29.36 kg in all as in the file: the hull carries the fixed parts and the tracks less
# their wheels; a flipper pair is 1.5 kg with its wheels.  The wheels' share keeps the rule the
# Jaguar's comment gives (the hull no heavier against an axle than the default's 106) and the file's
# flipper masses exactly; equal shares cannot (the tip wheel's 36 axles would need 0.22 kg each,
# and a flipper pair's 10 can have at most 0.15), so the flipper axles get their own:
# flipper_axle_mass 0.075 kg (half a flipper's mass in its wheels), the main axles 0.25 kg
# (16 x 0.25 = 4.0): wheels_mass 5.5, chassis_mass 14.24 + 12.12 - 4.0 = 22.36 (ratio 89),
# flipper_mass 1.5 - 0.75 = 0.75.  The hull's mass centre: 14.24 kg at (-0.0765, 0.1546) and
# the tracks' 8.12 kg at (0, -0.0045), so (-0.0487, 0.0968); the whole robot's is then 0.037 m
# behind the axles' midpoint, as the file's.
#
# wheel_spacing_max 0.035 m: at the 0.029 m tip wheel a notch no deeper than the default robot's
# 6.7 mm (RobotSpec.track_notch_depth): 5.1 mm.  Chosen by that rule, before any run.
#
# Not in the file, so the default's: the joint and commanded flipper ranges (the file's joints
# are continuous), the track speed, the drives' torques and the flipper speed.
ABSOLEM = register_robot(
    "absolem",
    RobotSpec(
        track_length=0.50,
        flipper_length=0.33,
        height=0.18094,
        width=0.59381,
        track_width=0.09728,
        flipper_track_width=0.08681,
        wheel_radius=0.09047,
        flipper_tip_radius=0.058,
        wheel_spacing_max=0.035,
        chassis_mass=22.36,
        flipper_mass=0.75,
        wheels_mass=5.5,
        track_gap=0.0,
        hull=(0.50017, 0.24093, 0.139),
        hull_z=0.09945,
        hull_x=-0.122,
        hull_mass_centre=(-0.0487, 0.0968),
        rear_flipper_track_width=0.04981,
        rear_flipper_tip_radius=0.029,
        flipper_axle_mass=0.075,
    ),
)

load_entry_points("stairbench.robots")
