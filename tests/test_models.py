"""The compiled engine models match RobotSpec: read back from each engine, not from our XML."""

import dataclasses
import math

import mujoco
import numpy as np
import pytest

from stairbench.backends import geometry, make_backend
from stairbench.backends.pybullet.quiet import pybullet as p
from stairbench.core.spec import DEFAULT_ROBOT, TABLE_I

ROBOT = DEFAULT_ROBOT


def built(name: str):
    """Backend ``name`` with the robot at rest before the big staircase, flippers flat."""
    b = make_backend(name, ROBOT, 0.2)
    b.build(TABLE_I["big"])
    b.reset(-1.0, (0.0, 0.0))
    return b


@pytest.fixture(scope="module")
def mj():
    return built("mujoco")


@pytest.fixture(scope="module")
def pb():
    b = built("pybullet")
    yield b
    b.close()


def test_mujoco_flipper_joint_ranges_are_radians(mj):
    for f in ("front_flipper", "rear_flipper"):
        assert mj.model.jnt_range[mj.model.joint(f).id] == pytest.approx([ROBOT.phi_min, ROBOT.phi_max])
        assert mj.model.actuator_ctrlrange[mj.model.actuator(f).id] == pytest.approx([ROBOT.psi_min, ROBOT.psi_max])


def test_mujoco_wheels_have_spec_radii_and_roll_forward_about_world_y(mj):
    m, d = mj.model, mj.data
    for w in geometry.wheels(ROBOT):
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


def test_mujoco_masses_match_the_spec(mj):
    m = mj.model
    assert m.body_subtreemass[m.body("chassis").id] == pytest.approx(ROBOT.total_mass)
    assert m.body_mass[m.body("front_flipper").id] == pytest.approx(ROBOT.flipper_mass)
    for w in geometry.wheels(ROBOT):
        assert m.body_mass[m.body(w.name).id] == pytest.approx(ROBOT.axle_mass)


def test_pybullet_joints_match_the_spec(pb):
    for j in pb._flipper_joint:
        assert p.getJointInfo(pb._robot, j, physicsClientId=pb.client)[13] == pytest.approx((0, -1, 0))
    for j, w in zip(pb._wheel_joint, geometry.wheels(ROBOT)):
        info = p.getJointInfo(pb._robot, j, physicsClientId=pb.client)
        parent_name = (
            "chassis" if info[16] == -1 else ("front_flipper" if info[16] == pb._flipper_joint[0] else "rear_flipper")
        )
        assert parent_name == w.parent
        assert info[13] == pytest.approx((0, w.axis_y, 0))


@pytest.mark.parametrize("target,limit", [(3.0, ROBOT.phi_max), (-3.0, ROBOT.phi_min)])
def test_pybullet_flipper_joint_limits_hold_against_the_servo(target, limit):
    """Bullet's getJointInfo does not report limits set with changeDynamics, so push against them."""
    b = built("pybullet")
    for j in b._flipper_joint:
        p.setJointMotorControl2(
            b._robot,
            j,
            p.POSITION_CONTROL,
            targetPosition=target,
            force=ROBOT.flipper_torque_max,
            maxVelocity=ROBOT.flipper_speed_max,
            physicsClientId=b.client,
        )
    for _ in range(math.ceil(abs(limit) / ROBOT.flipper_speed_max / 0.2) + 5):  # the gear limit sets the time
        b.step()
    assert b.flipper_angles() == pytest.approx((limit, limit), abs=0.02)
    b.close()


def test_pybullet_wheel_radii_and_masses_match_the_spec(pb):
    total = p.getDynamicsInfo(pb._robot, -1, physicsClientId=pb.client)[0]
    for j, w in zip(pb._wheel_joint, geometry.wheels(ROBOT)):
        shapes = p.getCollisionShapeData(pb._robot, j, physicsClientId=pb.client)
        assert len(shapes) == 2
        for shape in shapes:
            assert shape[2] == p.GEOM_CAPSULE
            assert shape[3][1] == pytest.approx(w.radius)
        assert p.getDynamicsInfo(pb._robot, j, physicsClientId=pb.client)[0] == pytest.approx(w.mass)
    for j in range(p.getNumJoints(pb._robot, physicsClientId=pb.client)):
        total += p.getDynamicsInfo(pb._robot, j, physicsClientId=pb.client)[0]
    assert total == pytest.approx(ROBOT.total_mass)


def test_pybullet_positive_flipper_angle_raises_both_tips(pb):
    pb.reset(-1.0, (0.5, 0.5))
    front, rear = pb.flipper_poses()
    g = pb.chassis_pose().pos
    for pose in (front, rear):
        tip = pose.pos + pose.rot[:, 0] * ROBOT.flipper_length
        assert tip[2] > g[2] + 0.1


@pytest.fixture(scope="module")
def dt():
    return built("dart")


def test_dart_flipper_joints_match_the_spec(dt):
    for joint in dt._flipper_joints:
        assert joint.getPositionLowerLimit(0) == pytest.approx(ROBOT.phi_min)
        assert joint.getPositionUpperLimit(0) == pytest.approx(ROBOT.phi_max)
        assert joint.areLimitsEnforced()
        assert joint.getForceUpperLimit(0) == pytest.approx(ROBOT.flipper_torque_max)
        world_axis = np.asarray(joint.getChildBodyNode().getWorldTransform().rotation()) @ joint.getAxis()
        tip_dir = np.asarray(joint.getChildBodyNode().getWorldTransform().rotation())[:, 0]
        assert np.cross(world_axis, tip_dir)[2] > 0.99  # a positive angle raises the tip


def test_dart_wheels_have_spec_radii_masses_and_roll_forward_about_world_y(dt):
    import dartpy

    for joint, w in zip(dt._wheel_joints, geometry.wheels(ROBOT)):
        body = joint.getChildBodyNode()
        assert body.getMass() == pytest.approx(ROBOT.axle_mass)
        capsules = [n for n in body.getShapeNodes() if n.hasCollisionAspect()]
        assert len(capsules) == 2
        for node in capsules:
            shape = node.getShape()
            assert shape.getType() == dartpy.dynamics.CapsuleShape.getStaticType()
            assert shape.getRadius() == pytest.approx(w.radius)
            assert abs(np.asarray(node.getWorldTransform().rotation())[:, 2] @ [0, 1, 0]) == pytest.approx(1.0)
        world_axis = np.asarray(body.getWorldTransform().rotation()) @ joint.getAxis()
        assert world_axis == pytest.approx([0, 1, 0], abs=1e-9)
        assert joint.getCommand(0) == pytest.approx(ROBOT.track_speed / w.radius)
    assert dt._robot.getMass() == pytest.approx(ROBOT.total_mass)


def test_dart_positive_flipper_angle_raises_both_tips(dt):
    dt.reset(-1.0, (0.5, 0.5))
    g = dt.chassis_pose().pos
    for pose in dt.flipper_poses():
        tip = pose.pos + pose.rot[:, 0] * ROBOT.flipper_length
        assert tip[2] > g[2] + 0.1


def test_dart_rotor_inertia_moves_pitch_inertia_from_the_hull_to_the_axles():
    """``DartParams.wheel_rotor_inertia`` (MuJoCo's wheel armature, in DART's bodies) adds to every
    axle's spin inertia and takes the same off the hull: read back from DART's mass matrix against
    a robot without rotors, the rigid robot's pitch inertia stays the spec's."""
    from stairbench.backends.dart import DartBackend
    from stairbench.backends.params import DART

    rotor = DART.wheel_rotor_inertia
    assert rotor > 0
    stored = built("dart")
    bare = DartBackend(ROBOT, 0.2, dataclasses.replace(DART, wheel_rotor_inertia=0.0))
    bare.build(TABLE_I["big"])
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
def test_each_engine_reports_the_spec_centre_of_mass_in_known_poses(name):
    """The engine's own centre of mass (MuJoCo's subtree_com, Bullet's mass-weighted link centres,
    DART's skeleton COM) against the spec's masses placed by hand (geometry.centre_of_mass), to 1 mm;
    it must move with the flippers as the parts do: +7.6 mm over the chassis origin flat, +19.4 mm
    with both raised 0.4 rad."""
    b = built(name)
    try:
        for front, rear in POSTURES:
            b.reset(-1.0, (front, rear))
            chassis = b.chassis_pose()
            expected = chassis.pos + chassis.rot @ np.array(geometry.centre_of_mass(ROBOT, front, rear))
            assert np.abs(b.centre_of_mass() - expected).max() < 1e-3, (front, rear)
    finally:
        b.close()
    assert geometry.centre_of_mass(ROBOT, 0.0, 0.0)[2] == pytest.approx(0.0076, abs=1e-4)
    assert geometry.centre_of_mass(ROBOT, 0.4, 0.4)[2] == pytest.approx(0.0194, abs=1e-4)


def test_pybullet_places_the_hull_and_flipper_masses_where_the_other_engines_do(pb):
    """Bullet puts a link's mass at its inertial frame; the hull's belongs at its box centre and a
    flipper pair's at mid-length, not at the link frames (chassis origin, pivot)."""
    assert p.getDynamicsInfo(pb._robot, -1, physicsClientId=pb.client)[3] == pytest.approx(
        (0.0, 0.0, geometry.chassis(ROBOT).offset_z)
    )
    for j in pb._flipper_joint:
        assert p.getDynamicsInfo(pb._robot, j, physicsClientId=pb.client)[3] == pytest.approx(
            (ROBOT.flipper_length / 2, 0.0, 0.0)
        )
    pb.reset(-1.0, (0.0, 0.0))
    assert pb.chassis_pose().pos == pytest.approx([-1.0, 0.0, ROBOT.wheel_radius + 0.002], abs=1e-6)


def place_flat_on_incline(b, along: float) -> None:
    """Pose the robot by hand, flippers flat, lying on A' ``along`` metres up from the first nosing
    (no stepping: a kinematic placement through each engine's own state)."""
    stair, beta = b._stair, b._stair.angle
    first = stair.nosings[0]
    origin = np.array(
        [
            first[0] + along * math.cos(beta) - ROBOT.wheel_radius * math.sin(beta),
            0.0,
            first[1] + along * math.sin(beta) + ROBOT.wheel_radius * math.cos(beta),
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
def test_a_flat_robot_lying_on_the_incline_has_zero_instability_in_every_engine(name):
    from stairbench.benchmark.metrics import chassis_instability, instability
    from stairbench.core.spec import Layout

    b = built(name)
    try:
        lay = Layout(ROBOT, TABLE_I["big"])
        place_flat_on_incline(b, along=0.6)
        chassis = b.chassis_pose()
        assert chassis.rot[:, 0] == pytest.approx(np.append(lay.incline_tangent, 0.0)[[0, 2, 1]], abs=1e-9)
        assert instability(lay, b.centre_of_mass()) == pytest.approx(0.0, abs=1e-6)
        assert chassis_instability(lay, chassis.pos) == pytest.approx(0.0, abs=1e-6)
        b.set_flippers(0.8, 0.8)
        b.reset(-1.0, (0.8, 0.8))
        place_flat_on_incline(b, along=0.6)  # the same hull pose, both flipper pairs raised 0.8 rad
        lift = geometry.centre_of_mass(ROBOT, 0.8, 0.8)[2] - geometry.centre_of_mass(ROBOT, 0.0, 0.0)[2]
        assert instability(lay, b.centre_of_mass()) == pytest.approx(lift, abs=1e-4)
        assert chassis_instability(lay, b.chassis_pose().pos) == pytest.approx(0.0, abs=1e-6)
    finally:
        b.close()
