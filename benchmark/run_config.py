"""A run's configuration, as the runner holds it.

A configuration (``benchmark/configs/*.yaml``, or a learner plugin's) has the learner's own
sections (``ppo:``, ``sac:``, ``policy:``), kept as plain mappings, as rl-zoo3 keeps its
hyperparameters, and three sections that every run reads, each a frozen, validated object here:

==============  =====================  ===============================================================
section         object                 what it fixes
==============  =====================  ===============================================================
``env``         :class:`EnvSection`    the episode: seconds of physics per action, the horizon
``test``        :class:`TestSchedule`  when the protocol's test rounds fall, in time steps or updates
``evaluation``  :class:`Evaluation`    the held-out grid's side, and the engines a final policy is
                                       evaluated in (which decide rows, not numbers: not hashed)
==============  =====================  ===============================================================

:meth:`RunConfig.payload` is everything that decides a run's numbers; its hash names the run's
configuration in its manifest, and a completed run counts as done only under the same hash.
A learner is given :meth:`RunConfig.mapping`, the plain mapping it was registered with.
"""

from __future__ import annotations

import copy
from collections.abc import Mapping
from dataclasses import dataclass, replace
from typing import Any

from stairbench.benchmark.conditions import RunSpec
from stairbench.benchmark.learners import DEFAULT_LEARNER, ENV_KEYS, check_config
from stairbench.benchmark.tasks import get_task
from stairbench.core.robots import DEFAULT_ROBOT_NAME, get_robot

OWN_KEYS = ("name", "learner", "plugins")  # a configuration's keys that are not sections


@dataclass(frozen=True)
class EnvSection:
    control_period: float  # s of physics per action
    max_steps: int  # an episode's horizon, in actions

    def as_dict(self) -> dict[str, Any]:
        return {"control_period": self.control_period, "max_steps": self.max_steps}


@dataclass(frozen=True)
class TestSchedule:
    """The first test round and the spacing of the others, in ``unit``: ``timestep`` (the
    protocol's own clock) or ``update`` (the learner's count)."""

    first: int
    every: int
    unit: str

    @classmethod
    def of(cls, section: Mapping[str, int]) -> TestSchedule:
        unit = "timestep" if "first_timestep" in section else "update"
        return cls(section[f"first_{unit}"], section[f"every_{unit}s"], unit)

    def as_dict(self) -> dict[str, int]:
        return {f"first_{self.unit}": self.first, f"every_{self.unit}s": self.every}


@dataclass(frozen=True)
class Evaluation:
    grid: int  # the held-out grid's side
    backends: tuple[str, ...] | None = None  # None: every registered engine

    def as_dict(self) -> dict[str, Any]:
        return {"grid": self.grid, **({"backends": list(self.backends)} if self.backends is not None else {})}


@dataclass(frozen=True)
class RunConfig:
    """One configuration of one learner, with the runs' additions (plugins, evaluation engines)."""

    name: str | None
    learner: str
    env: EnvSection
    test: TestSchedule
    evaluation: Evaluation
    sections: Mapping[str, Mapping[str, Any]]  # the learner's own and ``policy``, as written
    plugins: tuple[str, ...] = ()

    @classmethod
    def parse(cls, config: Mapping[str, Any], where: str | None = None) -> RunConfig:
        """A configuration mapping (what a learner registers, or a YAML file holds), checked
        section by section: an error names the section and the learner."""
        learner = config.get("learner", DEFAULT_LEARNER)
        name = config.get("name")
        body = {k: v for k, v in config.items() if k not in OWN_KEYS}
        check_config(learner, where or str(name), body)
        missing = [k for k in ENV_KEYS if k not in body["env"]]
        if missing:
            raise ValueError(
                f"configuration {where or name!r} of learner {learner!r}: its env section lacks {', '.join(missing)}"
            )
        evaluation = body["evaluation"]
        backends = evaluation.get("backends")
        return cls(
            name=name,
            learner=learner,
            env=EnvSection(**body["env"]),
            test=TestSchedule.of(body["test"]),
            evaluation=Evaluation(evaluation["grid"], None if backends is None else tuple(backends)),
            sections={k: copy.deepcopy(v) for k, v in body.items() if k not in ("env", "test", "evaluation")},
            plugins=tuple(config.get("plugins") or ()),
        )

    def mapping(self) -> dict[str, Any]:
        """The configuration as the learner reads it: a fresh mapping of every section."""
        out: dict[str, Any] = copy.deepcopy(dict(self.sections))
        out.update(env=self.env.as_dict(), test=self.test.as_dict(), evaluation=self.evaluation.as_dict())
        if self.name is not None:
            out["name"] = self.name
        if self.learner != DEFAULT_LEARNER:
            out["learner"] = self.learner
        if self.plugins:
            out["plugins"] = list(self.plugins)
        return out

    def payload(self, spec: RunSpec) -> dict[str, Any]:
        """Everything that decides ``spec``'s numbers.  The configuration's name and the plugins to
        load are not among them (the manifest records them apart, and the code of each reward,
        noise level, backend and learner by its hash), nor are the engines its final policy is
        evaluated in: they decide which rows ``evaluation.csv`` holds, and ``stairbench evaluate``
        adds more later.  The learner is named unless it is ``ppo``, so that a PPO run's hash is
        what it was before learners were a choice; likewise the task unless it is ``ascent``, and the
        robot's name unless it is ``default`` (its figures are always there)."""
        if spec.learner != self.learner:
            raise ValueError(
                f"run {spec.relpath} is learner {spec.learner!r}'s, but its configuration "
                f"{self.name!r} is {self.learner!r}'s"
            )
        payload: dict[str, Any] = {
            "backend": spec.backend,
            "reward": spec.condition.reward,
            "noise": spec.condition.noise,
            "seed": spec.seed,
            "steps": spec.steps,
            "robot": get_robot(spec.robot).hash_fields(),
            **copy.deepcopy(dict(self.sections)),
            "env": self.env.as_dict(),
            "test": self.test.as_dict(),
            "evaluation": {"grid": self.evaluation.grid},
        }
        if self.learner != DEFAULT_LEARNER:
            payload["learner"] = self.learner
        if spec.robot != DEFAULT_ROBOT_NAME:
            payload["robot_name"] = spec.robot
        payload.update(get_task(spec.task).hash_payload())
        return payload

    def with_evaluation(self, grid: int | None = None, backends: list[str] | None = None) -> RunConfig:
        """The same configuration, its final policies evaluated on a grid of side ``grid`` and in
        ``backends`` (each None: as it was)."""
        evaluation = Evaluation(
            self.evaluation.grid if grid is None else grid,
            self.evaluation.backends if backends is None else tuple(backends),
        )
        check_config(self.learner, str(self.name), {**self.mapping_of_sections(), "evaluation": evaluation.as_dict()})
        return replace(self, evaluation=evaluation)

    def with_sections(self, **sections: Mapping[str, Any]) -> RunConfig:
        """The same configuration with other hyperparameter sections (``ppo={...}``), checked."""
        merged = {**self.sections, **sections}
        check_config(self.learner, str(self.name), {**self.mapping_of_sections(), **merged})
        return replace(self, sections=merged)

    def with_plugins(self, plugins: list[str]) -> RunConfig:
        return replace(self, plugins=tuple(plugins))

    def mapping_of_sections(self) -> dict[str, Any]:
        return {k: v for k, v in self.mapping().items() if k not in OWN_KEYS}
