"""Control steps per second of each env, beside its engine's bare stepping loop, on two workloads.

=========  ==========================================================================================
workload   what is replayed
=========  ==========================================================================================
scripted   the scripted controller's climb of the medium staircase, recorded once, cycled
random     PPO's initial policy (actions ~ N(0, 1), clipped) on 8 generator staircases, resets
           included: flippers striking the stairs, the expensive case early training is made of
descent    the scripted descent of the medium staircase (env only), beside ascent's scripted rate
robot      each robot's scripted climb of its own medium staircase (env only): what a robot's wheel
           count and PyBullet's solver iterations for it cost
learner    PPO's initial policy as SB3 steps the env: inside ``Monitor`` and ``DummyVecEnv``, which
           deep-copies every step's ``info``, auto-resetting on generator staircases (env only)
=========  ==========================================================================================

The env benchmark replays the recorded actions through ``env.reset``/``env.step``; the raw benchmark
replays the same flipper targets straight into the engine (``mj_step`` / ``stepSimulation`` /
``World.step`` for the same substeps, with the same flipper speed limit) after the engine's own
rebuild, so both simulate the same contacts and the difference is the task's own cost.  Each round
is one control step.  The two run minutes apart, so a third benchmark times both in alternating rounds (paired), and
the overhead it reports is free of the machine's drift.
"""

import time
from dataclasses import dataclass

import numpy as np
import pytest
from helpers import ALL_BACKENDS, run_episode, scripted

from stairbench.backends.mujoco.backend import ramped_steps
from stairbench.backends.pybullet.quiet import pybullet as p
from stairbench.benchmark.controller import DescentController
from stairbench.benchmark.env import TraversalEnv
from stairbench.benchmark.learners.sb3 import ppo_explore
from stairbench.core.robots import get_robot
from stairbench.core.spec import TABLE_I, Layout, sample_staircase, table_one

ROUNDS = 600
WARMUP = 50
RANDOM_EPISODES = 8


@dataclass
class Recording:
    """Episodes as (staircase, reset seed, normalised actions)."""

    episodes: list


def record(env: TraversalEnv, workload: str) -> Recording:
    if workload == "scripted":
        observations, _, _ = run_episode(env, scripted(env))
        controller = scripted(env)
        return Recording([(TABLE_I["medium"], 0, [controller(o) for o in observations[:-1]])])
    episodes = []
    for seed in range(RANDOM_EPISODES):
        stair = sample_staircase(np.random.default_rng(seed))
        rng = np.random.default_rng(seed)
        env.reset(seed=seed, options={"stair": stair})
        actions = []
        while True:
            actions.append(ppo_explore(rng))
            _, _, terminated, truncated, _ = env.step(actions[-1])
            if terminated or truncated:
                break
        episodes.append((stair, seed, actions))
    return Recording(episodes)


def cycling(recording: Recording, reset, step):
    """One control step per call, moving through the recorded episodes and resetting between them."""
    flat = [(k, a) for k, (_, _, actions) in enumerate(recording.episodes) for a in actions]
    state = {"i": len(flat)}

    def one_control_step():
        if state["i"] == len(flat):
            state["i"] = 0
        k, action = flat[state["i"]]
        if state["i"] == 0 or flat[state["i"] - 1][0] != k:
            stair, seed, _ = recording.episodes[k]
            reset(stair, seed)
        step(action)
        state["i"] += 1

    return one_control_step


def flipper_targets(env: TraversalEnv, action) -> tuple[float, float]:
    """The targets the env sets for ``action``, computed in float64 as the env does: the recorded
    actions are float32, and float32 targets send a replayed DART climb down another trajectory."""
    return tuple(float(v) for v in env.action_to_angles(np.asarray(action, dtype=np.float64)))


def raw_stepper(env: TraversalEnv):
    """The engine's bare loop for one control step, from a normalised action to its flipper targets."""
    b = env.backend
    if b.name == "mujoco":
        # the flipper speed limit is part of the servo model, so the bare loop ramps the setpoints too
        max_move = env.robot.flipper_speed_max * b.params.timestep

        def step(action):
            psi = flipper_targets(env, action)
            ramped_steps(b.model, b.data, b._flipper_act, psi, b.n_substeps, b.params.ramp_substeps, max_move, b._trace)

        return step
    if b.name == "pybullet":

        def step(action):
            b.set_flippers(*flipper_targets(env, action))  # the motor command itself
            for _ in range(b.n_substeps):
                p.stepSimulation(physicsClientId=b.client)

        return step
    if b.name == "dart":

        def step(action):
            b.servo_steps(flipper_targets(env, action))

        return step
    pytest.skip(f"no raw stepping loop written for backend {b.name!r}")


def env_reset(env: TraversalEnv):
    def reset(stair, seed):
        env.reset(seed=seed, options={"stair": stair})

    return reset


def raw_reset(env: TraversalEnv):
    def reset(stair, seed):
        env.layout = None
        env.backend.build(stair)
        env.backend.reset(Layout(env.robot, stair).start_x, (0.0, 0.0))

    return reset


@pytest.mark.parametrize("workload", ["scripted", "random"])
@pytest.mark.parametrize("backend", ALL_BACKENDS)
def test_env_control_steps(benchmark, record_rate, backend, workload):
    env = TraversalEnv(backend=backend)
    recording = record(env, workload)
    benchmark.pedantic(cycling(recording, env_reset(env), env.step), rounds=ROUNDS, iterations=1, warmup_rounds=WARMUP)
    record_rate(backend, workload, "env", benchmark)


@pytest.mark.parametrize("workload", ["scripted", "random"])
@pytest.mark.parametrize("backend", ALL_BACKENDS)
def test_raw_engine_control_steps(benchmark, record_rate, backend, workload):
    env = TraversalEnv(backend=backend)
    recording = record(env, workload)
    benchmark.pedantic(
        cycling(recording, raw_reset(env), raw_stepper(env)), rounds=ROUNDS, iterations=1, warmup_rounds=WARMUP
    )
    record_rate(backend, workload, "raw", benchmark)


@pytest.mark.parametrize("workload", ["scripted", "random"])
@pytest.mark.parametrize("backend", ALL_BACKENDS)
def test_env_overhead_paired(benchmark, record_overhead, backend, workload):
    """The env's overhead with the machine's drift cancelled: every round times one control step
    through the env and then the same step through the bare loop of a second copy of the engine.
    The two tests above run minutes apart, and on this VM their rates drift by 10-20 %."""
    env, bare = TraversalEnv(backend=backend), TraversalEnv(backend=backend)
    recording = record(env, workload)
    steps = {
        "env": cycling(recording, env_reset(env), env.step),
        "raw": cycling(recording, raw_reset(bare), raw_stepper(bare)),
    }
    seconds = {"env": [], "raw": []}

    def one_round():
        for kind, step in steps.items():
            started = time.perf_counter()
            step()
            seconds[kind].append(time.perf_counter() - started)

    benchmark.pedantic(one_round, rounds=ROUNDS, iterations=1, warmup_rounds=WARMUP)
    record_overhead(backend, workload, sum(seconds["env"][WARMUP:]) / sum(seconds["raw"][WARMUP:]) - 1)


@pytest.mark.parametrize("backend", ALL_BACKENDS)
def test_descent_env_control_steps(benchmark, record_rate, backend):
    env = TraversalEnv(backend=backend, task="descent", stair=TABLE_I["medium"])
    controller = DescentController()
    observations, _, _ = run_episode(env, lambda obs: controller(obs, env))
    recording = Recording([(TABLE_I["medium"], 0, [controller(o, env) for o in observations[:-1]])])
    benchmark.pedantic(cycling(recording, env_reset(env), env.step), rounds=ROUNDS, iterations=1, warmup_rounds=WARMUP)
    record_rate(backend, "descent", "env", benchmark)


@pytest.mark.parametrize("robot", ["default", "jaguar", "absolem"])
@pytest.mark.parametrize("backend", ALL_BACKENDS)
def test_each_robots_env_control_steps(benchmark, record_rate, backend, robot):
    stair = table_one(get_robot(robot))["medium"]
    env = TraversalEnv(backend=backend, robot=robot, stair=stair)
    controller = scripted(env)
    observations, _, _ = run_episode(env, controller)
    recording = Recording([(stair, 0, [controller(o) for o in observations[:-1]])])
    benchmark.pedantic(cycling(recording, env_reset(env), env.step), rounds=ROUNDS, iterations=1, warmup_rounds=WARMUP)
    record_rate(backend, robot, "env", benchmark)


@pytest.mark.parametrize("backend", ALL_BACKENDS)
def test_learner_view_control_steps(benchmark, record_rate, backend):
    from stable_baselines3.common.monitor import Monitor
    from stable_baselines3.common.vec_env import DummyVecEnv

    vec = DummyVecEnv([lambda: Monitor(TraversalEnv(backend=backend))])
    vec.seed(0)
    vec.reset()
    rng = np.random.default_rng(0)
    benchmark.pedantic(lambda: vec.step(ppo_explore(rng)[None]), rounds=ROUNDS, iterations=1, warmup_rounds=WARMUP)
    record_rate(backend, "learner", "env", benchmark)
