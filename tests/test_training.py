"""PPO as configured: the observation scaling lives inside the saved policy."""

import copy
import io

import numpy as np
import pytest
import torch
from stable_baselines3 import PPO

from stairbench.benchmark.conditions import Condition, RunSpec
from stairbench.benchmark.learners.protocol import make_env
from stairbench.benchmark.learners.sb3 import ppo_kwargs
from stairbench.benchmark.networks import BoundsScaler
from stairbench.benchmark.runner import load_config
from stairbench.benchmark.training import configure_torch

SPEC = RunSpec("mujoco", Condition("default", "none"), 0, 300)


def make_model(spec, env, config) -> PPO:
    """PPO as the ``ppo`` learner builds it."""
    return PPO("MlpPolicy", env, seed=spec.seed, device="cpu", policy_kwargs=ppo_kwargs(config), **config["ppo"])


@pytest.fixture(scope="module")
def config():
    return load_config().mapping()


def test_bounds_scaler_maps_the_observation_bounds_to_minus_one_and_one(config):
    env = make_env(SPEC, config)
    scaler = BoundsScaler(env.observation_space)
    low, high = env.observation_space.low, env.observation_space.high
    out = scaler(torch.as_tensor(np.stack([low, high, (low + high) / 2])))
    assert out.numpy() == pytest.approx(np.array([[-1.0] * 4, [1.0] * 4, [0.0] * 4]), abs=1e-6)


def test_a_saved_policy_keeps_its_observation_scaling(config):
    assert config["policy"]["scale_observations"]
    env = make_env(SPEC, config)
    model = make_model(SPEC, env, config)
    assert isinstance(model.policy.features_extractor, BoundsScaler)
    buffer = io.BytesIO()
    model.save(buffer)
    loaded = PPO.load(io.BytesIO(buffer.getvalue()), device="cpu")
    obs = np.stack([env.observation_space.sample() for _ in range(16)])
    assert isinstance(loaded.policy.features_extractor, BoundsScaler)
    assert loaded.predict(obs, deterministic=True)[0] == pytest.approx(model.predict(obs, deterministic=True)[0])


def test_raw_observations_are_a_config_switch(config):
    cfg = copy.deepcopy(config)
    cfg["policy"]["scale_observations"] = False
    model = make_model(SPEC, make_env(SPEC, cfg), cfg)
    assert not isinstance(model.policy.features_extractor, BoundsScaler)


def test_without_torchs_argument_checks_a_nan_policy_still_fails_its_run_with_a_clear_error(config):
    """``configure_torch`` turns off torch.distributions' validation for speed; the env's own check
    of the action must then be what stops a diverged policy."""
    configure_torch()
    env = make_env(SPEC, config)
    model = make_model(SPEC, env, config)
    with torch.no_grad():
        for parameter in model.policy.parameters():
            parameter.fill_(float("nan"))
    with pytest.raises(ValueError, match="action must be finite"):
        model.learn(total_timesteps=SPEC.steps)
