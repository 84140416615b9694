"""The engines agree on the task, and a new backend is one class and one registration."""

import dataclasses

import gymnasium as gym
import pytest
from helpers import ALL_BACKENDS, run_episode, scripted

from stairbench import backends
from stairbench.backends.mujoco import MujocoBackend
from stairbench.backends.params import MUJOCO
from stairbench.benchmark.conditions import grid
from stairbench.benchmark.env import TraversalEnv
from stairbench.core.spec import DEFAULT_ROBOT, TABLE_I


def climb(backend: str, stair: str) -> dict:
    env = TraversalEnv(backend=backend, stair=TABLE_I[stair])
    _, _, infos = run_episode(env, scripted(env))
    return infos[-1]["episode_stats"]


@pytest.mark.parametrize("other", ["pybullet", "dart"])
@pytest.mark.parametrize("stair", sorted(TABLE_I))
def test_engines_agree_on_the_scripted_climb(stair, other):
    """Every engine must tell MuJoCo's story about one controller on one staircase.

    Tolerances: both succeed (progress 1 exactly).  Episode lengths within 15%: the engines' contact
    models differ (soft convex contacts against Bullet's and DART's hard impulses), which shifts
    when a wheel slips on a nosing by a control step or two per step climbed; measured 0-5% apart
    (32/38/45 control steps in MuJoCo, 32/37/45 in PyBullet, 32/36/47 in DART; with PyBullet's
    solver at 20 iterations 23-50%, with DART's first model at 20 sweeps 9-24%).
    Mean instability within 1 cm: I is millimetres to a couple of centimetres here (the paper:
    0.017 m), and 1 cm is a third of a wheel radius.  Mean P/P_max within 0.02: it is dominated by
    how long the robot lies flat on the nosings, measured within 0.005 of MuJoCo's in both other
    engines (I within 0.003 m).
    """
    mj, ot = climb("mujoco", stair), climb(other, stair)
    assert mj["success"] and ot["success"]
    assert mj["progress"] == ot["progress"] == 1.0
    assert abs(mj["length"] - ot["length"]) <= 0.15 * mj["length"]
    assert abs(mj["instability"] - ot["instability"]) < 0.01
    assert abs(mj["projection"] - ot["projection"]) < 0.02


def first_step_advance(backend) -> float:
    """How far the chassis moves in its first control step from rest on flat ground, flippers flat."""
    backend.build(TABLE_I["small"])
    backend.reset(-3.0, (0.0, 0.0))
    x0 = backend.chassis_pose().pos[0]
    backend.step()
    return backend.chassis_pose().pos[0] - x0


def test_dart_track_servo_accelerates_the_robot_as_mujocos_velocity_actuators_do():
    """DART's servo joint meets its commanded wheel speed exactly; MuJoCo's velocity actuator is a
    proportional speed controller whose loaded wheels turn slower than commanded.  With the droop
    law (``DartParams.wheel_kv``) DART's robot gains what MuJoCo's gains in its first 0.3 s from
    rest, 0.149 m against 0.150 m; with the exact servo it gains 0.158 m, 5% more."""
    from stairbench.backends.dart import DartBackend
    from stairbench.backends.params import DART

    mujoco = first_step_advance(MujocoBackend(DEFAULT_ROBOT, 0.3))
    drooping = first_step_advance(DartBackend(DEFAULT_ROBOT, 0.3))
    exact = first_step_advance(DartBackend(DEFAULT_ROBOT, 0.3, dataclasses.replace(DART, wheel_kv=None)))
    assert drooping == pytest.approx(mujoco, rel=0.02)
    assert exact > 1.04 * mujoco


def test_engines_expose_identical_spaces_and_info_keys():
    envs = [TraversalEnv(backend=b, stair=TABLE_I["small"]) for b in ALL_BACKENDS]
    keys = []
    for env in envs:
        assert env.observation_space == envs[0].observation_space
        assert env.action_space == envs[0].action_space
        _, reset_info = env.reset(seed=0)
        _, _, _, _, info = env.step(env.action_space.sample())
        keys.append((set(reset_info), set(info)))
    assert all(k == keys[0] for k in keys)


@pytest.fixture
def fine_mujoco():
    """A user's backend: MuJoCo at a 2 ms timestep, registered under its own name."""

    @backends.register_backend("mujoco-2ms")
    class FineMujoco(MujocoBackend):
        def __init__(self, robot, control_period):
            super().__init__(robot, control_period, dataclasses.replace(MUJOCO, timestep=0.002))

    yield "mujoco-2ms"
    backends.BACKENDS.pop("mujoco-2ms")


def test_a_registered_backend_is_picked_up_by_the_registry_env_and_grid(fine_mujoco):
    assert fine_mujoco in backends.BACKENDS
    env = gym.make("StairClimb-v1", backend=fine_mujoco, stair=TABLE_I["small"])
    assert env.unwrapped.backend.n_substeps == 150
    _, _rewards, infos = run_episode(env.unwrapped, scripted(env.unwrapped))
    assert infos[-1]["success"]
    assert {r.backend for r in grid(seeds=1)} == set(ALL_BACKENDS) | {"mujoco-2ms"}
