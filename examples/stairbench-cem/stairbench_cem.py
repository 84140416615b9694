"""An example stairbench learner: the cross-entropy method over a linear policy.

Each generation samples ``population`` parameter vectors around a Gaussian's mean, scores each by
one learning episode's return, and moves the Gaussian to the ``elite`` best.  The protocol tests
the mean's policy; ``stairbench run --learner cem`` trains it like any other learner.

Every ``stairbench`` command loads the installed plugins, ``analyze`` and ``list`` too, so torch is
imported only when the learner is used, as the built-in learners do.
"""

import functools

import numpy as np

from stairbench.benchmark.learners import register_learner

CONFIG = {
    "cem": {"population": 8, "elite": 2, "initial_std": 0.5, "minimum_std": 0.05},
    "env": {"control_period": 0.3, "max_steps": 100},  # the paper's episode, as every learner's
    "test": {"first_timestep": 128, "every_timesteps": 1024},  # the protocol's test rounds
    "evaluation": {"grid": 4},
}


@functools.cache
def linear_policy_class():
    import torch

    class LinearPolicy(torch.nn.Module):
        """Action = tanh(W x + b), x the observation mapped from its bounds to [-1, 1]."""

        def __init__(self, observation_space, action_space):
            super().__init__()
            low, high = (
                torch.as_tensor(bound, dtype=torch.float32) for bound in (observation_space.low, observation_space.high)
            )
            self.register_buffer("centre", (high + low) / 2)
            self.register_buffer("half_range", (high - low) / 2)
            self.linear = torch.nn.Linear(observation_space.shape[0], action_space.shape[0])

        @torch.no_grad()
        def predict(self, obs, deterministic=True):
            x = (torch.as_tensor(obs, dtype=torch.float32) - self.centre) / self.half_range
            return torch.tanh(self.linear(x)).numpy(), None

    return LinearPolicy


def build_policy(config, observation_space, action_space):
    return linear_policy_class()(observation_space, action_space)


def episode(env, policy, tested, protocol, updates):
    """One learning episode of ``policy`` (cut short when the budget ends); between its steps the
    protocol may test ``tested``, the search's mean."""
    obs, _ = env.reset()
    total = 0.0
    while not protocol.done:
        obs, reward, terminated, truncated, info = env.step(policy.predict(obs)[0])
        total += reward
        protocol.after_step(info, updates)
        protocol.between_updates(tested, updates)
        if terminated or truncated:
            break
    return total


@register_learner("cem", configs={"cem": CONFIG}, build_policy=build_policy)
def train(env, protocol, config, seed):
    import torch

    settings, rng = config["cem"], np.random.default_rng(seed)
    torch.manual_seed(seed)
    env.reset(seed=seed)
    candidate, mean_policy = (build_policy(config, env.observation_space, env.action_space) for _ in range(2))
    mean = torch.nn.utils.parameters_to_vector(mean_policy.parameters()).detach().numpy()
    std = np.full_like(mean, settings["initial_std"])
    updates = 0
    while not protocol.done:
        samples = mean + std * rng.standard_normal((settings["population"], mean.size))
        scores = []
        for theta in samples:
            if protocol.done:
                break
            torch.nn.utils.vector_to_parameters(torch.as_tensor(theta, dtype=torch.float32), candidate.parameters())
            scores.append(episode(env, candidate, mean_policy, protocol, updates))
        if len(scores) < len(samples):  # the budget ended inside this generation
            break
        elite = samples[np.argsort(scores)[-settings["elite"] :]]
        mean, std = elite.mean(axis=0), np.maximum(elite.std(axis=0), settings["minimum_std"])
        torch.nn.utils.vector_to_parameters(torch.as_tensor(mean, dtype=torch.float32), mean_policy.parameters())
        updates += 1
    protocol.finish(mean_policy, updates)
    return mean_policy
