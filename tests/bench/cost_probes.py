"""What a cheaper model would cost the task: the probes behind the per-run cost floor (docs/engineering-log.md).

Each probe changes one thing of the stored model, then drives the scripted rule up the three
Table I staircases and the 16 held-out ones and prints the climbs beside the control steps per
second they took (one core, the env's own rate, physics included):

=================  ================================================================================
probe              what changes
=================  ================================================================================
track              ``RobotSpec.wheel_spacing_max``: coarser tracks have fewer axles, each a link
                   and a motor in every engine, and deeper notches between their wheels
timestep           MuJoCo's timestep (``MujocoParams.timestep``), the substeps of a control period
run                nothing: one default/none seed 0 ``train()`` of the stored model, its wall time
                   split into physics, PPO's updates, the policy's inference in the rollouts and
                   the test episodes (timers around those methods; no profiler)
=================  ================================================================================

Run from the repository's root, for example::

    .venv/bin/python tests/bench/cost_probes.py track pybullet 0.06 0.08 0.085
    .venv/bin/python tests/bench/cost_probes.py timestep mujoco 0.012 0.015 0.02
    .venv/bin/python tests/bench/cost_probes.py run mujoco

Nothing here is stored: the model in ``backends/params.py`` and ``core/spec.py`` stays what
the baselines were made with.
"""

from __future__ import annotations

import dataclasses
import functools
import sys
import time
from pathlib import Path

sys.path[:0] = [str(Path(__file__).resolve().parents[2]), str(Path(__file__).resolve().parents[1])]

from helpers import run_episode, scripted  # noqa: E402

from stairbench.backends import geometry  # noqa: E402
from stairbench.backends.params import MUJOCO  # noqa: E402
from stairbench.benchmark.env import TraversalEnv  # noqa: E402
from stairbench.benchmark.runner import load_config  # noqa: E402
from stairbench.core.spec import DEFAULT_ROBOT, TABLE_I, RobotSpec, StairSpec, held_out_stairs  # noqa: E402

CONTROL_PERIOD = load_config().env.control_period


def probe_env(backend: str, stair: StairSpec, robot: RobotSpec, params=None) -> TraversalEnv:
    """The env on ``robot``; with ``params``, its backend is rebuilt with those engine settings."""
    env = TraversalEnv(backend, stair=stair, robot=robot, control_period=CONTROL_PERIOD)
    if params is not None:
        env.backend.close()
        env.backend = type(env.backend)(robot, CONTROL_PERIOD, params)
    return env


def scripted_climbs(backend: str, stairs, robot: RobotSpec, params=None) -> tuple[list[tuple[int, bool]], float]:
    """(control steps, success) of every climb, and control steps per second over all of them."""
    climbs, steps, seconds = [], 0, 0.0
    for stair in stairs:
        env = probe_env(backend, stair, robot, params)
        started = time.perf_counter()
        _, rewards, infos = run_episode(env, scripted(env))
        seconds += time.perf_counter() - started
        steps += len(rewards)
        climbs.append((len(rewards), bool(infos[-1]["success"])))
        env.close()
    return climbs, steps / seconds


def report(label: str, backend: str, robot: RobotSpec, params=None) -> None:
    table, rate = scripted_climbs(backend, TABLE_I.values(), robot, params)
    held_out, held_rate = scripted_climbs(backend, held_out_stairs(robot=robot), robot, params)
    steps = "/".join(str(n) if ok else f"{n} (failed)" for n, ok in table)
    print(
        f"{backend:9s} {label:28s} Table I {steps:18s} {rate:6.0f} /s   "
        f"held-out {sum(ok for _, ok in held_out):2d} of {len(held_out)} {held_rate:6.0f} /s",
        flush=True,
    )


def probe_track(backend: str, spacings: list[float]) -> None:
    for spacing in spacings:
        robot = dataclasses.replace(DEFAULT_ROBOT, wheel_spacing_max=spacing)
        label = f"spacing {spacing} m, {len(geometry.wheels(robot))} axles"
        report(label, backend, robot)


def probe_timestep(backend: str, timesteps: list[float]) -> None:
    if backend != "mujoco":
        raise SystemExit(f"the timestep probe is written for mujoco, got {backend!r}")
    for timestep in timesteps:
        params = dataclasses.replace(MUJOCO, timestep=timestep)
        report(f"timestep {timestep * 1000:g} ms", backend, DEFAULT_ROBOT, params)


def timed(owner, method: str, totals: dict[str, float], part: str) -> None:
    """Wrap ``owner.method`` so that its wall time adds up in ``totals[part]``."""
    inner = getattr(owner, method)

    @functools.wraps(inner)
    def wrapper(*args, **kwargs):
        started = time.perf_counter()
        try:
            return inner(*args, **kwargs)
        finally:
            totals[part] = totals.get(part, 0.0) + time.perf_counter() - started

    setattr(owner, method, wrapper)


def probe_run(backend: str, _values: list[float]) -> None:
    from stable_baselines3 import PPO
    from stable_baselines3.common.buffers import RolloutBuffer
    from stable_baselines3.common.policies import ActorCriticPolicy

    from stairbench.benchmark import training
    from stairbench.benchmark.conditions import grid
    from stairbench.benchmark.learners.protocol import Protocol

    totals: dict[str, float] = {}
    timed(PPO, "train", totals, "PPO's updates")
    timed(ActorCriticPolicy, "forward", totals, "policy inference in the rollouts")
    timed(RolloutBuffer, "add", totals, "rollout buffer")
    timed(Protocol, "_test", totals, "test episodes, physics included")
    spec = grid([backend], ["default"], seeds=1)[0]
    training.configure_torch()
    started = time.perf_counter()
    import torch._dynamo  # noqa: F401  # Adam imports it once per process; a pool worker pays it once

    totals["torch._dynamo import (once per process)"] = time.perf_counter() - started
    out = training.train(spec, load_config().mapping())
    print(
        f"{spec.relpath}: train() {out['wall_seconds']:.2f} s, physics {out['physics_seconds']:.2f} s "
        f"(learning and test episodes)"
    )
    for part, seconds in totals.items():
        print(f"  {part:40s} {seconds:6.2f} s")


PROBES = {"track": probe_track, "timestep": probe_timestep, "run": probe_run}


def main(argv: list[str]) -> None:
    if len(argv) < 2 or argv[0] not in PROBES or (argv[0] != "run" and len(argv) < 3):
        raise SystemExit("usage: cost_probes.py {track,timestep} BACKEND VALUE [VALUE ...] | run BACKEND")
    PROBES[argv[0]](argv[1], [float(v) for v in argv[2:]])


if __name__ == "__main__":
    main(sys.argv[1:])
