"""The cost probes behind REPRODUCE.md's floor vary one thing of the stored model and nothing else."""

import dataclasses
import sys
from pathlib import Path

import numpy as np
from helpers import run_episode, scripted

from stairbench.backends.params import MUJOCO
from stairbench.benchmark.env import TraversalEnv
from stairbench.core.spec import DEFAULT_ROBOT, TABLE_I

sys.path.insert(0, str(Path(__file__).parent / "bench"))
import cost_probes


def test_the_timestep_probe_given_the_stored_params_simulates_the_stored_climb():
    stored = TraversalEnv("mujoco", stair=TABLE_I["small"])
    probed = cost_probes.probe_env("mujoco", TABLE_I["small"], DEFAULT_ROBOT, MUJOCO)
    stored_obs, stored_rewards, _ = run_episode(stored, scripted(stored))
    probed_obs, probed_rewards, _ = run_episode(probed, scripted(probed))
    np.testing.assert_array_equal(probed_obs, stored_obs)
    np.testing.assert_array_equal(probed_rewards, stored_rewards)


def test_the_timestep_probe_steps_the_engine_at_the_timestep_it_is_given():
    params = dataclasses.replace(MUJOCO, timestep=0.02)
    env = cost_probes.probe_env("mujoco", TABLE_I["small"], DEFAULT_ROBOT, params)
    env.reset(seed=0)
    assert env.backend.n_substeps == 15
    assert env.backend.model.opt.timestep == 0.02
