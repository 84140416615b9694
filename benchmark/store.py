"""The run store: the format of a run directory, and everything that writes, verifies or reads one.

Layout: ``<root>/<backend>/<reward>-<noise>/seed<k>/`` holds ``metrics.csv``, ``evaluation.csv``,
``policy.safetensors`` (runs made before policies were stored as tensors have SB3's ``policy.zip``
instead) and ``manifest.json``.  The manifest records every other file with its size and sha256,
the config and the provenance of the code that made the run, and is written last, so it marks a
complete directory.  Every file goes through a temporary name and ``os.replace``: a crash never
leaves a half-written file, and one run's failure never touches another's directory.
"""

from __future__ import annotations

import hashlib
import json
import os
import tempfile
from pathlib import Path

import pandas as pd

from stairbench.benchmark.conditions import Condition, RunSpec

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


def load_policy(run_dir: str | os.PathLike):
    """The stored policy of a run, rebuilt from its manifest's config and its tensors alone
    (:mod:`stairbench.benchmark.policies`)."""
    from stairbench.benchmark.policies import POLICY_FILE, SB3_FILE, policy_from_sb3_zip, policy_from_tensors

    run_dir = Path(run_dir)
    _, config = load_run(run_dir)
    if (run_dir / POLICY_FILE).exists():
        return policy_from_tensors((run_dir / POLICY_FILE).read_bytes(), config, str(run_dir / POLICY_FILE))
    if (run_dir / SB3_FILE).exists():
        return policy_from_sb3_zip((run_dir / SB3_FILE).read_bytes(), config, str(run_dir / SB3_FILE))
    raise FileNotFoundError(f"{run_dir}: no {POLICY_FILE} or {SB3_FILE}")
