"""The stair-climbing world in DART (dartpy), Gazebo's default physics engine.

The same parts as the other engines (:mod:`stairbench.backends.geometry`): a box hull, one body per axle with
a left and a right capsule wheel, and two flipper bodies hinged on the main track's end axles.
DART's skeletons do not self-collide unless asked to, so wheels touch only the terrain.  Tracks
and flippers are DART *servo* joints: a velocity command that the constraint solver meets within
the joint's force limits, solved implicitly with the contacts.  Both commands are recomputed every
physics step: the flipper's is a gear-limited speed towards the target, the track wheel's the belt
speed less the droop of a proportional speed controller under its last torque.  The chassis hangs from a
planar root joint (x, z, pitch), because DART's contact solver would otherwise steer the symmetric
robot sideways (:class:`stairbench.backends.params.DartParams` has the measurements).  The world is rebuilt
on every reset (about 10 ms) so that a seeded episode does not depend on what ran before.
"""

from __future__ import annotations

import math

import dartpy as dart
import numpy as np

from stairbench.backends import geometry, look
from stairbench.backends.base import Backend, Contacts, Motion, MotionTrace, Pose, register_backend
from stairbench.backends.params import DART, DartParams
from stairbench.core.spec import RobotSpec, StairSpec

SERVO = dart.dynamics.ActuatorType.SERVO


def _isometry(translation=(0.0, 0.0, 0.0), rotation: np.ndarray | None = None) -> dart.math.Isometry3:
    t = dart.math.Isometry3()
    t.set_translation(np.asarray(translation, dtype=float))
    if rotation is not None:
        t.set_rotation(rotation)
    return t


def _rot_x(angle: float) -> np.ndarray:
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])


def _rot_z(angle: float) -> np.ndarray:
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])


SIDE_VIEW_ORDER = ("ground", "stair", "wheel", "flipper", "chassis")
ALONG_Y = _rot_x(math.pi / 2)  # DART capsules run along z; a quarter turn about x lays them along y


def _add_shape(body, shape, offset: dart.math.Isometry3, part: str, friction: float | None) -> None:
    """A visual shape on ``body`` coloured as ``part``; with a ``friction`` it also collides."""
    node = body.createShapeNode(shape, f"{part}/{body.getName()}/{body.getNumShapeNodes()}")
    node.setRelativeTransform(offset)
    node.createVisualAspect().setColor(look.RGBA[part][:3])
    if friction is not None:
        node.createCollisionAspect()
        node.createDynamicsAspect().setFrictionCoeff(friction)


def _set_inertia(
    body, shape, offset: np.ndarray, mass: float, rotation: np.ndarray | None = None, extra: np.ndarray | None = None
) -> None:
    """``body``'s mass and inertia: those of a solid ``shape`` turned by ``rotation`` (default none),
    centred at ``offset``, plus the moment ``extra`` (which may be negative; default none)."""
    rotation = np.eye(3) if rotation is None else rotation
    extra = np.zeros((3, 3)) if extra is None else extra
    inertia = dart.dynamics.Inertia()
    inertia.setMass(mass)
    inertia.setLocalCOM(offset)
    inertia.setMoment(rotation @ shape.computeInertia(mass) @ rotation.T + extra)
    body.setInertia(inertia)


@register_backend("dart")
class DartBackend(Backend):
    """DART implementation of :class:`stairbench.backends.base.Backend`."""

    world: dart.simulation.World  # made by build()

    def __init__(self, robot: RobotSpec, control_period: float, params: DartParams = DART):
        super().__init__(robot, control_period)
        self.params = params
        self.n_substeps = self.substeps(params.timestep)
        self._trace = MotionTrace(params.timestep)
        self._wheels = geometry.wheels(robot)
        self._flippers = geometry.flippers(robot)

    # ---- world construction ---------------------------------------------------------------
    def build(self, stair: StairSpec) -> None:
        self._stair = stair

    def _build_world(self, x: float, flipper_angles: tuple[float, float]) -> None:
        prm = self.params
        world = dart.simulation.World()
        world.setTimeStep(prm.timestep)
        world.setGravity([0.0, 0.0, -9.81])
        solver = world.getConstraintSolver()
        solver.setCollisionDetector(dart.collision.OdeCollisionDetector())
        options = dart.constraint.NsgsFrictionSolver.Options()
        options.maxSweeps, options.tolerance = prm.contact_sweeps, prm.contact_tolerance
        solver.setBoxedLcpSolver(dart.constraint.NsgsFrictionSolver(options))
        world.addSkeleton(self._terrain_skeleton(self.stair))
        self._robot = self._robot_skeleton(x, flipper_angles)
        world.addSkeleton(self._robot)
        self.world = world
        self._flipper_target = (float(flipper_angles[0]), float(flipper_angles[1]))
        self._diverged = False
        self._flipper_dofs = [j.getIndexInSkeleton(0) for j in self._flipper_joints]
        self._wheel_dofs = [j.getIndexInSkeleton(0) for j in self._wheel_joints]
        self.set_track_drive(True)

    def _terrain_skeleton(self, stair: StairSpec):
        skel = dart.dynamics.Skeleton("terrain")
        _, body = skel.createWeldJointAndBodyNodePair()
        # a slab for the ground: MuJoCo's and Bullet's planes become a box whose top is z = 0
        ground = (np.array([0.0, 0.0, -0.5]), np.array([30.0, stair.width / 2, 0.5]))
        for part, (centre, half) in [("ground", ground)] + [("stair", box) for box in stair.boxes()]:
            _add_shape(body, dart.dynamics.BoxShape(2 * half), _isometry(centre), part, stair.friction)
        return skel

    def _robot_skeleton(self, x: float, flipper_angles: tuple[float, float]):
        robot, friction = self.robot, self.stair.friction
        skel = dart.dynamics.Skeleton("robot")
        hull = geometry.chassis(robot)
        root, chassis = skel.createPlanarJointAndBodyNodePair()
        root.setZXPlane()
        box = dart.dynamics.BoxShape(2 * np.array(hull.half_extents))
        _add_shape(chassis, box, _isometry((hull.offset_x, 0, hull.offset_z)), "chassis", friction)
        # the axles' rotors (below) carry pitch inertia that the hull gives up, as if the hull's mass
        # sat nearer its centre along x, so that the rigid robot's inertia stays the spec's
        rotors = len(self._wheels) * self.params.wheel_rotor_inertia
        _set_inertia(chassis, box, np.array(hull.centre_of_mass), hull.mass, extra=-np.diag([0.0, rotors, rotors]))
        bodies = {"chassis": chassis}
        self._flipper_joints = []
        for f, phi in zip(self._flippers, flipper_angles):
            joint, body = skel.createRevoluteJointAndBodyNodePair(chassis)
            joint.setTransformFromParentBodyNode(_isometry((f.pivot_x, 0, 0), _rot_z(f.yaw)))
            joint.setAxis([0.0, -1.0, 0.0])
            joint.setPositionLowerLimit(0, robot.phi_min)
            joint.setPositionUpperLimit(0, robot.phi_max)
            joint.setLimitEnforcement(True)
            joint.setActuatorType(SERVO)
            joint.setForceLowerLimit(0, -robot.flipper_torque_max)
            joint.setForceUpperLimit(0, robot.flipper_torque_max)
            joint.setPosition(0, phi)
            plate = dart.dynamics.BoxShape([f.length, 2 * f.plate_half_width, 0.04])
            for y in (f.plate_y, -f.plate_y):
                _add_shape(body, plate, _isometry((f.length / 2, y, 0)), "flipper", None)
            _set_inertia(
                body,
                dart.dynamics.BoxShape([f.length, 2 * f.plate_y, 0.04]),
                np.array([f.length / 2, 0.0, 0.0]),
                f.mass,
            )
            bodies[f.name] = body
            self._flipper_joints.append(joint)
        self._wheel_joints = []
        for w in self._wheels:
            joint, body = skel.createRevoluteJointAndBodyNodePair(bodies[w.parent])
            joint.setTransformFromParentBodyNode(_isometry((w.x, 0, 0)))
            joint.setAxis([0.0, w.axis_y, 0.0])
            joint.setActuatorType(SERVO)
            capsule = dart.dynamics.CapsuleShape(w.radius, 2 * w.half_width)
            for y in (w.track_y, -w.track_y):
                _add_shape(body, capsule, _isometry((0, y, 0), ALONG_Y), "wheel", friction)
            rotor = self.params.wheel_rotor_inertia * np.diag([0.5, 1.0, 0.5])  # a thin disc spinning about y
            _set_inertia(
                body, dart.dynamics.CylinderShape(w.radius, 2 * w.track_y), np.zeros(3), w.mass, ALONG_Y, extra=rotor
            )
            self._wheel_joints.append(joint)
        root.setPositions([self.start_height(self.stair, x), x, 0.0])  # the ZX plane's coordinates: z, x, pitch
        return skel

    # ---- Backend API ----------------------------------------------------------------------------
    def reset(self, x: float, flipper_angles: tuple[float, float]) -> None:
        self._build_world(x, flipper_angles)
        self._trace.restart()

    def set_flippers(self, front: float, rear: float) -> None:
        self._flipper_target = (float(front), float(rear))

    def set_track_drive(self, on: bool) -> None:
        tau = self.robot.wheel_torque_max if on else 0.0
        self._wheel_speeds = np.array([self.robot.track_speed / w.radius if on else 0.0 for w in self._wheels])
        for joint, speed in zip(self._wheel_joints, self._wheel_speeds):
            joint.setForceLowerLimit(0, -tau)
            joint.setForceUpperLimit(0, tau)
            joint.setCommand(0, speed)

    def servo_steps(self, targets: tuple[float, float]) -> None:
        """Step ``n_substeps``, recomputing the servo commands before each, since a DART servo joint
        meets a commanded speed, not a position or a torque law.  A flipper is commanded
        ``flipper_gain * (target - angle)`` clipped to its gear limit.  With ``wheel_kv``, a track
        wheel is commanded the speed at which a proportional speed controller of that gain (MuJoCo's
        velocity actuator, one per wheel) is in balance with the torque its servo applied in the
        last substep: ``belt speed / r - torque / kv``."""
        prm, skel = self.params, self._robot
        commands = np.asarray(skel.getCommands(), dtype=float)
        goal = np.asarray(targets, dtype=float)
        limit = self.robot.flipper_speed_max
        chassis, trace, reading = skel.getBodyNode(0), self._trace, self.read_motion
        trace.begin()
        for _ in range(self.n_substeps):
            angles = np.asarray(skel.getPositions())[self._flipper_dofs]
            commands[self._flipper_dofs] = np.clip(prm.flipper_gain * (goal - angles), -limit, limit)
            if prm.wheel_kv is not None:
                torque = np.asarray(skel.getJointConstraintImpulses())[self._wheel_dofs] / prm.timestep
                commands[self._wheel_dofs] = self._wheel_speeds - torque / prm.wheel_kv
            skel.setCommands(commands)
            # step(False): a plain step() would clear the servo commands before they are used
            self.world.step(False)
            if reading:
                # world-frame rates; a rotation about +y lowers the nose
                trace.add(-float(chassis.getAngularVelocity()[1]), float(chassis.getLinearVelocity()[2]))

    def launch(self, height: float, pitch_rate: float) -> None:
        # the planar root's coordinates are (z, x, pitch about +y), and +y lowers the nose
        root = self._robot.getJoint(0)
        root.setPosition(0, root.getPosition(0) + height)
        root.setVelocities([0.0, 0.0, -pitch_rate])

    def motion(self) -> Motion:
        return self._trace.motion()

    def step(self) -> None:
        self.servo_steps(self._flipper_target)
        state = np.concatenate([self._robot.getPositions(), self._robot.getVelocities()])
        self._diverged = not np.isfinite(state).all()

    def _pose(self, body) -> Pose:
        if self._diverged:
            # DART swaps a non-finite transform for the identity (with a warning); the env must see
            # the divergence, not a robot teleported to the origin
            return Pose(np.full(3, np.nan), np.full((3, 3), np.nan))
        t = body.getWorldTransform()
        return Pose(np.array(t.translation()), np.array(t.rotation()))

    def chassis_pose(self) -> Pose:
        return self._pose(self._robot.getBodyNode(0))

    def centre_of_mass(self) -> np.ndarray:
        if self._diverged:
            return np.full(3, np.nan)
        return np.array(self._robot.getCOM())

    def flipper_poses(self) -> tuple[Pose, Pose]:
        front, rear = (self._pose(j.getChildBodyNode()) for j in self._flipper_joints)
        return front, rear

    def flipper_angles(self) -> tuple[float, float]:
        return float(self._flipper_joints[0].getPosition(0)), float(self._flipper_joints[1].getPosition(0))

    def contacts(self) -> Contacts:
        # every contact is robot-terrain: the robot does not self-collide and the terrain is one body
        points, forces = [], []
        for c in self.world.getLastCollisionResult().getContacts():
            points.append(np.array(c.point))
            forces.append(abs(float(np.dot(c.force, c.normal))))
        return Contacts(np.array(points).reshape(-1, 3), np.array(forces))

    def render(self, width: int = 640, height: int = 480) -> np.ndarray:
        """An RGB side view drawn with matplotlib (DART's OSG viewer needs a display): every shape
        projected onto the x-z plane as the shared camera sees it, without its perspective."""
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from matplotlib.figure import Figure

        fig = Figure(figsize=(width / 100, height / 100), dpi=100)
        canvas = FigureCanvasAgg(fig)
        ax = fig.add_axes((0, 0, 1, 1))
        ax.set_facecolor("white")
        for skel in (self.world.getSkeleton(i) for i in range(self.world.getNumSkeletons())):
            for body in skel.getBodyNodes():
                for node in body.getShapeNodes():
                    ax.add_patch(self._side_patch(node))
        centre = self.chassis_pose().pos
        half_h = look.CAMERA_DISTANCE * math.tan(math.radians(look.CAMERA_FOV / 2))
        half_w = half_h * width / height
        ax.set_xlim(centre[0] - half_w, centre[0] + half_w)
        ax.set_ylim(centre[2] - half_h, centre[2] + half_h)
        ax.set_aspect("equal")
        ax.set_axis_off()
        canvas.draw()
        return np.asarray(canvas.buffer_rgba())[:, :, :3].copy()

    @staticmethod
    def _side_patch(node):
        """A shape node's outline in the x-z plane: capsules lie along y, so they show as circles.
        The hull and the flippers are drawn over the wheels that would hide them from the side."""
        from matplotlib.patches import Circle, Polygon

        colour = node.getVisualAspect().getColor()[:3]
        zorder = SIDE_VIEW_ORDER.index(node.getName().split("/")[0])
        t = node.getWorldTransform()
        shape = node.getShape()
        if isinstance(shape, dart.dynamics.CapsuleShape):
            centre = np.asarray(t.translation())
            return Circle((centre[0], centre[2]), shape.getRadius(), color=colour, zorder=zorder)
        half = np.asarray(shape.getSize()) / 2
        corners = np.array([[sx, sz] for sx, sz in ((-1, -1), (1, -1), (1, 1), (-1, 1))]) * half[[0, 2]]
        rot, pos = np.asarray(t.rotation()), np.asarray(t.translation())
        world = pos[[0, 2]] + corners @ rot[np.ix_([0, 2], [0, 2])].T
        return Polygon(world, closed=True, color=colour, zorder=zorder)
