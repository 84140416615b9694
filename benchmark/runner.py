"""Execute a grid of runs, resumably, on a local process pool or a Ray cluster.

The learner's configuration comes from its registration (the built-in ones from
``benchmark/configs``) or a YAML file.  Workers only compute
(:func:`execute` returns everything a run produced); the driver alone writes, one run directory at
a time, through :mod:`stairbench.benchmark.store`.  So a crash, a failed run or Ctrl-C never leaves a
half-written file, and a completed run is exactly a directory whose manifest says ``completed``
with the config hash it was run with.
"""

from __future__ import annotations

import hashlib
import json
import os
import platform
import sys
import time
import traceback
from collections.abc import Callable, Iterable, Iterator
from concurrent.futures import Future, ProcessPoolExecutor, as_completed
from concurrent.futures.process import BrokenProcessPool
from multiprocessing import get_context
from pathlib import Path

import pandas as pd
import yaml
from tqdm import tqdm

from stairbench.benchmark.conditions import RunSpec
from stairbench.benchmark.learners import DEFAULT_LEARNER, LEARNERS, check_config, get_learner
from stairbench.benchmark.run_config import RunConfig
from stairbench.benchmark.store import DamagedRun, run_directory, verify_run, write_result
from stairbench.benchmark.tasks import TASKS, get_task
from stairbench.core.provenance import git_state, module_record, platform_record, versions
from stairbench.core.registry import Registry


def learner_of_config(name: str) -> str | None:
    """The learner whose configuration ``name`` is, if one's is."""
    return next((lrn.name for lrn in LEARNERS.values() if name in lrn.configs), None)


def config_name(name_or_path: str | os.PathLike | None = None, learner: str | None = None) -> str:
    """What a configuration is called in manifests and reports: a registered name, or a file's stem."""
    if name_or_path is None:
        return get_learner(learner or DEFAULT_LEARNER).default_config
    return str(name_or_path) if learner_of_config(str(name_or_path)) else Path(name_or_path).stem


def load_config(name_or_path: str | os.PathLike | None = None, learner: str | None = None) -> RunConfig:
    """A run's configuration: one a learner registered, by name (default: ``learner``'s default,
    ``ppo2`` for ``ppo``), or a YAML file.  A file names its learner under ``learner:`` (``ppo``
    when it names none)."""
    name = None if name_or_path is None else str(name_or_path)
    owner: str | None
    if name is None:
        lrn = get_learner(learner or DEFAULT_LEARNER)
        config, owner = lrn.config(), lrn.name
    elif owner := learner_of_config(name):
        config = get_learner(owner).config(name)
    elif Path(name).is_file():
        config = yaml.safe_load(Path(name).read_text())
        if not isinstance(config, dict):
            raise ValueError(f"config {name!r} must be a mapping with the sections env, test and the learner's own")
        owner = config.pop("learner", DEFAULT_LEARNER)
        check_config(get_learner(owner).name, name, config)
    else:
        known = "; ".join(f"{lrn.name}: {', '.join(lrn.configs)}" for lrn in LEARNERS.values())
        raise FileNotFoundError(f"no config {name!r}: neither a registered configuration ({known}) nor a YAML file")
    if learner and owner != learner:
        raise ValueError(
            f"config {name!r} is learner {owner!r}'s, not {learner!r}'s; {learner}'s configurations: "
            f"{', '.join(get_learner(learner).configs)}"
        )
    return RunConfig.parse({**config, "name": config_name(name_or_path, owner), "learner": owner}, name)


def config_hash(cfg: dict) -> str:
    return hashlib.sha256(json.dumps(cfg, sort_keys=True).encode()).hexdigest()[:16]


# ---- the task function, the same for every executor ------------------------------------------
def code_record(spec: RunSpec) -> dict:
    """Module, distribution and source hash of the run's reward, noise level, backend, learner and task."""
    from stairbench import backends
    from stairbench.benchmark.noise import NOISE_LEVELS
    from stairbench.rewards import REWARDS

    named: dict[str, tuple[Registry, str]] = {
        "reward": (REWARDS, spec.condition.reward),
        "noise": (NOISE_LEVELS, spec.condition.noise),
        "backend": (backends.BACKENDS, spec.backend),
        "learner": (LEARNERS, spec.learner),
        "task": (TASKS, spec.task),
    }
    return {
        kind: module_record(registry.module(name)) if name in registry else None
        for kind, (registry, name) in named.items()
    }


def manifest_header(spec: RunSpec, config: RunConfig) -> dict:
    cfg = config.payload(spec)
    return {
        "run": spec.relpath,
        "env_id": get_task(spec.task).env_id,
        "task": spec.task,
        "config": cfg,
        "config_hash": config_hash(cfg),
        "config_name": config.name,
        "plugins": list(config.plugins),
        "code": code_record(spec),
        "versions": versions(),
        "platform": platform_record(),
        "command": sys.argv,
        **git_state(),
    }


def execute(spec: RunSpec, config: RunConfig) -> dict:
    """Train one run, evaluate its final policy in the config's ``evaluation.backends`` (default:
    every registered backend), and return the products; any exception becomes a ``failed`` result."""
    from stairbench import backends
    from stairbench.benchmark.evaluation import evaluate_policy
    from stairbench.benchmark.evaluation import to_csv as evaluation_csv
    from stairbench.benchmark.plugins import load_plugins
    from stairbench.benchmark.policies import POLICY_FILE, policy_from_tensors
    from stairbench.benchmark.training import COLUMNS, train  # torch and SB3 load in the worker only

    load_plugins(list(config.plugins))  # a spawned or Ray worker starts with the package's registries only
    manifest = {**manifest_header(spec, config), "started": time.time()}
    try:
        out = train(spec, config.mapping())
        started = time.perf_counter()
        test_backends = list(config.evaluation.backends or sorted(backends.BACKENDS))
        policy = policy_from_tensors(out["policy"], manifest["config"], f"{spec.relpath}/{POLICY_FILE}")
        rows = evaluate_policy(policy, spec, config.mapping(), test_backends)
        evaluation = {"test_backends": test_backends, "seconds": time.perf_counter() - started}
    except Exception:
        manifest.update(status="failed", traceback=traceback.format_exc(), finished=time.time())
        return {"spec": spec, "manifest": manifest}
    manifest.update(
        status="completed",
        finished=time.time(),
        wall_seconds=out["wall_seconds"],
        physics_seconds=out["physics_seconds"],
        learn_episodes=out["learn_episodes"],
        updates=out["updates"],
        tests=out["tests"],
        final_test_return=out["final_test_return"],
        evaluation=evaluation,
    )
    files = {
        "metrics.csv": pd.DataFrame(out["rows"], columns=COLUMNS).to_csv(index=False, float_format="%.17g").encode(),
        POLICY_FILE: out["policy"],
        "evaluation.csv": evaluation_csv(rows).encode(),
    }
    return {"spec": spec, "manifest": manifest, "files": files}


def is_complete(out_root: Path, spec: RunSpec, config: RunConfig) -> bool:
    """Completed with this config, on this version of the env, and its files intact: a damaged run
    is run again, not skipped.  Manifests made before they recorded the env's id are taken at their
    config hash alone."""
    try:
        manifest = verify_run(out_root / spec.relpath, spec.relpath)
    except DamagedRun:
        return False
    env_id = get_task(spec.task).env_id
    return (
        manifest.get("status") == "completed"
        and manifest.get("env_id", env_id) == env_id
        and manifest.get("config_hash") == config_hash(config.payload(spec))
    )


# ---- executors ----------------------------------------------------------------------------------------
Task = Callable[[RunSpec, RunConfig], dict]


def crashed(spec: RunSpec, config: RunConfig, why: str) -> dict:
    """The result of a run whose worker died: no exception of its own to record."""
    return {
        "spec": spec,
        "manifest": {**manifest_header(spec, config), "status": "failed", "traceback": why, "finished": time.time()},
    }


class LocalExecutor:
    """A process pool of ``workers`` processes (spawned, so each starts clean)."""

    def __init__(self, workers: int | None = None):
        self.workers = workers or os.cpu_count() or 1

    def run(self, task: Task, specs: list[RunSpec], config: RunConfig) -> Iterator[dict]:
        pending, retried = list(specs), set()
        while pending:
            with ProcessPoolExecutor(self.workers, mp_context=get_context("spawn")) as pool:
                futures = {pool.submit(task, s, config): s for s in pending}
                pending = []
                try:
                    for fut in as_completed(futures):
                        spec = futures[fut]
                        try:
                            yield fut.result()
                        except BrokenProcessPool:
                            # a worker died (not an exception in the run): every pending future breaks
                            if spec in retried:
                                yield crashed(spec, config, "worker process died twice")
                            else:
                                retried.add(spec)
                                pending.append(spec)
                except BaseException:
                    for fut in futures:
                        fut.cancel()
                    raise


class RayExecutor:
    """Ray core tasks with retries on a running cluster (``address``) or a local one it starts."""

    def __init__(self, address: str | None = None, num_cpus: int | None = None, max_retries: int = 2):
        try:
            import ray
        except ImportError as err:
            raise RuntimeError("the ray executor needs the 'ray' extra: pip install 'stairbench[ray]'") from err
        self.ray = ray
        self.started_here = not ray.is_initialized()
        if self.started_here:
            # A local instance's workers run at the local executor's priority: Ray's default
            # niceness of 15 lets any other busy process on the machine starve the runs.
            local = {"num_cpus": num_cpus, "_system_config": {"worker_niceness": 0}}
            kwargs = {"address": address} if address else local
            ray.init(include_dashboard=False, log_to_driver=False, **kwargs)
        self.max_retries = max_retries

    def run(self, task: Task, specs: list[RunSpec], config: RunConfig) -> Iterator[dict]:
        remote = self.ray.remote(num_cpus=1, max_retries=self.max_retries)(task)
        futures: dict[Future, RunSpec] = {remote.remote(s, config).future(): s for s in specs}
        for fut in as_completed(futures):
            try:
                yield fut.result()
            except Exception as err:  # the worker died more than max_retries times
                yield crashed(futures[fut], config, f"ray task failed: {err!r}")

    def close(self) -> None:
        if self.started_here:
            self.ray.shutdown()


# ---- claims: one process trains a run, however many sweeps share a tree ------------------------------
CLAIMS = ".claims"


def claim_path(out_root: Path, spec: RunSpec) -> Path:
    return out_root / CLAIMS / (spec.relpath.replace("/", "+") + ".lock")


def holder_is_gone(path: Path) -> bool:
    """Whether a claim's process has ended on this machine (a claim of another machine's is kept)."""
    try:
        holder = json.loads(path.read_text()[:1000])
        pid, host = int(holder["pid"]), holder["host"]
    except (OSError, ValueError, KeyError, TypeError):
        # being written by its maker, or left broken: a claim this young is its maker's
        return path.exists() and time.time() - path.stat().st_mtime > 60
    if host != platform.node():
        return False
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return True
    except PermissionError:
        return False
    return False


def claim(out_root: Path, spec: RunSpec) -> Path | None:
    """Take ``spec`` for this process with a lock file created by O_EXCL, or None when another live
    process holds it; a claim whose process has ended (``holder_is_gone``) is taken over."""
    path = claim_path(out_root, spec)
    path.parent.mkdir(parents=True, exist_ok=True)
    for _ in range(2):
        try:
            fd = os.open(path, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o644)
        except FileExistsError:
            if holder_is_gone(path):
                path.unlink(missing_ok=True)
                continue
            return None
        with os.fdopen(fd, "w") as f:
            json.dump({"pid": os.getpid(), "host": platform.node(), "taken": time.time()}, f)
        return path
    return None


def release(paths: Iterable[Path]) -> None:
    for path in paths:
        path.unlink(missing_ok=True)
        try:
            path.parent.rmdir()  # the last claim out leaves no trace in the tree
        except OSError:
            pass


def sweep(
    specs: Iterable[RunSpec],
    out_root: str | os.PathLike,
    config: RunConfig | None = None,
    executor=None,
    task: Task = execute,
    progress: bool = True,
) -> dict[str, list[str]]:
    """Run every spec not already completed with the same config, and not claimed by another
    process (a sweep running beside this one on the same tree); return run paths by outcome."""
    config = config or load_config()
    out_root = Path(out_root)
    specs = list(specs)
    todo = [s for s in specs if not is_complete(out_root, s, config)]
    summary = {
        "skipped": [s.relpath for s in specs if s not in todo],
        "completed": [],
        "failed": [],
        "claimed elsewhere": [],
    }
    if not todo:
        return summary
    for spec in todo:  # before any training: a run is written only inside the tree
        run_directory(out_root, spec.relpath)
    claims, mine = {}, []
    try:
        for spec in todo:
            path = claim(out_root, spec)
            if path is None:
                summary["claimed elsewhere"].append(spec.relpath)
            elif is_complete(out_root, spec, config):  # finished by another sweep since we looked
                release([path])
                summary["skipped"].append(spec.relpath)
            else:
                claims[spec.relpath] = path
                mine.append(spec)
        if not mine:
            return summary
        executor = executor or LocalExecutor()
        bar = tqdm(total=len(mine), desc="runs", unit="run", disable=not progress)
        try:
            for result in executor.run(task, mine, config):
                write_result(out_root, result)
                run = result["manifest"]["run"]
                summary[result["manifest"]["status"]].append(run)
                release([claims.pop(run)])
                bar.set_postfix(failed=len(summary["failed"]))
                bar.update()
        finally:
            bar.close()
    finally:
        release(claims.values())
    return summary
