"""Physical outcomes in every backend: the task is climbable, and only with flipper control."""

import math

import numpy as np
import pytest
from helpers import fixed, run_episode, scripted

from stairbench.benchmark.env import TraversalEnv
from stairbench.core.spec import DEFAULT_ROBOT, TABLE_I, RobotSpec


@pytest.mark.parametrize("stair", sorted(TABLE_I))
def test_scripted_controller_climbs_every_table_one_staircase(backend_name, stair):
    env = TraversalEnv(backend=backend_name, stair=TABLE_I[stair])
    _, rewards, infos = run_episode(env, scripted(env))
    final = infos[-1]
    assert final["success"], f"stopped at progress {final['progress']:.2f}"
    assert final["z"] > TABLE_I[stair].top_height
    assert rewards.sum() == pytest.approx(1.0, abs=1e-9)
    assert final["episode_stats"]["return"] == pytest.approx(1.0, abs=1e-9)


def test_fixed_flat_flippers_fail_on_the_big_staircase(backend_name):
    env = TraversalEnv(backend=backend_name, stair=TABLE_I["big"])
    _, rewards, infos = run_episode(env, fixed(env, 0.0, 0.0))
    assert not infos[-1]["success"]
    assert rewards.sum() < 0.5


def test_a_nosing_does_not_wedge_between_neighbouring_wheels(backend_name):
    """Front raised, rear pushed down: the small staircase is climbed with the default tracks.

    With the axles 9 cm apart (16 mm notches) the same posture wedges the second nosing between
    the front main wheel and the first flipper wheel, and only shaking the flippers frees the robot;
    that made deterministic policies stall where their noisy training versions climbed.
    """
    posture = (0.43, -0.31)
    coarse = RobotSpec(wheel_spacing_max=0.09)
    assert DEFAULT_ROBOT.track_notch_depth < 0.5 * coarse.track_notch_depth
    dense_env = TraversalEnv(backend=backend_name, stair=TABLE_I["small"])
    coarse_env = TraversalEnv(backend=backend_name, stair=TABLE_I["small"], robot=coarse)
    dense = run_episode(dense_env, fixed(dense_env, *posture))[2][-1]
    wedged = run_episode(coarse_env, fixed(coarse_env, *posture))[2][-1]
    assert dense["success"]
    assert wedged["stuck"] and wedged["progress"] < 0.3


def test_without_track_effort_the_robot_makes_no_progress(backend_name):
    def displacement(drive: bool) -> tuple[float, float]:
        env = TraversalEnv(backend=backend_name, stair=TABLE_I["small"], max_steps=30)
        env.reset(seed=0)
        env.backend.set_track_drive(drive)
        x0 = env.backend.chassis_pose().pos[0]
        controller = scripted(env)
        obs = env.true_observation().astype(np.float32)
        for _ in range(30):
            obs, _, terminated, truncated, info = env.step(controller(obs))
            if terminated or truncated:
                break
        return info["x"] - x0, info["progress"]

    free_dx, free_progress = displacement(False)
    driven_dx, driven_progress = displacement(True)
    # Free-rolling tracks let the flipper servos scoot the robot a little, never into the reward zone.
    assert abs(free_dx) < DEFAULT_ROBOT.d1 and free_progress == 0.0
    assert driven_dx > 1.0 and driven_progress > 0.2


def test_the_robot_rides_flat_on_the_nosings_with_flat_flippers(backend_name):
    """In simulation: whenever the climbing robot lies along the incline with flat flippers, G is
    at its flat riding height over A' (I ~ 0) and the support polygon is the full footprint."""
    env = TraversalEnv(backend=backend_name, stair=TABLE_I["medium"])
    _, _, infos = run_episode(env, fixed_after_mount(env))
    beta = TABLE_I["medium"].angle
    flat = [i for i in infos[1:] if abs(i["pitch"] - beta) < 0.04 and env.layout.on_incline(i["x"])]
    assert flat, "the robot never lay along the incline"
    assert max(i["instability"] for i in flat) < 0.03
    assert min(i["projection"] for i in flat) > 0.95


def fixed_after_mount(env, front: float = 0.0, rear: float = 0.0):
    """Scripted control until G is over the first tread, then the fixed posture (front, rear)."""
    controller = scripted(env)
    posture = env.angles_to_action(np.array([front, rear]))

    def policy(obs):
        x = env.backend.chassis_pose().pos[0]
        return posture if x > env.layout.stair.tread * 0.8 else controller(obs)

    return policy


def test_raising_the_flippers_on_the_incline_lowers_the_projection(backend_name):
    env = TraversalEnv(backend=backend_name, stair=TABLE_I["medium"])
    switch = TABLE_I["medium"].tread * 0.8

    def held_projections(front, rear, within):
        """P/P_max over the incline once both measured flipper angles are within ``within`` of the
        posture (the gear limit takes up to 3 s to raise them)."""
        observations, _, infos = run_episode(env, fixed_after_mount(env, front, rear))
        return [
            i["projection"]
            for o, i in zip(observations[1:], infos[1:])
            if i["x"] > switch
            and env.layout.on_incline(i["x"])
            and abs(o[2] - front) <= within
            and abs(o[3] - rear) <= within
        ]

    flat, raised = held_projections(0.0, 0.0, 0.05), held_projections(math.pi / 2, math.pi / 2, 0.37)
    assert flat and raised
    assert np.median(flat) > 0.95
    assert max(raised) < np.median(flat) - 0.1
