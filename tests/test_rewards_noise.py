"""Reward and noise registries: the paper's variants, and extension by one decorator."""

import math

import gymnasium as gym
import numpy as np
import pytest
from helpers import run_episode, scripted

from stairbench.benchmark.env import TraversalEnv
from stairbench.benchmark.noise import NOISE_LEVELS, noise_xi, register_noise
from stairbench.core.spec import TABLE_I, held_out_stairs
from stairbench.rewards import REWARDS, StepMeasures, register_reward


def test_paper_rewards_and_noise_levels_are_registered():
    assert {"default", "nesm", "sp"} <= set(REWARDS)
    assert {k: NOISE_LEVELS[k] for k in ("none", "low", "medium", "high")} == {
        "none": 0.0,
        "low": 0.1,
        "medium": 0.3,
        "high": 1.0,
    }


def test_reward_formulas():
    m = StepMeasures(progress=0.02, instability=0.05, projection=0.9, on_incline=True)
    assert REWARDS["default"](m) == {"progress": 0.02}
    assert REWARDS["nesm"](m) == pytest.approx({"progress": 0.02, "nesm": -0.05})
    assert REWARDS["sp"](m) == pytest.approx({"progress": 0.02, "sp": -0.1})


@pytest.mark.parametrize("reward", ["nesm", "sp"])
def test_penalised_rewards_sum_their_terms_over_a_climb(backend_name, reward):
    # low rise, steep angle (the held-out grid's corner): the scripted climb lifts the centroid off
    # the nosing line there in every engine; on Table I it rides flat, I = 0 in DART
    env = TraversalEnv(backend=backend_name, reward=reward, stair=held_out_stairs(4)[3])
    _, rewards, infos = run_episode(env, scripted(env))
    steps = infos[1:]
    progress = sum(i["reward_progress"] for i in steps)
    penalty = sum(i[f"reward_{reward}"] for i in steps)
    measured = sum(i["instability"] for i in steps) if reward == "nesm" else sum(1.0 - i["projection"] for i in steps)
    assert progress == pytest.approx(1.0)
    assert penalty == pytest.approx(-measured) and measured > 0
    assert rewards.sum() == pytest.approx(progress + penalty)


def test_a_new_reward_is_one_decorated_function():
    @register_reward("test-stay-low")
    def stay_low(m: StepMeasures) -> dict[str, float]:
        return {"progress": m.progress, "low": -10.0 * m.instability}

    assert "test-stay-low" in REWARDS
    env = gym.make("StairClimb-v1", reward="test-stay-low", stair=TABLE_I["small"])
    env.reset(seed=0)
    _, reward, _, _, info = env.step(np.zeros(2, dtype=np.float32))
    assert "reward_low" in info
    assert reward == pytest.approx(info["reward_progress"] + info["reward_low"])


def test_a_reward_that_reads_the_motion_unannounced_is_stopped_by_name():
    @register_reward("test-calm")
    def calm(m: StepMeasures) -> dict[str, float]:
        return {"progress": m.progress, "calm": -m.pitch_rate}

    @register_reward("test-calm-declared", reads_motion=True)
    def calm_declared(m: StepMeasures) -> dict[str, float]:
        return calm(m)

    env = gym.make("StairClimb-v1", reward="test-calm", stair=TABLE_I["small"])
    env.reset(seed=0)
    with pytest.raises(ValueError, match=r"reward 'test-calm' gave nan .*reads_motion=True"):
        env.step(np.zeros(2, dtype=np.float32))
    env = gym.make("StairClimb-v1", reward="test-calm-declared", stair=TABLE_I["small"])
    env.reset(seed=0)
    _, reward, _, _, info = env.step(np.zeros(2, dtype=np.float32))
    assert info["reward_calm"] == pytest.approx(-info["pitch_rate_mean"]) and math.isfinite(reward)


def test_registering_a_name_twice_for_another_function_is_refused():
    with pytest.raises(
        ValueError, match=r"reward 'default' is registered twice: by stairbench\.rewards\.paper .* and by test_rewards"
    ):
        register_reward("default")(lambda m: {"progress": 0.0})


def test_noise_corrupts_only_the_distances_with_the_paper_sigma():
    env = TraversalEnv(noise="medium", stair=TABLE_I["small"])
    env.reset(seed=4)
    diffs = []
    for _ in range(200):
        true = np.clip(env.true_observation(), env._obs_lo, env._obs_hi)
        diffs.append(env._observe(env.backend.chassis_pose()) - true)
    diffs = np.array(diffs)
    assert np.all(diffs[:, 2:] == 0)
    # p_x = 1 m is clipped at its bound at the start, so measure sigma on p_y (V_max = H_critical)
    assert np.std(diffs[:, 1]) == pytest.approx(0.3 * env.robot.h_critical, rel=0.25)


def test_noise_levels_can_be_added_and_bad_ones_are_refused():
    register_noise("test-tiny", 0.01)
    assert noise_xi("test-tiny") == 0.01
    with pytest.raises(ValueError, match="xi must be a number >= 0"):
        register_noise("test-negative", -0.1)
    with pytest.raises(ValueError, match="valid noise levels"):
        noise_xi("absent")


def test_the_nesm_reward_reads_the_centroids_instability_not_the_chassis_origins():
    """A posed robot: a kinematic backend that holds the robot flat on the big staircase's incline
    with both flipper pairs raised 0.8 rad; the centroid is lifted by the flippers, the chassis
    origin is not, and the NESM term must be minus the centroid's I."""
    import math

    from stairbench.backends.base import BACKENDS, Backend, Contacts, Motion, Pose, register_backend
    from stairbench.backends.geometry import centre_of_mass
    from stairbench.benchmark.metrics import chassis_instability, instability
    from stairbench.core.spec import DEFAULT_ROBOT, Layout

    stair, raised = TABLE_I["big"], 0.8
    beta, r = stair.angle, DEFAULT_ROBOT

    def rot(pitch):
        c, s = math.cos(pitch), math.sin(pitch)
        return np.array([[c, 0, -s], [0, 1, 0], [s, 0, c]])

    tangent, normal = np.array([math.cos(beta), 0, math.sin(beta)]), np.array([-math.sin(beta), 0, math.cos(beta)])
    origin = np.array([stair.nosings[0][0], 0, stair.nosings[0][1]]) + 0.6 * tangent + r.wheel_radius * normal

    class Posed(Backend):
        def build(self, stair):
            pass

        def reset(self, x, flipper_angles):
            pass

        def set_flippers(self, front, rear):
            pass

        def set_track_drive(self, on):
            pass

        def step(self):
            pass

        def launch(self, height, pitch_rate):
            pass

        def motion(self):
            return Motion(0.0, 0.0, 0.0, 0.0)

        def chassis_pose(self):
            return Pose(origin.copy(), rot(beta))

        def centre_of_mass(self):
            return origin + rot(beta) @ np.array(centre_of_mass(r, raised, raised))

        def flipper_angles(self):
            return raised, raised

        def contacts(self):
            return Contacts(np.zeros((0, 3)), np.zeros(0))

        def flipper_poses(self):
            front = Pose(origin + r.track_length / 2 * tangent, rot(beta + raised))
            rear = Pose(origin - r.track_length / 2 * tangent, rot(beta) @ np.diag([-1.0, -1.0, 1.0]) @ rot(raised))
            return front, rear

    register_backend("test-posed")(Posed)
    try:
        env = TraversalEnv(backend="test-posed", reward="nesm", stair=stair)
        env.reset(seed=0)
        _, _reward, _, _, info = env.step(np.zeros(2))
        lay = Layout(r, stair)
        expected = instability(lay, env.backend.centre_of_mass())
        assert expected > 0.02
        assert info["instability"] == pytest.approx(expected)
        assert info["reward_nesm"] == pytest.approx(-expected)
        assert info["instability_chassis"] == pytest.approx(chassis_instability(lay, origin)) == pytest.approx(0.0)
    finally:
        del BACKENDS["test-posed"]
