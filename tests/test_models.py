"""The compiled engine models match RobotSpec: read back from each engine, not from our XML, for
each built-in robot (our default, the Jaguar and Absolem)."""

import dataclasses
import math

import mujoco
import numpy as np
import pytest
from helpers import run_episode, scripted

from stairbench.backends import geometry, make_backend
from stairbench.backends.params import PYBULLET_ITERATIONS
from stairbench.backends.pybullet.quiet import pybullet as p
from stairbench.benchmark.env import TraversalEnv
from stairbench.core.robots import get_robot
from stairbench.core.spec import DEFAULT_ROBOT, table_one

ROBOTS = ["default", "jaguar", "absolem"]


@pytest.fixture(scope="module", params=ROBOTS)
def robot(request):
    return get_robot(request.param)


def built(name: str, robot=DEFAULT_ROBOT):
    """Backend ``name`` with ``robot`` at rest before its big staircase, flippers flat."""
    b = make_backend(name, robot, 0.2)
    b.build(table_one(robot)["big"])
    b.reset(-1.0, (0.0, 0.0))
    return b


@pytest.fixture(scope="module")
def mj(robot):
    return built("mujoco", robot)


@pytest.fixture(scope="module")
def pb(robot):
    b = built("pybullet", robot)
    yield b
    b.close()


def test_mujoco_flipper_joint_ranges_are_radians(mj, robot):
    for f in ("front_flipper", "rear_flipper"):
        assert mj.model.jnt_range[mj.model.joint(f).id] == pytest.approx([robot.phi_min, robot.phi_max])
        assert mj.model.actuator_ctrlrange[mj.model.actuator(f).id] == pytest.approx([robot.psi_min, robot.psi_max])


def test_mujoco_wheels_have_spec_radii_and_roll_forward_about_world_y(mj, robot):
    m, d = mj.model, mj.data
    for w in geometry.wheels(robot):
        for side in ("l", "r"):
            g = m.geom(f"{w.name}_{side}")
            assert g.type[0] == mujoco.mjtGeom.mjGEOM_CAPSULE
            assert g.size[0] == pytest.approx(w.radius)
            # the capsule lies across the track: its axis (local z) is the world's y
            assert abs(d.geom_xmat[g.id].reshape(3, 3)[:, 2] @ [0, 1, 0]) == pytest.approx(1.0)
        jid = m.joint(w.name).id
        world_axis = d.xmat[m.jnt_bodyid[jid]].reshape(3, 3) @ m.jnt_axis[jid]
        assert world_axis == pytest.approx([0, 1, 0], abs=1e-9)


def test_mujoco_positive_flipper_angle_raises_both_tips(mj):
    m, d = mj.model, mj.data
    for f in ("front_flipper", "rear_flipper"):
        jid = m.joint(f).id
        world_axis = d.xmat[m.jnt_bodyid[jid]].reshape(3, 3) @ m.jnt_axis[jid]
        tip_dir = d.xmat[m.body(f).id].reshape(3, 3)[:, 0]
        assert np.cross(world_axis, tip_dir)[2] > 0.99


def test_mujoco_masses_match_the_spec(mj, robot):
    m = mj.model
    assert m.body_subtreemass[m.body("chassis").id] == pytest.approx(robot.total_mass)
    assert m.body_mass[m.body("front_flipper").id] == pytest.approx(robot.flipper_mass)
    for w in geometry.wheels(robot):
        assert m.body_mass[m.body(w.name).id] == pytest.approx(w.mass)
        assert w.mass == pytest.approx(robot.axle_mass if w.parent == "chassis" else robot.flipper_wheel_mass)


def test_pybullet_joints_match_the_spec(pb, robot):
    for j in pb._flipper_joint:
        assert p.getJointInfo(pb._robot, j, physicsClientId=pb.client)[13] == pytest.approx((0, -1, 0))
    for j, w in zip(pb._wheel_joint, geometry.wheels(robot)):
        info = p.getJointInfo(pb._robot, j, physicsClientId=pb.client)
        parent_name = (
            "chassis" if info[16] == -1 else ("front_flipper" if info[16] == pb._flipper_joint[0] else "rear_flipper")
        )
        assert parent_name == w.parent
        assert info[13] == pytest.approx((0, w.axis_y, 0))


@pytest.mark.parametrize("target", [3.0, -3.0])
def test_pybullet_flipper_joint_limits_hold_against_the_servo(target, robot):
    """Bullet's getJointInfo does not report limits set with changeDynamics, so push against them.
    Its limits are soft: under the servo's whole torque they give by up to 0.022 rad (the Jaguar's
    short flippers, lifting the robot off the ground), so the tolerance is 0.03 rad."""
    limit = robot.phi_max if target > 0 else robot.phi_min
    b = built("pybullet", robot)
    for j in b._flipper_joint:
        p.setJointMotorControl2(
            b._robot,
            j,
            p.POSITION_CONTROL,
            targetPosition=target,
            force=robot.flipper_torque_max,
            maxVelocity=robot.flipper_speed_max,
            physicsClientId=b.client,
        )
    for _ in range(math.ceil(abs(limit) / robot.flipper_speed_max / 0.2) + 5):  # the gear limit sets the time
        b.step()
    assert b.flipper_angles() == pytest.approx((limit, limit), abs=0.03)
    b.close()


def test_pybullet_wheel_radii_and_masses_match_the_spec(pb, robot):
    total = p.getDynamicsInfo(pb._robot, -1, physicsClientId=pb.client)[0]
    for j, w in zip(pb._wheel_joint, geometry.wheels(robot)):
        shapes = p.getCollisionShapeData(pb._robot, j, physicsClientId=pb.client)
        assert len(shapes) == 2
        for shape in shapes:
            assert shape[2] == p.GEOM_CAPSULE
            assert shape[3][1] == pytest.approx(w.radius)
        assert p.getDynamicsInfo(pb._robot, j, physicsClientId=pb.client)[0] == pytest.approx(w.mass)
    for j in range(p.getNumJoints(pb._robot, physicsClientId=pb.client)):
        total += p.getDynamicsInfo(pb._robot, j, physicsClientId=pb.client)[0]
    assert total == pytest.approx(robot.total_mass)


def test_pybullet_positive_flipper_angle_raises_both_tips(pb, robot):
    pb.reset(-1.0, (0.5, 0.5))
    front, rear = pb.flipper_poses()
    g = pb.chassis_pose().pos
    for pose in (front, rear):
        tip = pose.pos + pose.rot[:, 0] * robot.flipper_length
        assert tip[2] > g[2] + 0.1


@pytest.fixture(scope="module")
def dt(robot):
    return built("dart", robot)


def stalled_wheel_steps(env) -> tuple[int, bool]:
    """The robot's scripted climb: its wheel-steps (each wheel at each control step) at which a
    loaded wheel stood still while its motor, commanding the belt speed, pushed at less than half
    its torque cap; and whether it climbed."""
    b, robot = env.backend, env.robot
    stalled = 0

    def policy(obs):
        nonlocal stalled
        contacts = [c for body in b._terrain for c in p.getContactPoints(b._robot, body, physicsClientId=b.client)]
        loaded = {c[3] for c in contacts if c[9] > 1.0}  # link index, normal force
        for j, w in zip(b._wheel_joint, b._wheels):
            _, speed, _, torque = p.getJointState(b._robot, j, physicsClientId=b.client)
            turning = abs(speed) > 0.1 * robot.track_speed / w.radius
            stalled += j in loaded and not turning and abs(torque) < 0.5 * robot.wheel_torque_max
        return rule(obs)

    rule = scripted(env)
    _, _, infos = run_episode(env, policy)
    return stalled, infos[-1]["success"]


def test_pybullets_solver_turns_every_loaded_wheel_its_motor_can_turn(robot):
    """A loaded wheel that stands still while its motor pushes at under half its cap is a solver
    that has not converged, not physics: with each robot's iterations no wheel does so in its
    scripted climb of the small staircase, and the robot climbs."""
    env = TraversalEnv(backend="pybullet", robot=robot, stair=table_one(robot)["small"])
    assert stalled_wheel_steps(env) == (0, True)
    env.close()


def test_at_the_default_robots_iterations_absolems_tip_wheels_stall_at_the_first_riser(monkeypatch):
    """Why Absolem has iterations of its own: at 50 its tip wheels stall and it never climbs."""
    monkeypatch.delitem(PYBULLET_ITERATIONS, get_robot("absolem"))
    env = TraversalEnv(backend="pybullet", robot="absolem", stair=table_one(get_robot("absolem"))["small"])
    assert env.backend.params.iterations == 50
    stalled, climbed = stalled_wheel_steps(env)
    env.close()
    assert stalled > 20 and not climbed


def test_dart_flipper_joints_match_the_spec(dt, robot):
    for joint in dt._flipper_joints:
        assert joint.getPositionLowerLimit(0) == pytest.approx(robot.phi_min)
        assert joint.getPositionUpperLimit(0) == pytest.approx(robot.phi_max)
        assert joint.areLimitsEnforced()
        assert joint.getForceUpperLimit(0) == pytest.approx(robot.flipper_torque_max)
        world_axis = np.asarray(joint.getChildBodyNode().getWorldTransform().rotation()) @ joint.getAxis()
        tip_dir = np.asarray(joint.getChildBodyNode().getWorldTransform().rotation())[:, 0]
        assert np.cross(world_axis, tip_dir)[2] > 0.99  # a positive angle raises the tip


def test_dart_wheels_have_spec_radii_masses_and_roll_forward_about_world_y(dt, robot):
    import dartpy

    for joint, w in zip(dt._wheel_joints, geometry.wheels(robot)):
        body = joint.getChildBodyNode()
        assert body.getMass() == pytest.approx(w.mass)
        capsules = [n for n in body.getShapeNodes() if n.hasCollisionAspect()]
        assert len(capsules) == 2
        for node in capsules:
            shape = node.getShape()
            assert shape.getType() == dartpy.dynamics.CapsuleShape.getStaticType()
            assert shape.getRadius() == pytest.approx(w.radius)
            assert abs(np.asarray(node.getWorldTransform().rotation())[:, 2] @ [0, 1, 0]) == pytest.approx(1.0)
        world_axis = np.asarray(body.getWorldTransform().rotation()) @ joint.getAxis()
        assert world_axis == pytest.approx([0, 1, 0], abs=1e-9)
        assert joint.getCommand(0) == pytest.approx(robot.track_speed / w.radius)
    assert dt._robot.getMass() == pytest.approx(robot.total_mass)


def test_dart_positive_flipper_angle_raises_both_tips(dt, robot):
    dt.reset(-1.0, (0.5, 0.5))
    g = dt.chassis_pose().pos
    for pose in dt.flipper_poses():
        tip = pose.pos + pose.rot[:, 0] * robot.flipper_length
        assert tip[2] > g[2] + 0.1


def test_dart_rotor_inertia_moves_pitch_inertia_from_the_hull_to_the_axles(robot):
    """``DartParams.wheel_rotor_inertia`` (MuJoCo's wheel armature, in DART's bodies) adds to every
    axle's spin inertia and takes the same off the hull: read back from DART's mass matrix against
    a robot without rotors, the rigid robot's pitch inertia stays the spec's."""
    from stairbench.backends.dart import DartBackend
    from stairbench.backends.params import DART

    rotor = DART.wheel_rotor_inertia
    assert rotor > 0
    stored = built("dart", robot)
    bare = DartBackend(robot, 0.2, dataclasses.replace(DART, wheel_rotor_inertia=0.0))
    bare.build(table_one(robot)["big"])
    bare.reset(-1.0, (0.0, 0.0))
    m0, m1 = (np.asarray(b._robot.getMassMatrix()) for b in (bare, stored))
    pitch = 2  # the planar root's coordinates: z, x, pitch
    assert m1[pitch, pitch] == pytest.approx(m0[pitch, pitch], rel=1e-12)
    for joint in bare._wheel_joints:
        k = joint.getIndexInSkeleton(0)
        assert m1[k, k] == pytest.approx(m0[k, k] + rotor, rel=1e-9)
    assert stored._robot.getMass() == pytest.approx(bare._robot.getMass())


def test_dart_world_uses_the_chosen_timestep_and_contact_solver(dt):
    import dartpy

    from stairbench.backends.params import DART

    assert dt.world.getTimeStep() == DART.timestep
    assert dt.n_substeps * DART.timestep == pytest.approx(0.2)
    solver = dt.world.getConstraintSolver()
    assert solver.getCollisionDetector().getType() == dartpy.collision.OdeCollisionDetector().getType()
    lcp = solver.getBoxedLcpSolver()
    assert lcp.getType() == dartpy.constraint.NsgsFrictionSolver.getStaticType()
    assert lcp.getOptions().maxSweeps == DART.contact_sweeps


POSTURES = [(0.0, 0.0), (0.4, 0.4), (0.8, -0.6), (-0.6, 1.2)]


@pytest.mark.parametrize("name", ["mujoco", "pybullet", "dart"])
def test_each_engine_reports_the_spec_centre_of_mass_in_known_poses(name, robot):
    """The engine's own centre of mass (MuJoCo's subtree_com, Bullet's mass-weighted link centres,
    DART's skeleton COM) against the spec's masses placed by hand (geometry.centre_of_mass), to 1 mm;
    it must move with the flippers as the parts do: for the default robot, +7.6 mm over the chassis
    origin flat, +19.4 mm with both raised 0.4 rad; the Jaguar's parts all lie on its axle line
    (its hull centred there, as in jag.urdf), so flat its G is at O; Absolem's is 37 mm behind O and
    74 mm above it, as nifti_robot.urdf's masses put it (37 mm and 71 mm)."""
    b = built(name, robot)
    try:
        for front, rear in POSTURES:
            b.reset(-1.0, (front, rear))
            chassis = b.chassis_pose()
            expected = chassis.pos + chassis.rot @ np.array(geometry.centre_of_mass(robot, front, rear))
            assert np.abs(b.centre_of_mass() - expected).max() < 1e-3, (front, rear)
    finally:
        b.close()
    flat, raised = geometry.centre_of_mass(robot, 0.0, 0.0)[2], geometry.centre_of_mass(robot, 0.4, 0.4)[2]
    if robot == DEFAULT_ROBOT:
        assert (flat, raised) == pytest.approx((0.0076, 0.0194), abs=1e-4)
    elif robot == get_robot("absolem"):
        assert geometry.centre_of_mass(robot, 0.0, 0.0)[0] == pytest.approx(-0.0371, abs=1e-4)
        assert flat == pytest.approx(0.0737, abs=1e-4) and raised > flat + 0.004
    else:
        assert flat == pytest.approx(0.0, abs=1e-12) and raised > flat + 0.004


def test_pybullet_places_the_hull_and_flipper_masses_where_the_other_engines_do(pb, robot):
    """Bullet puts a link's mass at its inertial frame; the hull's belongs at its box centre and a
    flipper pair's at mid-length, not at the link frames (chassis origin, pivot)."""
    assert p.getDynamicsInfo(pb._robot, -1, physicsClientId=pb.client)[3] == pytest.approx(
        geometry.chassis(robot).centre_of_mass
    )
    for j in pb._flipper_joint:
        assert p.getDynamicsInfo(pb._robot, j, physicsClientId=pb.client)[3] == pytest.approx(
            (robot.flipper_length / 2, 0.0, 0.0)
        )
    pb.reset(-1.0, (0.0, 0.0))
    assert pb.chassis_pose().pos == pytest.approx([-1.0, 0.0, robot.wheel_radius + 0.002], abs=1e-6)


def place_flat_on_incline(b, along: float) -> None:
    """Pose the robot by hand, flippers flat, lying on A' ``along`` metres up from the first nosing
    (no stepping: a kinematic placement through each engine's own state)."""
    stair, beta = b._stair, b._stair.angle
    first = stair.nosings[0]
    origin = np.array(
        [
            first[0] + along * math.cos(beta) - b.robot.wheel_radius * math.sin(beta),
            0.0,
            first[1] + along * math.sin(beta) + b.robot.wheel_radius * math.cos(beta),
        ]
    )
    if b.name == "mujoco":
        b.data.qpos[0:3] = origin
        b.data.qpos[3:7] = (math.cos(beta / 2), 0.0, -math.sin(beta / 2), 0.0)  # nose up: about -y
        mujoco.mj_forward(b.model, b.data)
    elif b.name == "pybullet":
        rot = np.array([[math.cos(beta), 0, -math.sin(beta)], [0, 1, 0], [math.sin(beta), 0, math.cos(beta)]])
        centre = origin + rot @ b._hull_centre  # Bullet places the base by its centre of mass
        p.resetBasePositionAndOrientation(
            b._robot, centre.tolist(), p.getQuaternionFromEuler((0, -beta, 0)), physicsClientId=b.client
        )
    else:
        b._robot.getJoint(0).setPositions([origin[2], origin[0], -beta])  # the ZX plane: z, x, pitch


@pytest.mark.parametrize("name", ["mujoco", "pybullet", "dart"])
def test_a_flat_robot_lying_on_the_incline_has_zero_instability_in_every_engine(name, robot):
    from stairbench.benchmark.metrics import chassis_instability, instability
    from stairbench.core.spec import Layout

    b = built(name, robot)
    try:
        lay = Layout(robot, table_one(robot)["big"])
        place_flat_on_incline(b, along=0.6)
        chassis = b.chassis_pose()
        assert chassis.rot[:, 0] == pytest.approx(np.append(lay.incline_tangent, 0.0)[[0, 2, 1]], abs=1e-9)
        assert instability(lay, b.centre_of_mass()) == pytest.approx(0.0, abs=1e-6)
        assert chassis_instability(lay, chassis.pos) == pytest.approx(0.0, abs=1e-6)
        b.set_flippers(0.8, 0.8)
        b.reset(-1.0, (0.8, 0.8))
        place_flat_on_incline(b, along=0.6)  # the same hull pose, both flipper pairs raised 0.8 rad
        lift = geometry.centre_of_mass(robot, 0.8, 0.8)[2] - geometry.centre_of_mass(robot, 0.0, 0.0)[2]
        assert instability(lay, b.centre_of_mass()) == pytest.approx(lift, abs=1e-4)
        assert chassis_instability(lay, b.chassis_pose().pos) == pytest.approx(0.0, abs=1e-6)
    finally:
        b.close()


def hull_and_tracks(b) -> tuple[np.ndarray, np.ndarray, float, set[float]]:
    """The hull box's half extents and its centre's (x, z) from O, the robot's mass, and the
    lateral offsets of every wheel's two capsules, read back from engine ``b``'s own model."""
    if b.name == "mujoco":
        m = b.model
        hull = m.geom("chassis")
        ys = {round(abs(float(m.geom_pos[g][1])), 6) for g in range(m.ngeom) if "_wheel" in m.geom(g).name}
        return np.array(hull.size), np.array(hull.pos)[[0, 2]], float(m.body_subtreemass[m.body("chassis").id]), ys
    if b.name == "pybullet":
        shape = p.getCollisionShapeData(b._robot, -1, physicsClientId=b.client)[0]
        ys = {
            round(abs(s[5][1]), 6)
            for j in b._wheel_joint
            for s in p.getCollisionShapeData(b._robot, j, physicsClientId=b.client)
        }
        mass = sum(
            p.getDynamicsInfo(b._robot, j, physicsClientId=b.client)[0]
            for j in range(-1, p.getNumJoints(b._robot, physicsClientId=b.client))
        )
        inertial = np.array(p.getDynamicsInfo(b._robot, -1, physicsClientId=b.client)[3])  # shapes sit in it
        return np.array(shape[3]) / 2, (np.array(shape[5]) + inertial)[[0, 2]], mass, ys
    import dartpy

    chassis = b._robot.getBodyNode(0)
    box_type = dartpy.dynamics.BoxShape.getStaticType()
    box = next(n for n in chassis.getShapeNodes() if n.hasCollisionAspect() and n.getShape().getType() == box_type)
    ys = {
        round(abs(float(n.getRelativeTranslation()[1])), 6)
        for j in b._wheel_joints
        for n in j.getChildBodyNode().getShapeNodes()
        if n.hasCollisionAspect()
    }
    centre = np.asarray(box.getRelativeTranslation())[[0, 2]]
    return np.asarray(box.getShape().getSize()) / 2, centre, b._robot.getMass(), ys


@pytest.mark.parametrize("name", ["mujoco", "pybullet", "dart"])
def test_each_engines_model_has_the_robots_mass_hull_and_track_offsets(name, robot):
    """Read back from each engine: the total mass, the hull box and where it sits, and the wheels'
    lateral offsets (main track and each flipper pair's track).  For the Jaguar these are jag.urdf's
    figures: 18.2 kg without the arm, a 0.55 x 0.37 x 0.135 m hull on the axle line, tracks at
    +-0.245 m and flippers at +-0.315 m; for Absolem nifti_robot.urdf's: 29.36 kg, a 0.50017 x
    0.24093 x 0.139 m hull 0.122 m behind the axles' midpoint, tracks at +-0.1985 m, the front
    flippers at +-0.2535 m and the rear at +-0.272 m."""
    b = built(name, robot)
    try:
        half, (x, z), mass, ys = hull_and_tracks(b)
    finally:
        b.close()
    hull = geometry.chassis(robot)
    assert half == pytest.approx(hull.half_extents, abs=1e-9) and z == pytest.approx(hull.offset_z, abs=1e-9)
    assert x == pytest.approx(hull.offset_x, abs=1e-9)
    assert mass == pytest.approx(robot.total_mass, rel=1e-9)
    assert ys == {round(robot.main_track_y, 6)} | {
        round(robot.flipper_track_y_of(pair), 6) for pair in ("front", "rear")
    }
    if robot == get_robot("jaguar"):
        assert mass == pytest.approx(18.2) and 2 * half == pytest.approx((0.55, 0.37, 0.135)) and z == 0.0
        assert ys == {0.245, 0.315}
    if robot == get_robot("absolem"):
        assert mass == pytest.approx(29.36) and 2 * half == pytest.approx((0.50017, 0.24093, 0.139))
        assert x == pytest.approx(-0.122) and {round(y, 4) for y in ys} == {0.1985, 0.2535, 0.272}
