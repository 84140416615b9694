"""The stair-climbing world in PyBullet, built with ``createMultiBody`` from the shared geometry.

The same parts as the MuJoCo model (:mod:`stairbench.backends.geometry`): a box hull, one link per axle with
a left and a right capsule wheel, and two flipper links hinged on the main track's end axles.
Links of one multibody do not collide with each other, so wheels touch only the terrain.  The world
is rebuilt on every reset (``resetSimulation``) because Bullet's saveState/restoreState is not
reliably deterministic.
"""

from __future__ import annotations

import math

import numpy as np

from stairbench.backends import geometry, look
from stairbench.backends.base import Backend, Contacts, Motion, MotionTrace, Pose, register_backend
from stairbench.backends.params import PybulletParams, pybullet_params
from stairbench.backends.pybullet.quiet import pybullet as p
from stairbench.core.spec import RobotSpec, StairSpec

# Bullet capsules run along z; a quarter turn about x lays them along the axle (y).
ALONG_Y = p.getQuaternionFromEuler((math.pi / 2, 0.0, 0.0))


@register_backend("pybullet")
class PybulletBackend(Backend):
    """PyBullet implementation of :class:`stairbench.backends.base.Backend`."""

    def __init__(self, robot: RobotSpec, control_period: float, params: PybulletParams | None = None):
        super().__init__(robot, control_period)
        self.params = params or pybullet_params(robot)
        self.n_substeps = self.substeps(self.params.timestep)
        self._trace = MotionTrace(self.params.timestep)
        self.client = p.connect(p.DIRECT)
        self._wheels = geometry.wheels(robot)
        self._flippers = geometry.flippers(robot)
        self._drive_on = True

    # ---- world construction ---------------------------------------------------------------
    def build(self, stair: StairSpec) -> None:
        self._stair = stair

    def _build_world(self, x: float, flipper_angles: tuple[float, float]) -> None:
        c, prm, stair = self.client, self.params, self.stair
        p.resetSimulation(physicsClientId=c)
        p.setGravity(0, 0, -9.81, physicsClientId=c)
        p.setPhysicsEngineParameter(
            fixedTimeStep=prm.timestep,
            numSolverIterations=prm.iterations,
            deterministicOverlappingPairs=1,
            physicsClientId=c,
        )
        ground = p.createCollisionShape(p.GEOM_PLANE, physicsClientId=c)
        self._terrain = [p.createMultiBody(0, ground, physicsClientId=c)]
        for centre, half in stair.boxes():
            shape = p.createCollisionShape(p.GEOM_BOX, halfExtents=half.tolist(), physicsClientId=c)
            self._terrain.append(p.createMultiBody(0, shape, basePosition=centre.tolist(), physicsClientId=c))
        for body in self._terrain:
            p.changeDynamics(body, -1, lateralFriction=stair.friction, physicsClientId=c)
        self._robot = self._create_robot(x)
        self._paint()
        for j, phi in zip(self._flipper_joint, flipper_angles):
            p.resetJointState(self._robot, j, phi, physicsClientId=c)
        self.set_flippers(*flipper_angles)
        self.set_track_drive(True)

    def _wheel_shape(self, w: geometry.Wheel) -> int:
        return p.createCollisionShapeArray(
            [p.GEOM_CAPSULE, p.GEOM_CAPSULE],
            radii=[w.radius] * 2,
            lengths=[2 * w.half_width] * 2,
            collisionFramePositions=[[0, w.track_y, 0], [0, -w.track_y, 0]],
            collisionFrameOrientations=[ALONG_Y, ALONG_Y],
            physicsClientId=self.client,
        )

    def _create_robot(self, x: float) -> int:
        c, robot = self.client, self.robot
        hull = geometry.chassis(robot)
        base = p.createCollisionShape(
            p.GEOM_BOX,
            halfExtents=hull.half_extents,
            collisionFramePosition=[hull.offset_x, 0, hull.offset_z],
            physicsClientId=c,
        )
        # Bullet stores links depth-first whatever order they are given in, so list them that way:
        # the chassis' own axles, then each flipper followed by its axles.
        link_index = {"chassis": 0}
        links: list[tuple] = []  # (mass, shape, pos, orn, parent, axis, centre of mass in the link frame)

        def add_wheels(parent: str) -> None:
            for w in self._wheels:
                if w.parent == parent:
                    links.append(
                        (
                            w.mass,
                            self._wheel_shape(w),
                            [w.x, 0, 0],
                            [0, 0, 0, 1],
                            link_index[parent],
                            [0, w.axis_y, 0],
                            [0, 0, 0],
                        )
                    )
                    link_index[w.name] = len(links)

        add_wheels("chassis")
        for f in self._flippers:
            plate = p.createCollisionShape(
                p.GEOM_BOX,
                halfExtents=[f.length / 2, f.plate_y, 0.02],
                collisionFramePosition=[f.length / 2, 0, 0],
                physicsClientId=c,
            )
            links.append(
                (
                    f.mass,
                    plate,
                    [f.pivot_x, 0, 0],
                    p.getQuaternionFromEuler((0, 0, f.yaw)),
                    0,
                    [0, -1, 0],
                    [f.length / 2, 0, 0],
                )
            )
            link_index[f.name] = len(links)
            add_wheels(f.name)
        mass, shapes, pos, orn, parents, axes, centres = (list(col) for col in zip(*links))
        n = len(links)
        # Bullet puts a link's mass at its inertial frame, which defaults to the link frame: the
        # hull's mass belongs at its box centre and a flipper's at its mid-length, as in the other
        # engines (geometry.centre_of_mass)
        self._hull_centre = np.array(hull.centre_of_mass)
        body = p.createMultiBody(
            baseMass=hull.mass,
            baseCollisionShapeIndex=base,
            basePosition=[x, 0, self.start_height(self.stair, x)],
            baseInertialFramePosition=self._hull_centre.tolist(),
            linkMasses=mass,
            linkCollisionShapeIndices=shapes,
            linkVisualShapeIndices=[-1] * n,
            linkPositions=pos,
            linkOrientations=orn,
            linkInertialFramePositions=centres,
            linkInertialFrameOrientations=[[0, 0, 0, 1]] * n,
            linkParentIndices=parents,
            linkJointTypes=[p.JOINT_REVOLUTE] * n,
            linkJointAxis=axes,
            physicsClientId=c,
        )
        self._flipper_joint = [link_index[f.name] - 1 for f in self._flippers]
        self._links = list(range(n))
        self._masses = np.array([hull.mass, *mass])
        self._wheel_joint = [link_index[w.name] - 1 for w in self._wheels]
        for j in self._flipper_joint:
            p.setCollisionFilterGroupMask(body, j, 0, 0, physicsClientId=c)
            p.changeDynamics(body, j, jointLowerLimit=robot.phi_min, jointUpperLimit=robot.phi_max, physicsClientId=c)
        for link in [-1, *self._wheel_joint]:
            p.changeDynamics(body, link, lateralFriction=self.params.robot_friction, physicsClientId=c)
        return body

    def _paint(self) -> None:
        """The shared colours (:mod:`stairbench.backends.look`); Bullet draws the collision shapes themselves."""
        c = self.client
        parts = [(self._terrain[0], -1, "ground")] + [(b, -1, "stair") for b in self._terrain[1:]]
        parts += [(self._robot, -1, "chassis")] + [(self._robot, j, "flipper") for j in self._flipper_joint]
        parts += [(self._robot, j, "wheel") for j in self._wheel_joint]
        for body, link, part in parts:
            p.changeVisualShape(body, link, rgbaColor=look.RGBA[part], textureUniqueId=-1, physicsClientId=c)

    # ---- Backend API ----------------------------------------------------------------------------
    def reset(self, x: float, flipper_angles: tuple[float, float]) -> None:
        self._build_world(x, flipper_angles)
        self._trace.restart()

    def set_flippers(self, front: float, rear: float) -> None:
        prm = self.params
        for j, target in zip(self._flipper_joint, (front, rear)):
            p.setJointMotorControl2(
                self._robot,
                j,
                p.POSITION_CONTROL,
                targetPosition=target,
                force=self.robot.flipper_torque_max,
                positionGain=prm.flipper_position_gain,
                velocityGain=prm.flipper_velocity_gain,
                maxVelocity=self.robot.flipper_speed_max,
                physicsClientId=self.client,
            )

    def set_track_drive(self, on: bool) -> None:
        speeds = [self.robot.track_speed / w.radius for w in self._wheels]
        force = self.robot.wheel_torque_max if on else 0.0
        p.setJointMotorControlArray(
            self._robot,
            self._wheel_joint,
            p.VELOCITY_CONTROL,
            targetVelocities=speeds,
            forces=[force] * len(speeds),
            physicsClientId=self.client,
        )

    def step(self) -> None:
        trace, c, reading = self._trace, self.client, self.read_motion
        trace.begin()
        for _ in range(self.n_substeps):
            p.stepSimulation(physicsClientId=c)
            if reading:
                linear, angular = p.getBaseVelocity(self._robot, physicsClientId=c)
                # world-frame rates; a rotation about +y lowers the nose
                trace.add(-angular[1], linear[2])

    def launch(self, height: float, pitch_rate: float) -> None:
        c = self.client
        centre, orn = p.getBasePositionAndOrientation(self._robot, physicsClientId=c)
        p.resetBasePositionAndOrientation(
            self._robot, [centre[0], centre[1], centre[2] + height], orn, physicsClientId=c
        )
        p.resetBaseVelocity(self._robot, [0.0, 0.0, 0.0], [0.0, -pitch_rate, 0.0], physicsClientId=c)

    def motion(self) -> Motion:
        return self._trace.motion()

    def _link_pose(self, link: int) -> Pose:
        state = p.getLinkState(self._robot, link, computeForwardKinematics=1, physicsClientId=self.client)
        return Pose(np.array(state[4]), np.array(p.getMatrixFromQuaternion(state[5])).reshape(3, 3))

    def chassis_pose(self) -> Pose:
        # Bullet reports the base at its centre of mass; the chassis frame is the hull's centre less its offset
        centre, orn = p.getBasePositionAndOrientation(self._robot, physicsClientId=self.client)
        rot = np.array(p.getMatrixFromQuaternion(orn)).reshape(3, 3)
        return Pose(np.array(centre) - rot @ self._hull_centre, rot)

    def centre_of_mass(self) -> np.ndarray:
        """The mass-weighted mean of the base's and every link's centre of mass, as Bullet places them."""
        centre, _ = p.getBasePositionAndOrientation(self._robot, physicsClientId=self.client)
        states = p.getLinkStates(self._robot, self._links, computeForwardKinematics=1, physicsClientId=self.client)
        centres = np.array([centre, *(s[0] for s in states)])
        return self._masses @ centres / self._masses.sum()

    def flipper_poses(self) -> tuple[Pose, Pose]:
        return self._link_pose(self._flipper_joint[0]), self._link_pose(self._flipper_joint[1])

    def flipper_angles(self) -> tuple[float, float]:
        states = p.getJointStates(self._robot, self._flipper_joint, physicsClientId=self.client)
        return float(states[0][0]), float(states[1][0])

    def contacts(self) -> Contacts:
        points, forces = [], []
        for cp in p.getContactPoints(bodyA=self._robot, physicsClientId=self.client):
            if cp[2] in self._terrain:
                points.append(cp[6])
                forces.append(cp[9])
        return Contacts(np.array(points).reshape(-1, 3), np.array(forces))

    def render(self, width: int = 640, height: int = 480) -> np.ndarray:
        """An RGB frame from the shared camera (:mod:`stairbench.backends.look`), CPU tiny renderer; Bullet's
        yaw 0 puts the camera on the -y side looking along +y."""
        target = self.chassis_pose().pos.tolist()
        view = p.computeViewMatrixFromYawPitchRoll(
            target, look.CAMERA_DISTANCE, 0.0, -look.CAMERA_ELEVATION, 0.0, 2, physicsClientId=self.client
        )
        proj = p.computeProjectionMatrixFOV(look.CAMERA_FOV, width / height, 0.05, 20.0, physicsClientId=self.client)
        img = p.getCameraImage(width, height, view, proj, renderer=p.ER_TINY_RENDERER, physicsClientId=self.client)
        return np.reshape(img[2], (height, width, 4))[:, :, :3].astype(np.uint8)

    def close(self) -> None:
        if self.client is not None and p.isConnected(self.client):
            p.disconnect(self.client)
        self.client = None
