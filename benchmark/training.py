"""One PPO run as the paper measures it: learning episodes, and deterministic tests on Table I.

``train(spec, config)`` returns the run's tidy rows and its policy; it writes nothing, so the same
function serves a local process pool and a Ray cluster, and only the driver touches the disk.
"""

from __future__ import annotations

import os
import sys
import tempfile
import time

import numpy as np
import torch
from stable_baselines3 import PPO
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.logger import Logger

from stairbench.benchmark.conditions import RunSpec
from stairbench.benchmark.env import StairClimbEnv
from stairbench.benchmark.policies import policy_kwargs, policy_to_bytes
from stairbench.benchmark.spec import TABLE_I

COLUMNS = ["backend", "reward", "noise", "seed", "phase", "stair", "episode", "update", "timestep",
           "metric", "value"]
EPISODE_METRICS = ("return", "instability", "instability_chassis", "projection", "projection_incline", "success",
                   "length", "progress")


def make_env(spec: RunSpec, config: dict, stair=None, render_mode: str | None = None) -> StairClimbEnv:
    return StairClimbEnv(backend=spec.backend, reward=spec.condition.reward, noise=spec.condition.noise,
                         stair=stair, render_mode=render_mode, **config["env"])


def make_model(spec: RunSpec, env: StairClimbEnv, config: dict) -> PPO:
    """PPO with a logger that writes nothing: SB3's default one makes an ``SB3-<date>`` directory in
    the temporary directory for every run, and the run's numbers are in its metrics already."""
    model = PPO("MlpPolicy", env, seed=spec.seed, device="cpu", verbose=0, policy_kwargs=policy_kwargs(config),
                **config["ppo"])
    model.set_logger(Logger(folder=None, output_formats=[]))
    return model


def run_test_episode(model: PPO, env: StairClimbEnv, seed: int, on_state=None, stair=None) -> dict:
    """The deterministic policy on one staircase (``stair``, or the env's own); ``on_state()`` is
    called after the reset and after every step (``stairbench render`` grabs its frames there)."""
    obs, _ = env.reset(seed=seed, options={"stair": stair})
    while True:
        if on_state:
            on_state()
        action, _ = model.predict(obs, deterministic=True)
        obs, _, terminated, truncated, info = env.step(action)
        if terminated or truncated:
            if on_state:
                on_state()
            return info["episode_stats"]


class PaperMetrics(BaseCallback):
    """Records every learning episode, and tests after update 1 and then every 8 updates."""

    def __init__(self, spec: RunSpec, config: dict):
        super().__init__()
        self.spec = spec
        self.first, self.every = config["test"]["first_update"], config["test"]["every_updates"]
        self.test_envs = {name: make_env(spec, config, stair) for name, stair in TABLE_I.items()}
        self.rows: list[tuple] = []
        self.episodes = 0
        self.tests_done: list[int] = []
        self.last_test_returns: list[float] = []

    @property
    def updates(self) -> int:
        return self.model._n_updates // self.model.n_epochs

    def _row(self, phase, stair, episode, metric, value):
        c = self.spec.condition
        self.rows.append((self.spec.backend, c.reward, c.noise, self.spec.seed, phase, stair, episode,
                          self.updates, self.num_timesteps, metric, float(value)))

    def _on_step(self) -> bool:
        for info in self.locals["infos"]:
            stats = info.get("episode_stats")
            if stats is None:
                continue
            for metric in EPISODE_METRICS:
                self._row("learn", "random", self.episodes, metric, stats[metric])
            self._row("learn", "random", self.episodes, "stair_rise", info["stair_rise"])
            self._row("learn", "random", self.episodes, "stair_angle", info["stair_angle"])
            self.episodes += 1
        return True

    def _due(self, u: int) -> bool:
        return u not in self.tests_done and (u == self.first or (u > self.first and (u - self.first) % self.every == 0))

    def _test(self) -> None:
        index = len(self.tests_done)
        self.tests_done.append(self.updates)
        self.last_test_returns = []
        for name, env in self.test_envs.items():
            stats = run_test_episode(self.model, env, seed=10_000 * (self.spec.seed + 1) + index)
            self.last_test_returns.append(stats["return"])
            for metric in EPISODE_METRICS:
                self._row("test", name, index, metric, stats[metric])

    def _on_rollout_start(self) -> None:
        if self._due(self.updates):
            self._test()

    def _on_training_end(self) -> None:
        if not self.tests_done or self.tests_done[-1] != self.updates:
            self._test()

    @property
    def physics_seconds(self) -> float:
        return sum(e.physics_seconds for e in self.test_envs.values())


def configure_torch() -> None:
    """Torch for one run in one worker: one thread (the runs are the parallelism), and no argument
    checks in torch.distributions, which validate every step's Gaussian and change no number (a
    NaN in the policy still fails its run, with the env's error for a non-finite action)."""
    torch.set_num_threads(1)
    torch.distributions.Distribution.set_default_validate_args(False)
    import_torch_compiler_in_scratch()


def import_torch_compiler_in_scratch() -> None:
    """torch's optimisers import ``torch._dynamo`` on their first step, and its import makes an
    inductor cache directory, ``torchinductor_<user>``, in the temporary directory.  Nothing here
    compiles, so it is imported once with that cache in a scratch directory, removed right after."""
    if "torch._dynamo" in sys.modules:
        return
    previous = os.environ.get("TORCHINDUCTOR_CACHE_DIR")
    with tempfile.TemporaryDirectory(prefix="stairbench-torch-") as scratch:
        os.environ["TORCHINDUCTOR_CACHE_DIR"] = scratch
        try:
            import torch._dynamo  # noqa: F401
        finally:
            if previous is None:
                os.environ.pop("TORCHINDUCTOR_CACHE_DIR", None)
            else:
                os.environ["TORCHINDUCTOR_CACHE_DIR"] = previous


def train(spec: RunSpec, config: dict) -> dict:
    """Run PPO for ``spec.steps`` steps; return rows, the policy as safetensors bytes and timings."""
    configure_torch()
    started = time.perf_counter()
    env = make_env(spec, config)
    model = make_model(spec, env, config)
    metrics = PaperMetrics(spec, config)
    model.learn(total_timesteps=spec.steps, callback=metrics)
    physics = env.physics_seconds + metrics.physics_seconds
    for e in [env, *metrics.test_envs.values()]:
        e.close()
    return {
        "rows": metrics.rows,
        "policy": policy_to_bytes(model.policy),
        "wall_seconds": time.perf_counter() - started,
        "physics_seconds": physics,
        "learn_episodes": metrics.episodes,
        "updates": metrics.updates,
        "tests": len(metrics.tests_done),
        "final_test_return": float(np.mean(metrics.last_test_returns)),
    }
