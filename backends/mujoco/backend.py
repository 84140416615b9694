"""The stair-climbing world in MuJoCo, generated as MJCF from RobotSpec and StairSpec.

Tracks are rows of overlapping capsule wheels (one body per axle carrying the left and the right
wheel, see :mod:`stairbench.backends.geometry`), each axle driven by a force-capped velocity servo aiming for
the same belt speed.  Wheels touch only the terrain (contype/conaffinity), never each other.
Capsules rather than cylinders because MuJoCo has an exact capsule-box routine; cylinder-box goes
through the general convex solver, which is slower and noisier.
"""

from __future__ import annotations

import os
from functools import lru_cache

os.environ.setdefault("MUJOCO_GL", "egl")  # headless CPU rendering (Mesa); must precede the import

import mujoco
import numpy as np

from stairbench.backends import geometry, look
from stairbench.backends.base import Backend, Contacts, Motion, MotionTrace, Pose, register_backend
from stairbench.backends.params import MUJOCO, MujocoParams
from stairbench.core.spec import RobotSpec, StairSpec

TERRAIN = 'contype="1" conaffinity="2"'
ROBOT = 'contype="2" conaffinity="1"'
NO_COLLISION = 'contype="0" conaffinity="0"'


def _wheel_body(w: geometry.Wheel, p: MujocoParams) -> str:
    geoms = "".join(
        f'<geom name="{w.name}_{side}" type="capsule" size="{w.radius}" {ROBOT} mass="{w.mass / 2}" '
        f'fromto="0 {y - w.half_width} 0 0 {y + w.half_width} 0" rgba="{look.rgba("wheel")}"/>'
        for side, y in (("l", w.track_y), ("r", -w.track_y))
    )
    return (
        f'<body name="{w.name}" pos="{w.x} 0 0">'
        f'<joint name="{w.name}" type="hinge" axis="0 {w.axis_y} 0" armature="{p.wheel_armature}"/>'
        f"{geoms}</body>"
    )


def _flipper_body(f: geometry.Flipper, robot: RobotSpec, wheels: list[geometry.Wheel], p: MujocoParams) -> str:
    plates = "".join(
        f'<geom type="box" {NO_COLLISION} size="{f.length / 2} {f.plate_half_width} 0.02" '
        f'pos="{f.length / 2} {y} 0" mass="{f.mass / 2}" rgba="{look.rgba("flipper")}"/>'
        for y in (f.plate_y, -f.plate_y)
    )
    own = "".join(_wheel_body(w, p) for w in wheels if w.parent == f.name)
    return (
        f'<body name="{f.name}" pos="{f.pivot_x} 0 0" euler="0 0 {f.yaw}">'
        f'<joint name="{f.name}" type="hinge" axis="0 -1 0" range="{robot.phi_min} {robot.phi_max}" '
        f'damping="{p.flipper_damping}" armature="{p.flipper_armature}"/>{plates}{own}</body>'
    )


@lru_cache(maxsize=8)  # the robot's part of the world is the same for every staircase
def robot_mjcf(robot: RobotSpec, p: MujocoParams = MUJOCO) -> str:
    """The robot's <body> tree; the chassis frame's origin O is the midpoint of the main axle line."""
    hull = geometry.chassis(robot)
    wheels = geometry.wheels(robot)
    hx, hy, hz = hull.half_extents
    return (
        f'<body name="chassis" pos="0 0 {robot.wheel_radius}"><freejoint name="root"/>'
        + _hull_inertial(hull)
        + f'<geom name="chassis" type="box" {ROBOT} size="{hx} {hy} {hz}" pos="{_x(hull.offset_x)} 0 {hull.offset_z}" '
        f'mass="{hull.mass}" rgba="{look.rgba("chassis")}"/>'
        + "".join(_wheel_body(w, p) for w in wheels if w.parent == "chassis")
        + "".join(_flipper_body(f, robot, wheels, p) for f in geometry.flippers(robot))
        + "</body>"
    )


def _x(value: float) -> str:
    """A coordinate as MJCF text; the default robot's zero stays "0", its model text as it was."""
    return "0" if value == 0 else repr(value)


def _hull_inertial(hull: geometry.Chassis) -> str:
    """The hull's mass at its own centre, where that is not the box's (MuJoCo then ignores the
    geom's mass): the solid box's moments, about that centre."""
    if hull.mass_centre is None:
        return ""
    x, _, z = hull.centre_of_mass
    a, b, c = (2 * h for h in hull.half_extents)
    m = hull.mass
    moments = (m * (b * b + c * c) / 12, m * (a * a + c * c) / 12, m * (a * a + b * b) / 12)
    return f'<inertial pos="{x} 0 {z}" mass="{m}" diaginertia="{moments[0]} {moments[1]} {moments[2]}"/>'


@lru_cache(maxsize=8)
def _actuators(robot: RobotSpec, p: MujocoParams) -> str:
    tau, flip = robot.wheel_torque_max, robot.flipper_torque_max
    out = "".join(
        f'<velocity name="{w.name}" joint="{w.name}" kv="{p.wheel_kv}" forcerange="{-tau} {tau}"/>'
        for w in geometry.wheels(robot)
    )
    return out + "".join(
        f'<position name="{f.name}" joint="{f.name}" kp="{p.flipper_kp}" forcerange="{-flip} {flip}" '
        f'ctrlrange="{robot.psi_min} {robot.psi_max}"/>'
        for f in geometry.flippers(robot)
    )


def world_mjcf(robot: RobotSpec, stair: StairSpec, p: MujocoParams = MUJOCO) -> str:
    boxes = "".join(
        f'<geom name="step{k}" type="box" {TERRAIN} pos="{c[0]} {c[1]} {c[2]}" '
        f'size="{h[0]} {h[1]} {h[2]}" rgba="{look.rgba("stair")}"/>'
        for k, (c, h) in enumerate(stair.boxes(), start=1)
    )
    return f"""<mujoco model="stairbench">
  <compiler angle="radian" autolimits="true"/>
  <!-- no autoreset: MuJoCo would silently reset a diverged state; the env must see the NaN -->
  <option timestep="{p.timestep}" integrator="implicitfast" iterations="{p.iterations}">
    <flag autoreset="disable"/>
  </option>
  <visual>
    <global offwidth="640" offheight="480" fovy="{look.CAMERA_FOV}"/>
    <headlight ambient=".5 .5 .5" diffuse=".6 .6 .6"/>
  </visual>
  <!-- MuJoCo combines friction by taking the larger coefficient, so every geom gets the pair's mu -->
  <default><geom friction="{stair.friction} 0.005 0.0001"/></default>
  <worldbody>
    <light pos="0 -2 4" dir="0 0.5 -1" castshadow="false"/>
    <geom name="ground" type="plane" size="30 {stair.width} 0.1" {TERRAIN} rgba="{look.rgba("ground")}"/>
    {boxes}
    {robot_mjcf(robot, p)}
  </worldbody>
  <actuator>{_actuators(robot, p)}</actuator>
</mujoco>"""


def ramped_steps(
    model: mujoco.MjModel,
    data: mujoco.MjData,
    flipper_act: tuple[int, int],
    target: tuple[float, float],
    n_substeps: int,
    chunk: int,
    max_move_per_substep: float,
    trace: MotionTrace | None,
) -> None:
    """Step ``n_substeps``, moving the flipper setpoints towards ``target`` by at most
    ``max_move_per_substep`` per substep: MuJoCo's position actuator has no speed limit of its own.
    The chassis's velocities go to ``trace`` (if any) after each chunk; reading them changes no state."""
    ctrl, (front, rear) = data.ctrl, flipper_act
    max_move = max_move_per_substep * chunk
    if trace is not None:
        trace.begin()
    for done in range(0, n_substeps, chunk):
        # plain floats: this runs 15 times per control step, numpy's per-call cost would show
        ctrl[front] += max(-max_move, min(max_move, target[0] - ctrl[front]))
        ctrl[rear] += max(-max_move, min(max_move, target[1] - ctrl[rear]))
        mujoco.mj_step(model, data, nstep=min(chunk, n_substeps - done))
        if trace is not None:
            trace.add(*_pitch_rate_and_vertical_speed(data.qpos, data.qvel))


def _pitch_rate_and_vertical_speed(qpos: np.ndarray, qvel: np.ndarray) -> tuple[float, float]:
    """The root free joint's d(pitch)/dt and v_z.  Its angular velocity is in the chassis frame;
    row y of the rotation (from the quaternion) turns it to the world's y, and a rotation about
    +y lowers the nose, so the pitch rate is its negative."""
    w, x, y, z = (float(v) for v in qpos[3:7])
    wx, wy, wz = (float(v) for v in qvel[3:6])
    world_y = 2 * (x * y + w * z) * wx + (1 - 2 * (x * x + z * z)) * wy + 2 * (y * z - w * x) * wz
    return -world_y, float(qvel[2])


@register_backend("mujoco")
class MujocoBackend(Backend):
    """MuJoCo implementation of :class:`stairbench.backends.base.Backend`."""

    model: mujoco.MjModel  # both made by build()
    data: mujoco.MjData

    def __init__(self, robot: RobotSpec, control_period: float, params: MujocoParams = MUJOCO):
        super().__init__(robot, control_period)
        self.params = params
        self.n_substeps = self.substeps(params.timestep)
        self._trace = MotionTrace(params.timestep * params.ramp_substeps)
        self._renderer: mujoco.Renderer | None = None
        self._wheels = geometry.wheels(robot)

    def build(self, stair: StairSpec) -> None:
        if stair == self._stair:
            return
        self.close()
        self.model = m = mujoco.MjModel.from_xml_string(world_mjcf(self.robot, stair, self.params))
        self.data = mujoco.MjData(m)
        self._stair = stair
        self._chassis = m.body("chassis").id
        self._flippers = tuple(m.body(f.name).id for f in geometry.flippers(self.robot))
        self._flipper_qpos = tuple(m.jnt_qposadr[m.joint(f.name).id] for f in geometry.flippers(self.robot))
        self._flipper_act = tuple(m.actuator(f.name).id for f in geometry.flippers(self.robot))
        self._wheel_act = np.array([m.actuator(w.name).id for w in self._wheels])
        self._wheel_speed = np.array([self.robot.track_speed / w.radius for w in self._wheels])
        self._kv = m.actuator_gainprm[self._wheel_act, 0].copy()
        self._terrain = {m.geom(n).id for n in ["ground"] + [f"step{k}" for k in range(1, stair.n_steps + 1)]}
        # views into MjData, made once: each ``data.xpos`` access builds a new array object, and the
        # env reads three poses every control step
        self._xpos, self._xmat, self._qpos = self.data.xpos, self.data.xmat.reshape(-1, 3, 3), self.data.qpos
        self._subtree_com = self.data.subtree_com

    def reset(self, x: float, flipper_angles: tuple[float, float]) -> None:
        m, d = self.model, self.data
        mujoco.mj_resetData(m, d)
        d.qpos[0:3] = (x, 0.0, self.start_height(self.stair, x))
        d.qpos[3:7] = (1.0, 0.0, 0.0, 0.0)
        for adr, phi, act in zip(self._flipper_qpos, flipper_angles, self._flipper_act):
            d.qpos[adr] = phi
            d.ctrl[act] = phi
        self._flipper_target = (float(flipper_angles[0]), float(flipper_angles[1]))
        self.set_track_drive(True)
        mujoco.mj_forward(m, d)
        self._trace.restart()

    def set_flippers(self, front: float, rear: float) -> None:
        self._flipper_target = (float(front), float(rear))

    def set_track_drive(self, on: bool) -> None:
        kv = self._kv if on else np.zeros_like(self._kv)
        self.model.actuator_gainprm[self._wheel_act, 0] = kv
        self.model.actuator_biasprm[self._wheel_act, 2] = -kv
        self.data.ctrl[self._wheel_act] = self._wheel_speed if on else 0.0

    def step(self) -> None:
        ramped_steps(
            self.model,
            self.data,
            self._flipper_act,
            self._flipper_target,
            self.n_substeps,
            self.params.ramp_substeps,
            self.robot.flipper_speed_max * self.params.timestep,
            self._trace if self.read_motion else None,
        )

    def launch(self, height: float, pitch_rate: float) -> None:
        # the root's angular velocity is in the chassis frame, level after a reset; +y lowers the nose
        self.data.qpos[2] += height
        self.data.qvel[3:6] = (0.0, -pitch_rate, 0.0)
        mujoco.mj_forward(self.model, self.data)

    def motion(self) -> Motion:
        return self._trace.motion()

    def _pose(self, body: int) -> Pose:
        return Pose(self._xpos[body].copy(), self._xmat[body].copy())

    def chassis_pose(self) -> Pose:
        return self._pose(self._chassis)

    def centre_of_mass(self) -> np.ndarray:
        # the chassis is the root of the robot's body tree, so its subtree is the whole robot
        return self._subtree_com[self._chassis].copy()

    def flipper_poses(self) -> tuple[Pose, Pose]:
        return self._pose(self._flippers[0]), self._pose(self._flippers[1])

    def flipper_angles(self) -> tuple[float, float]:
        return float(self._qpos[self._flipper_qpos[0]]), float(self._qpos[self._flipper_qpos[1]])

    def contacts(self) -> Contacts:
        m, d = self.model, self.data
        points, forces = [], []
        wrench = np.zeros(6)
        for i in range(d.ncon):
            c = d.contact[i]
            if (c.geom1 in self._terrain) == (c.geom2 in self._terrain):
                continue
            mujoco.mj_contactForce(m, d, i, wrench)
            points.append(c.pos.copy())
            forces.append(wrench[0])
        return Contacts(np.array(points).reshape(-1, 3), np.array(forces))

    def render(self, width: int = 640, height: int = 480) -> np.ndarray:
        """An RGB frame from a camera beside the staircase, following the robot."""
        if self._renderer is None:
            self._renderer = mujoco.Renderer(self.model, height, width)
        cam = mujoco.MjvCamera()
        cam.lookat[:] = self.data.xpos[self._chassis]
        # MuJoCo's azimuth 90 puts the camera on the -y side looking along +y
        cam.distance, cam.azimuth, cam.elevation = look.CAMERA_DISTANCE, 90.0, -look.CAMERA_ELEVATION
        self._renderer.update_scene(self.data, cam)
        return self._renderer.render()

    def close(self) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
