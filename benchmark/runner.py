"""Execute a grid of runs, resumably, on a local process pool or a Ray cluster.

Workers only compute (:func:`execute` returns everything a run produced); the driver alone writes,
one run directory at a time, each file through a temporary name and ``os.replace``, the manifest
last.  So a crash, a failed run or Ctrl-C never leaves a half-written file, and a completed run is
exactly a directory whose manifest says ``completed`` with the config hash it was run with.

Layout: ``<out>/<backend>/<reward>-<noise>/seed<k>/{metrics.csv, policy.safetensors, evaluation.csv, manifest.json}``
(runs made before policies were stored as tensors have ``policy.zip``; :mod:`benchmark.policies` reads both).
The manifest records every other file of its run with its size and sha256, and the git commit of
the code that made the run.
"""

from __future__ import annotations

import hashlib
import json
import os
import platform
import subprocess
import sys
import tempfile
import time
import traceback
from concurrent.futures import Future, ProcessPoolExecutor, as_completed
from concurrent.futures.process import BrokenProcessPool
from dataclasses import asdict
from importlib import metadata, resources
from multiprocessing import get_context
from pathlib import Path
from typing import Callable, Iterable, Iterator

import pandas as pd
import yaml
from tqdm import tqdm

from benchmark.conditions import Condition, RunSpec
from benchmark.spec import DEFAULT_ROBOT

PACKAGES = ("stairbench", "numpy", "torch", "stable_baselines3", "gymnasium", "mujoco", "pybullet", "dartpy",
            "scipy", "pandas")


DEFAULT_CONFIG = "ppo2"


def packaged_configs() -> list[str]:
    """Names of the configurations shipped in ``benchmark/configs``."""
    return sorted(f.name[:-5] for f in resources.files("benchmark").joinpath("configs").iterdir()
                  if f.name.endswith(".yaml"))


def config_name(name_or_path: str | os.PathLike | None = None) -> str:
    """What a configuration is called in manifests and reports: a packaged name, or a file's stem."""
    if name_or_path is None:
        return DEFAULT_CONFIG
    return str(name_or_path) if str(name_or_path) in packaged_configs() else Path(name_or_path).stem


def load_config(name_or_path: str | os.PathLike | None = None) -> dict:
    """The PPO/env/test config: a packaged one by name (default ``ppo2``) or a YAML file."""
    name = DEFAULT_CONFIG if name_or_path is None else str(name_or_path)
    if name in packaged_configs():
        text = resources.files("benchmark").joinpath("configs", f"{name}.yaml").read_text()
    elif Path(name).is_file():
        text = Path(name).read_text()
    else:
        raise FileNotFoundError(f"no config {name!r}: neither a packaged configuration ({', '.join(packaged_configs())}) "
                                "nor a YAML file")
    config = yaml.safe_load(text)
    if not isinstance(config, dict) or not {"policy", "ppo", "env", "test"} <= set(config):
        raise ValueError(f"config {name!r} must be a mapping with the sections policy, ppo, env and test")
    return {**config, "name": config_name(name_or_path)}


def run_config(spec: RunSpec, config: dict) -> dict:
    """Everything that decides a run's numbers.  The configuration's name is not among them (the
    manifest records it apart), nor are the engines its final policy is evaluated in
    (``evaluation.backends``): they decide which rows ``evaluation.csv`` holds, the manifest records
    them, and ``stairbench evaluate`` adds more later."""
    cfg = {
        "backend": spec.backend, "reward": spec.condition.reward, "noise": spec.condition.noise,
        "seed": spec.seed, "steps": spec.steps, "robot": asdict(DEFAULT_ROBOT),
        **{k: v for k, v in config.items() if k != "name"},
    }
    if "evaluation" in config:
        cfg["evaluation"] = {k: v for k, v in config["evaluation"].items() if k != "backends"}
    return cfg


def config_hash(cfg: dict) -> str:
    return hashlib.sha256(json.dumps(cfg, sort_keys=True).encode()).hexdigest()[:16]


def versions() -> dict:
    out = {"python": platform.python_version()}
    for name in PACKAGES:
        try:
            out[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            out[name] = None
    return out


CODE_PATHS = ("backends", "benchmark", "rewards", "pyproject.toml")  # what decides a run's numbers


def git_state() -> dict:
    """The commit of the code that runs, and whether that code (not results/) differs from it."""
    here = Path(__file__).resolve().parent

    def git(*args: str) -> str:
        return subprocess.run(["git", *args], capture_output=True, text=True, timeout=10, cwd=here).stdout.strip()

    try:
        commit = git("rev-parse", "HEAD")
        dirty = bool(git("status", "--porcelain", "--", *(f":(top){p}" for p in CODE_PATHS))) if commit else None
    except (OSError, subprocess.SubprocessError):
        commit, dirty = "", None
    return {"git_commit": commit or "unknown", "git_dirty": dirty}


def platform_record() -> dict:
    return {"system": platform.system(), "release": platform.release(), "machine": platform.machine(),
            "processor": platform.processor(), "cpus": os.cpu_count()}


# ---- the task function, the same for every executor ------------------------------------------
def manifest_header(spec: RunSpec, config: dict) -> dict:
    cfg = run_config(spec, config)
    return {"run": spec.relpath, "config": cfg, "config_hash": config_hash(cfg), "config_name": config.get("name"),
            "versions": versions(),
            "platform": platform_record(), "command": sys.argv, **git_state()}


def execute(spec: RunSpec, config: dict) -> dict:
    """Train one run, evaluate its final policy in the config's ``evaluation.backends`` (default:
    every registered backend), and return the products; any exception becomes a ``failed`` result."""
    import backends
    from benchmark.evaluation import evaluate_policy
    from benchmark.evaluation import to_csv as evaluation_csv
    from benchmark.policies import POLICY_FILE, policy_from_tensors
    from benchmark.training import COLUMNS, train  # torch and SB3 load in the worker only

    manifest = {**manifest_header(spec, config), "started": time.time()}
    try:
        out = train(spec, config)
        started = time.perf_counter()
        test_backends = config["evaluation"].get("backends") or sorted(backends.BACKENDS)
        policy = policy_from_tensors(out["policy"], manifest["config"], f"{spec.relpath}/{POLICY_FILE}")
        rows = evaluate_policy(policy, spec, config, test_backends)
        evaluation = {"test_backends": test_backends, "seconds": time.perf_counter() - started}
    except Exception:
        manifest.update(status="failed", traceback=traceback.format_exc(), finished=time.time())
        return {"spec": spec, "manifest": manifest}
    manifest.update(status="completed", finished=time.time(), wall_seconds=out["wall_seconds"],
                    physics_seconds=out["physics_seconds"], learn_episodes=out["learn_episodes"],
                    updates=out["updates"], tests=out["tests"], final_test_return=out["final_test_return"],
                    evaluation=evaluation)
    files = {"metrics.csv": pd.DataFrame(out["rows"], columns=COLUMNS).to_csv(index=False, float_format="%.17g").encode(),
             POLICY_FILE: out["policy"], "evaluation.csv": evaluation_csv(rows).encode()}
    return {"spec": spec, "manifest": manifest, "files": files}


# ---- writing, resuming ---------------------------------------------------------------------------------
def atomic_write(path: Path, data: bytes) -> None:
    """Write via a temporary file in the same directory and rename it into place."""
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(data)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


RUN_FILES = ("metrics.csv", "policy.safetensors", "policy.zip", "evaluation.csv")  # what a failed run must not keep


def file_record(data: bytes) -> dict:
    return {"bytes": len(data), "sha256": hashlib.sha256(data).hexdigest()}


def write_manifest(run_dir: Path, manifest: dict) -> None:
    atomic_write(run_dir / "manifest.json", json.dumps(manifest, indent=2, default=str).encode())


def write_files(run_dir: Path, manifest: dict, files: dict[str, bytes]) -> None:
    """Write ``files`` into ``run_dir`` and record them in the manifest, which is written last."""
    for name, data in files.items():
        atomic_write(run_dir / name, data)
    manifest["files"] = {**manifest.get("files", {}), **{name: file_record(data) for name, data in files.items()}}
    write_manifest(run_dir, manifest)


def write_result(out_root: Path, result: dict) -> Path:
    """Persist one run; the manifest goes last so that it marks a complete directory."""
    manifest = result["manifest"]
    run_dir = out_root / manifest["run"]
    run_dir.mkdir(parents=True, exist_ok=True)
    if manifest["status"] == "completed":
        write_files(run_dir, manifest, result["files"])
    else:
        for stale in RUN_FILES:
            (run_dir / stale).unlink(missing_ok=True)
        write_manifest(run_dir, manifest)
    return run_dir


class DamagedRun(ValueError):
    """A run directory whose manifest cannot be read or whose files do not match their record."""


def verify_run(run_dir: Path) -> dict:
    """The run's manifest, after checking every file it records for size and sha256."""
    manifest = read_manifest(run_dir)
    if manifest is None:
        raise DamagedRun(f"{run_dir}: manifest.json is missing or not valid JSON")
    if manifest.get("status") != "completed":
        return manifest
    records = manifest.get("files")
    if not records:
        raise DamagedRun(f"{run_dir}: manifest.json records no file sizes and hashes (made before they existed); "
                         "regenerate the run with `stairbench run`")
    for name, record in records.items():
        path = run_dir / name
        if not path.exists():
            raise DamagedRun(f"{run_dir}: {name} is missing")
        data = path.read_bytes()
        if len(data) != record["bytes"]:
            raise DamagedRun(f"{run_dir}: {name} has {len(data)} bytes, its manifest records {record['bytes']} "
                             "(truncated or altered)")
        if hashlib.sha256(data).hexdigest() != record["sha256"]:
            raise DamagedRun(f"{run_dir}: {name} does not match the sha256 in its manifest (altered)")
    return manifest


def read_manifest(run_dir: Path) -> dict | None:
    try:
        return json.loads((run_dir / "manifest.json").read_text())
    except (OSError, json.JSONDecodeError):
        return None


def is_complete(out_root: Path, spec: RunSpec, config: dict) -> bool:
    """Completed with this config and its files intact: a damaged run is run again, not skipped."""
    try:
        manifest = verify_run(out_root / spec.relpath)
    except DamagedRun:
        return False
    return manifest.get("status") == "completed" and manifest.get("config_hash") == config_hash(run_config(spec, config))


# ---- executors ----------------------------------------------------------------------------------------
Task = Callable[[RunSpec, dict], dict]


def crashed(spec: RunSpec, config: dict, why: str) -> dict:
    """The result of a run whose worker died: no exception of its own to record."""
    return {"spec": spec, "manifest": {**manifest_header(spec, config), "status": "failed", "traceback": why,
                                       "finished": time.time()}}


class LocalExecutor:
    """A process pool of ``workers`` processes (spawned, so each starts clean)."""

    def __init__(self, workers: int | None = None):
        self.workers = workers or os.cpu_count() or 1

    def run(self, task: Task, specs: list[RunSpec], config: dict) -> Iterator[dict]:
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
            kwargs = {"address": address} if address else {"num_cpus": num_cpus}
            ray.init(include_dashboard=False, log_to_driver=False, **kwargs)
        self.max_retries = max_retries

    def run(self, task: Task, specs: list[RunSpec], config: dict) -> Iterator[dict]:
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


def sweep(specs: Iterable[RunSpec], out_root: str | os.PathLike, config: dict | None = None,
          executor=None, task: Task = execute, progress: bool = True) -> dict[str, list[str]]:
    """Run every spec not already completed with the same config; return run paths by outcome."""
    config = config or load_config()
    out_root = Path(out_root)
    specs = list(specs)
    todo = [s for s in specs if not is_complete(out_root, s, config)]
    summary = {"skipped": [s.relpath for s in specs if s not in todo], "completed": [], "failed": []}
    if not todo:
        return summary
    executor = executor or LocalExecutor()
    bar = tqdm(total=len(todo), desc="runs", unit="run", disable=not progress)
    try:
        for result in executor.run(task, todo, config):
            write_result(out_root, result)
            summary[result["manifest"]["status"]].append(result["manifest"]["run"])
            bar.set_postfix(failed=len(summary["failed"]))
            bar.update()
    finally:
        bar.close()
    return summary


def completed_runs(out_root: str | os.PathLike) -> dict[str, Path]:
    """Run path (``backend/condition/seedK``) to directory, for every completed run under ``out_root``."""
    out = {}
    for m in sorted(Path(out_root).rglob("manifest.json")):
        manifest = read_manifest(m.parent)
        if manifest is not None and manifest.get("status") == "completed":
            out[manifest["run"]] = m.parent
    return out


def load_results(out_root: str | os.PathLike) -> pd.DataFrame:
    """Every completed run's tidy rows under ``out_root``."""
    frames = [pd.read_csv(d / "metrics.csv") for d in completed_runs(out_root).values()]
    if not frames:
        raise FileNotFoundError(f"no completed runs under {out_root}")
    return pd.concat(frames, ignore_index=True)


def load_run(run_dir: str | os.PathLike) -> tuple[RunSpec, dict]:
    """The spec and config a run directory was trained with, from its manifest."""
    manifest = read_manifest(Path(run_dir))
    if manifest is None:
        raise FileNotFoundError(f"no readable manifest.json in {run_dir}")
    cfg = manifest["config"]
    return RunSpec(cfg["backend"], Condition(cfg["reward"], cfg["noise"]), cfg["seed"], cfg["steps"]), cfg


__all__ = ["Condition", "LocalExecutor", "RayExecutor", "RunSpec", "completed_runs", "execute", "load_config",
           "load_results", "load_run", "sweep"]
