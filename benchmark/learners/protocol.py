"""The paper's protocol, the same for every learner: learning episodes recorded, test rounds on Table I.

A learner reports each environment step to :class:`Protocol` and offers it the current policy
between updates; the protocol records every learning episode that ends, and runs a test round (the
deterministic policy on each Table I staircase) when one is due.  A configuration's ``test``
section sets when, in one of two units:

==============================  =========================================================================
``test`` keys                   a round is due between updates ...
==============================  =========================================================================
``first_timestep``,             once ``first_timestep``, then each further ``every_timesteps``
``every_timesteps``             environment steps have been spent (``sac``, ``td3``, plugins)
``first_update``,               after update ``first_update`` and then every ``every_updates``
``every_updates``               updates (PPO's configurations, as the paper states it)
==============================  =========================================================================

Under ``ppo2`` (128 steps per update) the update schedule falls on the time steps of the
timestep schedule that every other learner uses, 128 and then every 1,024 (updates 1, 9, ..., 73),
so every learner's Fig. 5b shares its x axis.  A last round follows the last update.
"""

from __future__ import annotations

from stairbench.benchmark.conditions import RunSpec
from stairbench.benchmark.env import TraversalEnv
from stairbench.benchmark.learners import check_schedule
from stairbench.benchmark.spec import TABLE_I
from stairbench.benchmark.tasks import get_task

def make_env(spec: RunSpec, config: dict, stair=None, render_mode: str | None = None) -> TraversalEnv:
    return TraversalEnv(backend=spec.backend, reward=spec.condition.reward, noise=spec.condition.noise,
                         stair=stair, render_mode=render_mode, task=spec.task, **config["env"])


def run_test_episode(policy, env: TraversalEnv, seed: int, on_state=None, stair=None) -> dict:
    """The deterministic policy on one staircase (``stair``, or the env's own); ``on_state()`` is
    called after the reset and after every step (``stairbench render`` grabs its frames there)."""
    obs, _ = env.reset(seed=seed, options={"stair": stair})
    while True:
        if on_state:
            on_state()
        action, _ = policy.predict(obs, deterministic=True)
        obs, _, terminated, truncated, info = env.step(action)
        if terminated or truncated:
            if on_state:
                on_state()
            return info["episode_stats"]


class Protocol:
    """Rows of one run's learning episodes and test rounds (columns ``training.COLUMNS``).

    ===================================  ==============================================================
    the learner calls                    when
    ===================================  ==============================================================
    ``after_step(info, updates)``        after every environment step, with that step's ``info``
    ``between_updates(policy, updates)`` whenever the policy may be tested: before each update's
                                         data collection (on-policy) or each environment step (off-policy)
    ``finish(policy, updates)``          once, after the last update
    ===================================  ==============================================================

    ``updates`` is the learner's own count of policy updates, recorded beside each row.
    """

    def __init__(self, spec: RunSpec, config: dict):
        self.spec = spec
        self.budget = spec.steps
        self.test = dict(config["test"])
        check_schedule(self.test, "the run's configuration")
        self.test_envs = {name: make_env(spec, config, stair) for name, stair in TABLE_I.items()}
        self.metrics = get_task(spec.task).episode_metrics
        self.rows: list[tuple] = []
        self.timesteps = 0
        self.updates = 0
        self.episodes = 0
        self.tested_at: list[tuple[int, int]] = []  # (updates, timesteps) of each test round
        self.last_test_returns: list[float] = []

    @property
    def done(self) -> bool:
        """Whether the learner has spent its budget of environment steps."""
        return self.timesteps >= self.budget

    def _row(self, phase, stair, episode, metric, value):
        c = self.spec.condition
        self.rows.append((self.spec.backend, c.reward, c.noise, self.spec.seed, phase, stair, episode,
                          self.updates, self.timesteps, metric, float(value)))

    def after_step(self, info: dict, updates: int) -> None:
        self.timesteps += 1
        self.updates = updates
        stats = info.get("episode_stats")
        if stats is None:
            return
        for metric in self.metrics:
            self._row("learn", "random", self.episodes, metric, stats[metric])
        self._row("learn", "random", self.episodes, "stair_rise", info["stair_rise"])
        self._row("learn", "random", self.episodes, "stair_angle", info["stair_angle"])
        self.episodes += 1

    def due(self) -> bool:
        if "first_update" in self.test:
            u, first, every = self.updates, self.test["first_update"], self.test["every_updates"]
            done = {t[0] for t in self.tested_at}
            return u not in done and (u == first or (u > first and (u - first) % every == 0))
        rounds = sum(1 for _, t in self.tested_at if t >= self.test["first_timestep"])
        return self.timesteps >= self.test["first_timestep"] + rounds * self.test["every_timesteps"]

    def between_updates(self, policy, updates: int) -> None:
        self.updates = updates
        if self.due():
            self._test(policy)

    def finish(self, policy, updates: int) -> None:
        self.updates = updates
        if not self.tested_at or self.tested_at[-1] != (self.updates, self.timesteps):
            self._test(policy)

    def _test(self, policy) -> None:
        index = len(self.tested_at)
        self.tested_at.append((self.updates, self.timesteps))
        self.last_test_returns = []
        for name, env in self.test_envs.items():
            stats = run_test_episode(policy, env, seed=10_000 * (self.spec.seed + 1) + index)
            self.last_test_returns.append(stats["return"])
            for metric in self.metrics:
                self._row("test", name, index, metric, stats[metric])

    @property
    def physics_seconds(self) -> float:
        return sum(e.physics_seconds for e in self.test_envs.values())

    def close(self) -> None:
        for env in self.test_envs.values():
            env.close()
