"""One run as the paper measures it: any registered learner, its learning episodes, and
deterministic tests on Table I at fixed time steps (:mod:`stairbench.benchmark.learners.protocol`).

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

from stairbench.benchmark.conditions import RunSpec
from stairbench.benchmark.learners import get_learner
from stairbench.benchmark.learners.protocol import Protocol, make_env
from stairbench.benchmark.policies import policy_to_bytes

COLUMNS = ["backend", "reward", "noise", "seed", "phase", "stair", "episode", "update", "timestep", "metric", "value"]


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
    """Train ``spec.learner`` for ``spec.steps`` steps; return rows, the policy as safetensors bytes and timings."""
    configure_torch()
    started = time.perf_counter()
    env = make_env(spec, config)
    protocol = Protocol(spec, config)
    try:
        policy = get_learner(spec.learner).train(env, protocol, config, spec.seed)
        physics = env.physics_seconds + protocol.physics_seconds
    finally:
        env.close()
        protocol.close()
    return {
        "rows": protocol.rows,
        "policy": policy_to_bytes(policy),
        "wall_seconds": time.perf_counter() - started,
        "physics_seconds": physics,
        "learn_episodes": protocol.episodes,
        "updates": protocol.updates,
        "tests": len(protocol.tested_at),
        "final_test_return": float(np.mean(protocol.last_test_returns)),
    }
