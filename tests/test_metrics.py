"""I and P/P_max against hand computation, on poses built by hand."""

import math

import numpy as np
import pytest

from stairbench.backends.base import Pose
from stairbench.benchmark.metrics import chassis_instability, footprint_points, instability, projection_ratio
from stairbench.core.spec import DEFAULT_ROBOT, TABLE_I, Layout


def rot_y(pitch: float) -> np.ndarray:
    """Rotation that pitches the nose up by ``pitch`` (about world -y)."""
    c, s = math.cos(pitch), math.sin(pitch)
    return np.array([[c, 0, -s], [0, 1, 0], [s, 0, c]])


def robot_on_incline(layout: Layout, along: float, front_raise: float = 0.0, rear_raise: float = 0.0):
    """Chassis lying flat on A' at distance ``along`` up the incline from the first nosing."""
    r, b = layout.robot, layout.stair.angle
    first = layout.stair.nosings[0]
    tangent = np.array([math.cos(b), 0.0, math.sin(b)])
    normal = np.array([-math.sin(b), 0.0, math.cos(b)])
    g = np.array([first[0], 0.0, first[1]]) + along * tangent + r.wheel_radius * normal
    chassis = Pose(g, rot_y(b))
    front = Pose(g + r.track_length / 2 * tangent, rot_y(b + front_raise))
    yaw_pi = np.diag([-1.0, -1.0, 1.0])
    rear = Pose(g - r.track_length / 2 * tangent, rot_y(b) @ yaw_pi @ rot_y(rear_raise))
    return chassis, front, rear


@pytest.mark.parametrize("stair", ["small", "big"])
def test_flat_robot_on_incline_is_stable_and_has_full_projection(stair):
    lay = Layout(DEFAULT_ROBOT, TABLE_I[stair])
    chassis, front, rear = robot_on_incline(lay, along=0.6)
    assert instability(lay, chassis.pos) == pytest.approx(0.0, abs=1e-9)
    assert projection_ratio(lay, chassis, front, rear) == pytest.approx(1.0, abs=1e-9)


def test_raised_flippers_shrink_the_projection_by_their_cosine():
    lay = Layout(DEFAULT_ROBOT, TABLE_I["medium"])
    r = DEFAULT_ROBOT
    raise_ = math.radians(60)
    chassis, front, rear = robot_on_incline(lay, along=0.6, front_raise=raise_, rear_raise=raise_)
    expected = (r.track_length + 2 * r.flipper_length * math.cos(raise_)) / r.footprint_length()
    assert projection_ratio(lay, chassis, front, rear) == pytest.approx(expected, rel=1e-9)


def test_instability_is_the_lift_of_g_above_the_flat_riding_height():
    lay = Layout(DEFAULT_ROBOT, TABLE_I["big"])
    chassis, _, _ = robot_on_incline(lay, along=0.6)
    from stairbench.backends.geometry import centre_of_mass

    normal = np.array([-math.sin(lay.stair.angle), 0.0, math.cos(lay.stair.angle)])
    resting = chassis.pos + chassis.rot @ np.array(centre_of_mass(DEFAULT_ROBOT, 0.0, 0.0))
    assert instability(lay, resting + 0.05 * normal) == pytest.approx(0.05, abs=1e-9)
    assert chassis_instability(lay, chassis.pos + 0.05 * normal) == pytest.approx(0.05, abs=1e-9)


def test_instability_counts_only_over_the_incline():
    lay = Layout(DEFAULT_ROBOT, TABLE_I["big"])
    assert instability(lay, np.array([-0.3, 0.0, 1.0])) == 0.0
    assert instability(lay, np.array([lay.stair.last_nosing_x + 0.1, 0.0, 3.0])) == 0.0


@pytest.mark.parametrize("bad", [np.nan, np.inf])
def test_the_footprint_is_not_finite_when_any_pose_component_is_not(bad):
    """The env's blow-up check looks at the footprint alone, so every one of the 36 pose components
    must reach it, including rotation entries multiplied by a zero corner coordinate."""
    lay = Layout(DEFAULT_ROBOT, TABLE_I["medium"])
    poses = robot_on_incline(lay, along=0.6)
    assert np.isfinite(footprint_points(DEFAULT_ROBOT, *poses)).all()
    missed = []
    for k, pose in enumerate(poses):
        for field in ("pos", "rot"):
            for index in np.ndindex(getattr(pose, field).shape):
                value = getattr(pose, field).copy()
                value[index] = bad
                poisoned = list(poses)
                poisoned[k] = Pose(**{**vars(pose), field: value})
                with np.errstate(invalid="ignore"):  # inf * 0 is nan, as intended
                    finite = np.isfinite(footprint_points(DEFAULT_ROBOT, *poisoned)).all()
                if finite:
                    missed.append((k, field, index))
    assert not missed


def test_the_centroid_rides_above_the_chassis_origin_by_the_spec_offset():
    from stairbench.backends.geometry import centre_of_mass, resting_centroid_height

    assert resting_centroid_height(DEFAULT_ROBOT) == pytest.approx(
        DEFAULT_ROBOT.wheel_radius + centre_of_mass(DEFAULT_ROBOT, 0.0, 0.0)[2]
    )
    lay = Layout(DEFAULT_ROBOT, TABLE_I["medium"])
    chassis, _, _ = robot_on_incline(lay, along=0.6)
    offset = chassis.rot @ np.array(centre_of_mass(DEFAULT_ROBOT, 0.0, 0.0))
    assert instability(lay, chassis.pos + offset) == pytest.approx(0.0, abs=1e-9)
    # the chassis reading of the same flat robot is 0 too; at the chassis origin the centroid's rest offset is lost
    assert chassis_instability(lay, chassis.pos) == pytest.approx(0.0, abs=1e-9)
    assert instability(lay, chassis.pos) == 0.0


def test_raising_the_flippers_lifts_the_centroid_but_not_the_chassis_origin():
    from stairbench.backends.geometry import centre_of_mass

    lay = Layout(DEFAULT_ROBOT, TABLE_I["medium"])
    chassis, _, _ = robot_on_incline(lay, along=0.6)
    flat, raised = (chassis.pos + chassis.rot @ np.array(centre_of_mass(DEFAULT_ROBOT, a, a)) for a in (0.0, 0.8))
    assert instability(lay, raised) == pytest.approx(
        centre_of_mass(DEFAULT_ROBOT, 0.8, 0.8)[2] - centre_of_mass(DEFAULT_ROBOT, 0.0, 0.0)[2], abs=1e-9
    )
    assert instability(lay, raised) > 0.02 > instability(lay, flat)
    assert chassis_instability(lay, chassis.pos) == pytest.approx(0.0, abs=1e-9)
