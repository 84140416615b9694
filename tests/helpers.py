"""Shared test helpers: rolling out episodes with simple policies, calling the CLI, editing runs."""

import subprocess
import sys
import tomllib
from pathlib import Path

import numpy as np

from stairbench import backends
from stairbench.benchmark.env import TraversalEnv

ALL_BACKENDS = sorted(backends.BACKENDS)
# The engines the smoke pipeline trains and evaluates in, as `make smoke` does; every registered
# engine's own run, from training to evaluation, is tested in tests/test_runner.py.
SMOKE_BACKENDS = ["mujoco", "pybullet"]


def run_episode(env: TraversalEnv, policy, seed: int = 0):
    """Roll out ``policy(obs) -> normalised action``; return (observations, rewards, infos)."""
    obs, info = env.reset(seed=seed)
    observations, rewards, infos = [obs], [], [info]
    while True:
        obs, reward, terminated, truncated, info = env.step(policy(obs))
        observations.append(obs)
        rewards.append(reward)
        infos.append(info)
        if terminated or truncated:
            return np.array(observations), np.array(rewards), infos


def scripted(env: TraversalEnv):
    """The env's task's scripted rule for its robot."""
    controller = env.task.scripted(env.robot)
    return lambda obs: controller(obs, env)


def fixed(env: TraversalEnv, front: float, rear: float):
    action = env.angles_to_action(np.array([front, rear]))
    return lambda obs: action


# The distribution's one import name over the repository's folders (pyproject's package-dir)
# import name -> folder, as pyproject's package-dir maps them (the top-level packages only)
SOURCE_FOLDERS = {
    name: folder
    for name, folder in tomllib.loads((Path(__file__).parents[1] / "pyproject.toml").read_text())["tool"]["setuptools"][
        "package-dir"
    ].items()
    if name.count(".") <= 1
}

STAIRBENCH = [sys.executable, "-m", "stairbench"]
# one MuJoCo run of one PPO update, evaluated on a 2 x 2 grid in MuJoCo only: a CLI run that is quick
FAST_RUN = ["--backend", "mujoco", "--seeds", "1", "--steps", "128", "--eval-grid", "2", "--eval-backends", "mujoco"]


def stairbench(*args, check=True):
    """The CLI's exit code and output.  ``compare``, and ``analyze`` without figures, only read a
    tree and load no plugin, so they run in this process (a new one costs 1.5 s of imports); every
    other command, and any with a plugin, in a process of its own, as a user runs it."""
    here = args[0] == "compare" or (args[0] == "analyze" and "--no-figures" in args)
    out = in_this_process(args) if here and "--plugin" not in args else None
    if out is None:
        out = subprocess.run([*STAIRBENCH, *args], capture_output=True, text=True, timeout=900)
    if check:
        assert out.returncode == 0, out.stdout + out.stderr
    return out


def in_this_process(args) -> subprocess.CompletedProcess:
    """``stairbench.cli.main(args)`` as a process would end: its code (1 for an exception it lets
    through, printed as a traceback) and what it wrote to stdout and stderr."""
    import contextlib
    import io
    import traceback

    from stairbench.cli import main

    stdout, stderr = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(stdout), contextlib.redirect_stderr(stderr):
        try:
            code = main([str(a) for a in args])
        except SystemExit as end:
            code = end.code if isinstance(end.code, int) else 1
        except Exception:
            traceback.print_exc()
            code = 1
    return subprocess.CompletedProcess(["stairbench", *args], code, stdout.getvalue(), stderr.getvalue())


def rewrite_run_file(path: Path, text: str) -> None:
    """Replace a run's file *and* its manifest record: a genuinely different run, not a damaged one."""
    from stairbench.benchmark.store import read_manifest, write_files

    manifest = read_manifest(path.parent)
    write_files(path.parent, manifest, {path.name: text.encode()})
