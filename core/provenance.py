"""Where a run came from: the code's commit, the package versions and the machine.

Every manifest records these beside the config (``stairbench.benchmark.runner.manifest_header``), and every
later evaluation records them for the rows it adds (``stairbench.benchmark.store.add_evaluation``).
"""

from __future__ import annotations

import functools
import os
import platform
import subprocess
from collections.abc import Mapping
from importlib import metadata
from pathlib import Path

PACKAGES = (
    "stairbench",
    "numpy",
    "torch",
    "stable_baselines3",
    "gymnasium",
    "mujoco",
    "pybullet",
    "dartpy",
    "scipy",
    "pandas",
)


def versions() -> dict:
    out: dict[str, str | None] = {"python": platform.python_version()}
    for name in PACKAGES:
        try:
            out[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            out[name] = None
    return out


CODE_PATHS = (
    "stairbench",
    "core",
    "backends",
    "benchmark",
    "rewards",
    "pyproject.toml",
)  # what decides a run's numbers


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


def cpu_model() -> str:
    """The processor's model name (``platform.processor()`` is empty on Linux)."""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def platform_record() -> dict:
    """The machine, with what decides bit-for-bit results beside the packages: the CPU model and
    the vector instructions torch dispatches to.  MKL's kernels differ in the last bits between
    CPUs, and the closed loop of a policy and an engine amplifies them into other episodes."""
    import torch

    return {
        "system": platform.system(),
        "release": platform.release(),
        "machine": platform.machine(),
        "processor": platform.processor(),
        "cpu": cpu_model(),
        "cpu_capability": torch.backends.cpu.get_cpu_capability(),
        "cpus": os.cpu_count(),
    }


@functools.cache
def installed_packages() -> Mapping[str, list[str]]:
    """Top-level import name -> the distributions that install it.  Read once per process: it
    walks every installed distribution's file list (most of a second here), and what is installed
    does not change under a running process."""
    return metadata.packages_distributions()


def module_record(module: str) -> dict:
    """Where a registered reward, noise level or backend comes from: its module, the distribution
    that installed it (if any) and the sha256 of its source file."""
    import hashlib
    import sys

    record = {"module": module, "distribution": None, "version": None, "sha256": None}
    path = getattr(sys.modules.get(module), "__file__", None)
    if path:
        record["sha256"] = hashlib.sha256(Path(path).read_bytes()).hexdigest()
    top = module.split(".")[0]
    dists = installed_packages().get(top, [])
    if dists:
        record["distribution"], record["version"] = dists[0], metadata.version(dists[0])
    return record


def origin(module: str) -> str:
    """A one-line name of where a module comes from, for messages and ``stairbench list``."""
    r = module_record(module)
    return f"{module} ({r['distribution']} {r['version']})" if r["distribution"] else module
