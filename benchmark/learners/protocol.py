"""The paper's protocol, the same for every learner: learning episodes recorded, test rounds on Table I.

A learner reports each environment step to :class:`Protocol` and offers it the current policy
between updates; the protocol records every learning episode that ends, and runs a test round (the
deterministic policy on each Table I staircase) when one is due.  A configuration's ``test``
section sets when, in one of two units:

==============================  =========================================================================
``test`` keys                   a round is run ...
==============================  =========================================================================
``first_timestep``,             at time step ``first_timestep`` and every ``every_timesteps`` after it,
``every_timesteps``             by construction (``sac``, ``td3``, plugins): when the learner offers its
                                policy at that step, or else when it reports the next step, with the
                                policy it last offered (:meth:`Protocol.after_step`)
``first_update``,               after update ``first_update`` and then every ``every_updates``
``every_updates``               updates, as the learner counts them (PPO's configurations, as the
                                paper states it)
==============================  =========================================================================

Under ``ppo2`` (128 steps per update) the update schedule falls on the time steps of the
timestep schedule that every other learner uses, 128 and then every 1,024 (updates 1, 9, ..., 73),
so every learner's Fig. 5b shares its x axis.  A last round follows the last update.

``updates`` is the one word for the learner's own counter of its policy updates, as it counts them
(PPO: one per rollout's optimisation; SAC and TD3: one per gradient step); it is recorded beside
every row (``update``) and schedules nothing but an update schedule's rounds.  The budget is
enforced: a learner that reports a step beyond ``budget`` plus the remainder of a rollout it
declared (:attr:`Learner.overshoot`; PPO's last rollout of 128 ends 112 steps past 10,000) is
stopped with a :class:`ProtocolError` that names it.
"""

from __future__ import annotations

from stairbench.benchmark.conditions import RunSpec
from stairbench.benchmark.env import TraversalEnv
from stairbench.benchmark.learners import check_schedule, get_learner
from stairbench.benchmark.tasks import get_task
from stairbench.core.robots import get_robot
from stairbench.core.spec import table_one

# The protocol's time steps of the test rounds, those of ppo2's update schedule: every learner's
# test rounds fall here unless its configuration states them in its own updates (the paper's PPO)
TIMESTEP_SCHEDULE = {"first_timestep": 128, "every_timesteps": 1024}


class ProtocolError(RuntimeError):
    """A learner that did not keep to the protocol: it is named, and its run fails."""


def make_env(spec: RunSpec, config: dict, stair=None, render_mode: str | None = None) -> TraversalEnv:
    return TraversalEnv(
        backend=spec.backend,
        reward=spec.condition.reward,
        noise=spec.condition.noise,
        stair=stair,
        render_mode=render_mode,
        task=spec.task,
        robot=get_robot(spec.robot),
        **config["env"],
    )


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

    def __init__(self, spec: RunSpec, config: dict, tests: bool = True):
        self.spec = spec
        self.budget = spec.steps
        self.test = dict(config["test"])
        check_schedule(self.test, "the run's configuration")
        self.limit = self.budget + get_learner(spec.learner).overshoot(config, self.budget)
        self.policy = None  # the policy the learner last offered, which a round due by time step tests
        # tests=False: the budget and the learning episodes only, no round on Table I (``stairbench tune``)
        self.tests = tests
        table = table_one(get_robot(spec.robot))
        self.test_envs = {name: make_env(spec, config, stair) for name, stair in table.items()} if tests else {}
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
        self.rows.append(
            (
                self.spec.backend,
                c.reward,
                c.noise,
                self.spec.seed,
                phase,
                stair,
                episode,
                self.updates,
                self.timesteps,
                metric,
                float(value),
            )
        )

    def after_step(self, info: dict, updates: int) -> None:
        if (
            self.tests
            and "first_timestep" in self.test
            and self.scheduled(self.timesteps)
            and not self.tested_at_step(self.timesteps)
        ):
            self._test_offered()  # the learner stepped on past a scheduled step without offering its policy
        if self.timesteps >= self.limit:
            raise ProtocolError(
                f"learner {self.spec.learner!r} reported step {self.timesteps + 1} of a budget of "
                f"{self.budget} (its declared overshoot allows {self.limit - self.budget} more): "
                "a learner stops at its budget"
            )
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

    def scheduled(self, timestep: int) -> bool:
        """Whether the timestep schedule has a round at ``timestep``."""
        first, every = self.test["first_timestep"], self.test["every_timesteps"]
        return timestep == first or (timestep > first and (timestep - first) % every == 0)

    def tested_at_step(self, timestep: int) -> bool:
        return any(t == timestep for _, t in self.tested_at)

    def due(self) -> bool:
        if "first_update" in self.test:
            u, first, every = self.updates, self.test["first_update"], self.test["every_updates"]
            done = {t[0] for t in self.tested_at}
            return u not in done and (u == first or (u > first and (u - first) % every == 0))
        return self.scheduled(self.timesteps) and not self.tested_at_step(self.timesteps)

    def between_updates(self, policy, updates: int) -> None:
        self.updates = updates
        self.policy = policy
        if self.tests and self.due():
            self._test(policy)

    def _test_offered(self) -> None:
        if self.policy is None:
            raise ProtocolError(
                f"learner {self.spec.learner!r} reached time step {self.timesteps}, where a test round "
                "is scheduled, without offering a policy (Protocol.between_updates)"
            )
        self._test(self.policy)

    def finish(self, policy, updates: int) -> None:
        self.updates = updates
        if self.tests and (not self.tested_at or self.tested_at[-1] != (self.updates, self.timesteps)):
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
