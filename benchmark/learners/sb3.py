"""The built-in learners, from stable-baselines3: ``ppo`` (the paper's), ``sac`` and ``td3``.

Each trains SB3's algorithm with a logger that writes nothing (SB3's default one makes an
``SB3-<date>`` directory in the temporary directory for every run, and the run's numbers are in its
metrics already) and a callback that hands every step and every pause between updates to the
protocol.  Their configurations are the YAML files of ``benchmark/configs``, each value commented
with its source.  stable-baselines3 and torch are imported only when a learner is used, so the
registry itself loads quickly.
"""

from __future__ import annotations

from importlib import resources

import numpy as np
import yaml

from stairbench.benchmark.learners import register_learner


def packaged(name: str) -> dict:
    """A configuration shipped in ``benchmark/configs``, by name."""
    text = resources.files("stairbench.benchmark").joinpath("configs", f"{name}.yaml").read_text()
    return yaml.safe_load(text)


def ppo_explore(rng: np.random.Generator) -> np.ndarray:
    """PPO's initial policy: N(0, 1) in the normalised action space (log_std_init 0 and a near-zero
    initial mean), clipped to the action box as the env clips it."""
    return np.clip(rng.normal(0.0, 1.0, size=2), -1.0, 1.0)


def protocol_callback(protocol, updates):
    """An SB3 callback that reports to ``protocol``; ``updates(model)`` counts the policy updates."""
    from stable_baselines3.common.callbacks import BaseCallback

    class ProtocolCallback(BaseCallback):
        def _on_step(self) -> bool:
            for info in self.locals["infos"]:
                protocol.after_step(info, updates(self.model))
            return True

        def _on_rollout_start(self) -> None:
            protocol.between_updates(self.model.policy, updates(self.model))

        def _on_training_end(self) -> None:
            protocol.finish(self.model.policy, updates(self.model))

    return ProtocolCallback()


def action_noise(spec: dict | None, n_actions: int = 2):
    """SB3's exploration noise from a configuration's ``action_noise: {type: normal |
    ornstein-uhlenbeck, std: s}`` (rl-zoo3's two kinds), or None."""
    if spec is None:
        return None
    from stable_baselines3.common.noise import NormalActionNoise, OrnsteinUhlenbeckActionNoise

    kinds = {"normal": NormalActionNoise, "ornstein-uhlenbeck": OrnsteinUhlenbeckActionNoise}
    if not (isinstance(spec, dict) and spec.get("type") in kinds and isinstance(spec.get("std"), (int, float))):
        raise ValueError(f"action_noise must be {{type: {' | '.join(kinds)}, std: a number}}, got {spec!r}")
    return kinds[spec["type"]](mean=np.zeros(n_actions), sigma=float(spec["std"]) * np.ones(n_actions))


def learn(algorithm, env, protocol, config: dict, seed: int, section: str, policy_kwargs: dict, updates):
    """Train SB3's ``algorithm`` with the config's ``section`` of hyperparameters; return its policy."""
    from stable_baselines3.common.logger import Logger

    hyperparameters = dict(config[section])
    if "action_noise" in hyperparameters:
        hyperparameters["action_noise"] = action_noise(hyperparameters["action_noise"])
    model = algorithm(
        "MlpPolicy", env, seed=seed, device="cpu", verbose=0, policy_kwargs=policy_kwargs, **hyperparameters
    )
    model.set_logger(Logger(folder=None, output_formats=[]))
    model.learn(total_timesteps=protocol.budget, callback=protocol_callback(protocol, updates))
    return model.policy


def observation_extractor(policy: dict):
    from stable_baselines3.common.torch_layers import FlattenExtractor

    from stairbench.benchmark.networks import BoundsScaler

    return BoundsScaler if policy["scale_observations"] else FlattenExtractor


def ppo_kwargs(config: dict) -> dict:
    from stairbench.benchmark.networks import activation, checked_arch

    policy = config["policy"]
    arch = checked_arch(policy)
    value = checked_arch(policy, "value_net_arch") if "value_net_arch" in policy else arch
    return dict(
        net_arch=dict(pi=arch, vf=value),
        activation_fn=activation(policy),
        ortho_init=policy["ortho_init"],
        log_std_init=policy["log_std_init"],
        features_extractor_class=observation_extractor(policy),
    )


def off_policy_kwargs(config: dict) -> dict:
    """The actor gets the configured layers, and each critic too unless ``critic_net_arch`` gives its own
    (SB3's ``net_arch`` for pi and qf)."""
    from stairbench.benchmark.networks import activation, checked_arch

    policy = config["policy"]
    arch = checked_arch(policy)
    critic = checked_arch(policy, "critic_net_arch") if "critic_net_arch" in policy else arch
    return dict(
        net_arch=dict(pi=arch, qf=critic),
        activation_fn=activation(policy),
        features_extractor_class=observation_extractor(policy),
    )


class NoOptimizer:
    """What a rebuilt policy gets for an optimizer: it only acts.  SB3 builds one with every policy,
    and torch's first optimizer imports its compiler, about 3 s of every command that reads a
    stored policy (``evaluate``, ``render``)."""

    def __init__(self, params, **kwargs):
        del params, kwargs


def build_ppo(config, observation_space, action_space):
    from stable_baselines3.common.policies import ActorCriticPolicy

    kwargs = {**ppo_kwargs(config), "optimizer_class": NoOptimizer}
    return ActorCriticPolicy(observation_space, action_space, lambda _: 0.0, **kwargs)


def build_sac(config, observation_space, action_space):
    from stable_baselines3.sac.policies import SACPolicy

    kwargs = {**off_policy_kwargs(config), "optimizer_class": NoOptimizer}
    return SACPolicy(observation_space, action_space, lambda _: 0.0, **kwargs)


def build_td3(config, observation_space, action_space):
    from stable_baselines3.td3.policies import TD3Policy

    kwargs = {**off_policy_kwargs(config), "optimizer_class": NoOptimizer}
    return TD3Policy(observation_space, action_space, lambda _: 0.0, **kwargs)


def ppo_overshoot(config: dict, budget: int) -> int:
    """SB3's PPO completes the rollout in which the budget falls: 10,000 steps at n_steps 128 are 10,112."""
    n_steps = int(config["ppo"].get("n_steps", 2048))
    return -budget % n_steps


@register_learner(
    "ppo",
    configs={"ppo2": packaged("ppo2"), "sb3": packaged("sb3")},
    build_policy=build_ppo,
    explore=ppo_explore,
    overshoot=ppo_overshoot,
)
def train_ppo(env, protocol, config: dict, seed: int):
    """PPO: a policy update after every ``n_steps`` of data, each of ``n_epochs`` passes."""
    from stable_baselines3 import PPO

    return learn(
        PPO,
        env,
        protocol,
        config,
        seed,
        "ppo",
        ppo_kwargs(config),
        updates=lambda model: model._n_updates // model.n_epochs,
    )


def off_policy_overshoot(section: str):
    """SB3's off-policy learners collect ``train_freq`` steps between updates, the last batch whole."""

    def overshoot(config: dict, budget: int) -> int:
        return -budget % int(config[section].get("train_freq", 1))

    return overshoot


@register_learner(
    "sac", configs={"sac": packaged("sac")}, build_policy=build_sac, overshoot=off_policy_overshoot("sac")
)
def train_sac(env, protocol, config: dict, seed: int):
    """SAC: one gradient step per environment step after ``learning_starts``; an update is one step."""
    from stable_baselines3 import SAC

    return learn(
        SAC, env, protocol, config, seed, "sac", off_policy_kwargs(config), updates=lambda model: model._n_updates
    )


@register_learner(
    "td3", configs={"td3": packaged("td3")}, build_policy=build_td3, overshoot=off_policy_overshoot("td3")
)
def train_td3(env, protocol, config: dict, seed: int):
    """TD3: as SAC, with the actor updated every ``policy_delay`` critic steps; an update is a critic step."""
    from stable_baselines3 import TD3

    return learn(
        TD3, env, protocol, config, seed, "td3", off_policy_kwargs(config), updates=lambda model: model._n_updates
    )
