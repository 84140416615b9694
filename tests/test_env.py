"""The Gymnasium task, run against every registered backend."""

import math

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env
from helpers import run_episode

from stairbench.benchmark.env import TraversalEnv
from stairbench.core.spec import TABLE_I


def test_check_env_passes(backend_name):
    env = gym.make("StairClimb-v1", backend=backend_name, reward="default", noise="none")
    check_env(env.unwrapped, skip_render_check=True)


def test_the_removed_v0_names_the_version_that_replaced_it():
    """v0 measured I at the chassis origin; nothing reproduces it now, so it is not registered."""
    assert "StairClimb-v0" not in gym.registry
    with pytest.raises(gym.error.DeprecatedEnv, match="StairClimb-v1"), pytest.warns(DeprecationWarning):
        gym.make("StairClimb-v0", backend="mujoco")


def random_policy(seed):
    rng = np.random.default_rng(seed)
    return lambda obs: rng.uniform(-1, 1, size=2).astype(np.float32)


@pytest.mark.parametrize("noise", ["none", "high"])
def test_same_seed_gives_bit_identical_episodes(backend_name, noise):
    runs = []
    for _ in range(2):
        env = TraversalEnv(backend=backend_name, noise=noise)
        runs.append(run_episode(env, random_policy(3), seed=11))
        env.close()
    (obs_a, rew_a, info_a), (obs_b, rew_b, info_b) = runs
    assert len(rew_a) > 20
    assert np.array_equal(obs_a, obs_b)
    assert np.array_equal(rew_a, rew_b)
    assert [i["x"] for i in info_a] == [i["x"] for i in info_b]


def test_reset_with_another_seed_draws_another_staircase(backend_name):
    env = TraversalEnv(backend=backend_name)
    _, a = env.reset(seed=1)
    _, b = env.reset(seed=2)
    assert (a["stair_rise"], a["stair_angle"]) != (b["stair_rise"], b["stair_angle"])


def test_fixed_stair_is_kept_across_resets(backend_name):
    env = TraversalEnv(backend=backend_name, stair=TABLE_I["big"])
    for seed in (1, 2):
        _, info = env.reset(seed=seed)
        assert info["stair_rise"] == TABLE_I["big"].rise


def test_info_reports_each_reward_term_and_the_measures(backend_name):
    env = TraversalEnv(backend=backend_name, reward="sp")
    env.reset(seed=0)
    _, reward, _, _, info = env.step(np.zeros(2, dtype=np.float32))
    for key in ("progress", "success", "instability", "projection", "tipped_over", "physics_blowup", "stuck"):
        assert key in info
    # the reward's own terms, and nothing of the motion, which ascent and its rewards do not read
    assert {k for k in info if k.startswith("reward_")} == {"reward_progress", "reward_sp"}
    assert not {"pitch_rate", "pitch_rate_peak", "stair_rise"} & set(info)
    assert reward == pytest.approx(info["reward_progress"] + info["reward_sp"])


def test_the_motion_is_read_where_the_task_or_the_reward_reads_it():
    """Ascent with a paper reward leaves the IMU unfed; descent, or a motion reward in ascent,
    feeds it, and then every step's info has the pitch rate."""
    readers = {
        ("ascent", "default"): False,
        ("ascent", "shock"): True,
        ("descent", "default"): True,
    }
    for (task, reward), reads in readers.items():
        env = TraversalEnv(backend="mujoco", task=task, reward=reward, stair=TABLE_I["small"])
        env.reset(seed=0)
        _, _, _, _, info = env.step(np.zeros(2, dtype=np.float32))
        assert env.backend.read_motion is reads and ("pitch_rate_peak" in info) is reads, (task, reward)
        if reads:
            assert info["pitch_rate_peak"] > 0  # the robot moves off: the IMU saw it
        env.close()


def test_the_episode_truncates_at_the_horizon(backend_name):
    env = TraversalEnv(backend=backend_name, max_steps=7)
    _, rewards, infos = run_episode(env, random_policy(0))
    assert len(rewards) == 7
    assert "episode_stats" in infos[-1] and infos[-1]["episode_stats"]["length"] == 7


@pytest.mark.parametrize("kind,value", [("backend", "gazebo"), ("reward", "speed"), ("noise", "extreme")])
def test_unknown_names_list_the_valid_ones(kind, value):
    with pytest.raises(ValueError) as err:
        gym.make("StairClimb-v1", **{kind: value})
    message = str(err.value)
    assert value in message
    expected = {"backend": "mujoco", "reward": "nesm", "noise": "medium"}[kind]
    assert expected in message


@pytest.mark.parametrize(
    "action,match",
    [
        (np.array([np.nan, 0.0]), "finite"),
        (np.array([0.0, np.inf]), "finite"),
        (np.zeros(3), r"shape \(2,\)"),
        (np.zeros((2, 1)), r"shape \(2,\)"),
    ],
)
def test_bad_actions_are_rejected_clearly(backend_name, action, match):
    env = TraversalEnv(backend=backend_name)
    env.reset(seed=0)
    with pytest.raises(ValueError, match=match):
        env.step(action)


def test_stair_argument_must_be_a_stair_spec():
    with pytest.raises(ValueError, match="StairSpec"):
        TraversalEnv(stair={"rise": 0.2})


def test_action_maps_linearly_onto_the_command_range():
    env = TraversalEnv()
    r = env.robot
    assert env.action_to_angles(np.array([-1.0, 1.0])) == pytest.approx([r.psi_min, r.psi_max])
    angles = np.array([0.3, -0.2])
    assert env.action_to_angles(env.angles_to_action(angles)) == pytest.approx(angles, abs=1e-6)


def test_progress_pays_new_ground_only():
    env = TraversalEnv(stair=TABLE_I["small"])
    env.reset(seed=0)
    lay = env.layout
    xs = [
        lay.reward_start_x - 0.2,
        lay.reward_start_x + 0.3,
        lay.reward_start_x + 0.1,
        lay.reward_start_x + 0.3,
        lay.reward_start_x + 0.5,
        lay.goal_x + 1.0,
    ]
    paid = [env._advance(x) for x in xs]
    assert paid[0] == 0.0 and paid[2] == 0.0 and paid[3] == 0.0
    assert paid[1] == pytest.approx(0.3 / lay.d_max)
    assert sum(paid) == pytest.approx(1.0)


def poison(env: TraversalEnv) -> None:
    """Put a NaN velocity into the engine's state, the way a diverging simulation would."""
    b = env.backend
    if b.name == "mujoco":
        b.data.qvel[:] = np.nan
    elif b.name == "pybullet":
        from stairbench.backends.pybullet.quiet import pybullet as p

        p.resetBaseVelocity(b._robot, [np.nan] * 3, [0, 0, 0], physicsClientId=b.client)
    elif b.name == "dart":
        b._robot.setVelocities(np.full(b._robot.getNumDofs(), np.nan))
    else:
        pytest.skip(f"no way to poison backend {b.name!r}")


def test_a_physics_blowup_terminates_with_a_flag_and_never_raises(backend_name, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # MuJoCo writes its warning to MUJOCO_LOG.TXT in the working directory
    env = TraversalEnv(backend=backend_name)
    env.reset(seed=0)
    poison(env)
    obs, reward, terminated, truncated, info = env.step(np.zeros(2, dtype=np.float32))
    assert terminated and not truncated
    assert info["physics_blowup"] and reward == 0.0
    assert env.observation_space.contains(obs)
    assert info["episode_stats"]["length"] == 1
    env.reset(seed=0)
    _, _, terminated, _, info = env.step(np.zeros(2, dtype=np.float32))
    assert not info["physics_blowup"] and np.isfinite(info["x"])


def test_a_tip_over_terminates_with_a_flag(backend_name):
    env = TraversalEnv(backend=backend_name)
    env.reset(seed=0)
    b = env.backend
    if b.name == "mujoco":
        b.data.qpos[3:7] = (0.0, 1.0, 0.0, 0.0)  # upside down about x
        b.data.qpos[2] = 0.3
    elif b.name == "pybullet":
        from stairbench.backends.pybullet.quiet import pybullet as p

        p.resetBasePositionAndOrientation(
            b._robot, [b.chassis_pose().pos[0], 0, 0.3], [1, 0, 0, 0], physicsClientId=b.client
        )
    elif b.name == "dart":
        b._robot.getRootJoint().setPositions([0.3, b.chassis_pose().pos[0], math.pi])  # z, x, pitch: upside down
    else:
        pytest.skip(f"no way to flip backend {b.name!r}")
    _, _, terminated, _, info = env.step(np.zeros(2, dtype=np.float32))
    assert terminated and info["tipped_over"] and not info["success"]
