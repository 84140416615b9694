"""Control steps per second of each env and of its engine's bare stepping loop, on one trajectory.

The scripted controller's climb of the medium staircase is recorded once; the env benchmark replays
its actions through ``env.step`` and the raw benchmark replays its flipper targets straight into the
engine (``mj_step`` / ``stepSimulation`` for the same substeps, with the same flipper speed limit),
so both simulate the same contacts.
"""

import numpy as np
import pytest

from backends.mujoco.backend import ramped_steps
from backends.pybullet.quiet import pybullet as p
from benchmark.env import StairClimbEnv
from benchmark.spec import TABLE_I
from helpers import ALL_BACKENDS, run_episode, scripted

ROUNDS = 600


def recorded_climb(backend: str):
    env = StairClimbEnv(backend=backend, stair=TABLE_I["medium"])
    observations, _, _ = run_episode(env, scripted(env))
    controller = scripted(env)
    actions = [controller(o) for o in observations[:-1]]
    return env, actions


def cycling(actions, step, reset):
    state = {"i": 0}

    def one_control_step():
        if state["i"] == len(actions):
            reset()
            state["i"] = 0
        step(actions[state["i"]])
        state["i"] += 1

    return one_control_step


@pytest.mark.parametrize("backend", ALL_BACKENDS)
def test_env_control_steps(benchmark, record_rate, backend):
    env, actions = recorded_climb(backend)
    env.reset(seed=0)
    benchmark.pedantic(cycling(actions, env.step, lambda: env.reset(seed=0)), rounds=ROUNDS, iterations=1, warmup_rounds=50)
    record_rate(backend, "env", benchmark)


def raw_stepper(env: StairClimbEnv):
    b = env.backend
    if b.name == "mujoco":
        # the flipper speed limit is part of the servo model, so the bare loop ramps the setpoints too
        max_move = env.robot.flipper_speed_max * b.params.timestep

        def step(psi):
            ramped_steps(b.model, b.data, b._flipper_act, psi, b.n_substeps, b.params.ramp_substeps, max_move)

        return step
    if b.name == "pybullet":
        def step(psi):
            b.set_flippers(*psi)  # the motor command itself, nothing of the env
            for _ in range(b.n_substeps):
                p.stepSimulation(physicsClientId=b.client)

        return step
    pytest.skip(f"no raw stepping loop written for backend {b.name!r}")


@pytest.mark.parametrize("backend", ALL_BACKENDS)
def test_raw_engine_control_steps(benchmark, record_rate, backend):
    env, actions = recorded_climb(backend)
    env.reset(seed=0)
    targets = [tuple(env.action_to_angles(np.asarray(a))) for a in actions]
    step = raw_stepper(env)
    benchmark.pedantic(cycling(targets, step, lambda: env.reset(seed=0)), rounds=ROUNDS, iterations=1, warmup_rounds=50)
    record_rate(backend, "raw", benchmark)
