import math

import numpy as np
import pytest

from stairbench.core.spec import BETA_RANGE, DEFAULT_ROBOT, TABLE_I, Layout, RobotSpec, StairSpec, sample_staircase


@pytest.mark.parametrize("rise", [0.0, -0.1, float("nan"), float("inf")])
def test_stair_rejects_bad_rise(rise):
    with pytest.raises(ValueError, match="rise"):
        StairSpec(rise=rise, angle=0.4)


@pytest.mark.parametrize("angle", [0.0, -0.2, math.pi / 2, 2.0])
def test_stair_rejects_angle_outside_open_quarter_turn(angle):
    with pytest.raises(ValueError, match=r"angle must be in \(0, pi/2\)"):
        StairSpec(rise=0.2, angle=angle)


def test_robot_rejects_command_range_outside_joint_range():
    with pytest.raises(ValueError, match="phi_min < psi_min < psi_max < phi_max"):
        RobotSpec(psi_max=DEFAULT_ROBOT.phi_max + 0.1)


def test_robot_rejects_non_overlapping_wheels():
    with pytest.raises(ValueError, match="overlap"):
        RobotSpec(wheel_spacing_max=0.2)


def test_derived_quantities_follow_the_paper():
    r = DEFAULT_ROBOT
    d, track = r.flipper_length, r.track_length
    assert r.h_critical == pytest.approx(r.height + d * math.sin(math.pi / 4))
    assert r.py_bounds == pytest.approx((-d * math.sin(math.pi / 4), r.h_critical))
    assert r.px_bounds == (0.0, 1.0)
    assert r.d2 == r.d4 == pytest.approx(d + track / 2)
    assert r.rise_range == pytest.approx((0.5 * r.h_critical, 0.8 * r.h_critical))
    assert r.p_max == pytest.approx((track + 2 * d) * r.width)
    assert 0 < r.h_max(BETA_RANGE[1]) < r.h_max(BETA_RANGE[0])


def test_table_one_is_the_corners_and_centre_of_the_generator_ranges():
    lo, hi = DEFAULT_ROBOT.rise_range
    assert TABLE_I["small"].rise == pytest.approx(lo) and TABLE_I["big"].rise == pytest.approx(hi)
    assert TABLE_I["small"].angle == pytest.approx(math.radians(20))
    assert TABLE_I["medium"].angle == pytest.approx(math.radians(25))
    assert TABLE_I["big"].angle == pytest.approx(math.radians(30))
    for s in TABLE_I.values():
        assert s.tread == pytest.approx(s.rise / math.tan(s.angle))
        assert s.n_steps == 5


def test_sample_staircase_stays_in_paper_ranges_and_is_seeded():
    rng = np.random.default_rng(1)
    stairs = [sample_staircase(rng) for _ in range(200)]
    lo, hi = DEFAULT_ROBOT.rise_range
    assert all(lo <= s.rise <= hi and BETA_RANGE[0] <= s.angle <= BETA_RANGE[1] for s in stairs)
    assert np.std([s.rise for s in stairs]) > 0.02
    again = [sample_staircase(np.random.default_rng(1)) for _ in range(1)]
    assert again[0] == stairs[0]


def test_layout_rewarded_distance_runs_from_d2_before_the_first_riser_to_d4_past_the_last_nosing():
    lay = Layout(DEFAULT_ROBOT, TABLE_I["big"])
    assert lay.start_x == pytest.approx(-(DEFAULT_ROBOT.d1 + DEFAULT_ROBOT.d2))
    assert lay.d_max == pytest.approx(DEFAULT_ROBOT.d2 + 4 * TABLE_I["big"].tread + DEFAULT_ROBOT.d4)


def test_staircase_boxes_overlap_and_reach_the_nosings():
    s = TABLE_I["medium"]
    boxes = s.boxes()
    assert len(boxes) == s.n_steps
    for (centre, half), (x, z) in zip(boxes, s.nosings):
        assert centre[0] - half[0] == pytest.approx(x)
        assert centre[2] + half[2] == pytest.approx(z)
        assert centre[0] + half[0] == pytest.approx(s.last_nosing_x + s.landing)


def test_track_notch_depth_is_the_gap_under_the_wheels_common_tangent():
    """Numerically: the lowest wheel surface over the main track versus the tangent z = -r."""
    r = RobotSpec()
    xs = np.linspace(r.main_wheel_x[0], r.main_wheel_x[-1], 20_001)
    centres = np.array(r.main_wheel_x)[:, None]
    reach = np.sqrt(np.clip(r.wheel_radius**2 - (xs - centres) ** 2, 0.0, None)).max(axis=0)
    main_notch = r.wheel_radius - reach.min()
    half_gap = np.diff(r.main_wheel_x).max() / 2
    assert main_notch == pytest.approx(r.wheel_radius - math.sqrt(r.wheel_radius**2 - half_gap**2), rel=1e-3)
    assert main_notch <= r.track_notch_depth
    assert RobotSpec(wheel_spacing_max=0.03).track_notch_depth < r.track_notch_depth


def test_robot_mass_does_not_depend_on_how_finely_the_tracks_are_discretised():
    fine, coarse = RobotSpec(wheel_spacing_max=0.03), RobotSpec(wheel_spacing_max=0.09)
    assert fine.n_axles > coarse.n_axles
    assert fine.total_mass == coarse.total_mass == pytest.approx(23.75)
    assert fine.axle_mass * fine.n_axles == pytest.approx(fine.wheels_mass)


def test_the_held_out_grid_contains_no_table_one_staircase_and_odd_sizes_are_refused():
    from stairbench.core.spec import TABLE_I, held_out_stairs

    for grid in (2, 4, 6):
        stairs = held_out_stairs(grid)
        assert len(stairs) == grid * grid
        assert not {(s.rise, s.angle) for s in stairs} & {(s.rise, s.angle) for s in TABLE_I.values()}
    for grid in (1, 3, 5, 0):
        with pytest.raises(ValueError, match="even"):
            held_out_stairs(grid)
