"""The compiled engine models match RobotSpec: read back from each engine, not from our XML."""

import dataclasses
import math

import mujoco
import numpy as np
import pytest

from backends import geometry, make_backend
from backends.pybullet.quiet import pybullet as p
from benchmark.spec import DEFAULT_ROBOT, TABLE_I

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
        parent_name = "chassis" if info[16] == -1 else (
            "front_flipper" if info[16] == pb._flipper_joint[0] else "rear_flipper")
        assert parent_name == w.parent
        assert info[13] == pytest.approx((0, w.axis_y, 0))


@pytest.mark.parametrize("target,limit", [(3.0, ROBOT.phi_max), (-3.0, ROBOT.phi_min)])
def test_pybullet_flipper_joint_limits_hold_against_the_servo(target, limit):
    """Bullet's getJointInfo does not report limits set with changeDynamics, so push against them."""
    b = built("pybullet")
    for j in b._flipper_joint:
        p.setJointMotorControl2(b._robot, j, p.POSITION_CONTROL, targetPosition=target,
                                force=ROBOT.flipper_torque_max, maxVelocity=ROBOT.flipper_speed_max,
                                physicsClientId=b.client)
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
    from backends.dart import DartBackend
    from backends.params import DART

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

    from backends.params import DART

    assert dt.world.getTimeStep() == DART.timestep
    assert dt.n_substeps * DART.timestep == pytest.approx(0.2)
    solver = dt.world.getConstraintSolver()
    assert solver.getCollisionDetector().getType() == dartpy.collision.OdeCollisionDetector().getType()
    lcp = solver.getBoxedLcpSolver()
    assert lcp.getType() == dartpy.constraint.NsgsFrictionSolver.getStaticType()
    assert lcp.getOptions().maxSweeps == DART.contact_sweeps
