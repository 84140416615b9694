"""The run store: the format of a run directory, and everything that writes, verifies or reads one.

Layout: ``<root>/[<task>/][<robot>/]<backend>/<reward>-<noise>/[<learner>/]seed<k>/`` holds ``metrics.csv``,
``evaluation.csv``, ``policy.safetensors`` (runs made before policies were stored as tensors have
SB3's ``policy.zip`` instead), ``robots.csv`` once the policy was evaluated on another robot, and
``manifest.json``.  The manifest records every other file with its size and sha256,
the config and the provenance of the code that made the run, and is written last, so it marks a
complete directory.  Every file goes through a temporary name and ``os.replace``: a crash never
leaves a half-written file, and one run's failure never touches another's directory.

A tree may come from someone else, so reading one trusts nothing in it:

* **A run is its path.**  Its identity is ``[<task>/]backend/condition/[learner/]seedK`` under the tree's root; a
  manifest whose ``run`` field, or whose config, says otherwise is refused, and so is every
  directory of a run that two directories claim.
* **Names stay inside the run.**  A manifest may record only the files a run can have
  (:data:`MAX_BYTES`), by plain name; each is opened without following a symbolic link and must be
  a regular file, so nothing outside the run directory, no device and no FIFO is ever read.
* **Reads are bounded.**  Each kind of file has a maximum far above what any run writes; a
  recorded size above it is refused unread, and a file is hashed as a stream that stops one byte
  past its recorded size.

Anything else is a :class:`DamagedRun` that names the run directory and the entry.
"""

from __future__ import annotations

import errno
import hashlib
import json
import os
import re
import stat
import tempfile
from dataclasses import dataclass, field
from pathlib import Path

import pandas as pd

from stairbench.benchmark.conditions import Condition, RunSpec, run_path
from stairbench.benchmark.learners import DEFAULT_LEARNER
from stairbench.benchmark.tasks import DEFAULT_TASK
from stairbench.core.robots import DEFAULT_ROBOT_NAME

MANIFEST = "manifest.json"
ROBOT_FILE = "robots.csv"  # a policy's rows on another robot (stairbench.benchmark.evaluation)
RUN_FILES = ("metrics.csv", "policy.safetensors", "policy.zip", "evaluation.csv", ROBOT_FILE)  # a failed run keeps none
# The largest file of each kind that a run may have.  The stored baselines' largest are 144 kB
# (metrics.csv), 45 kB (evaluation.csv), 65 kB (a policy) and 4 kB (a manifest); a run of a
# hundred times the paper's budget stays far below these.
MAX_BYTES = {
    MANIFEST: 4 << 20,
    "metrics.csv": 256 << 20,
    "evaluation.csv": 64 << 20,
    ROBOT_FILE: 64 << 20,
    "policy.safetensors": 64 << 20,
    "policy.zip": 64 << 20,
}
CHUNK = 1 << 20
RUN_PATH = re.compile(r"(?:[A-Za-z0-9_.+-]+/){2,5}seed[0-9]+")  # [task/][robot/]backend/condition/[learner/]seedK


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


def file_record(data: bytes) -> dict:
    return {"bytes": len(data), "sha256": hashlib.sha256(data).hexdigest()}


def write_manifest(run_dir: Path, manifest: dict) -> None:
    atomic_write(run_dir / MANIFEST, json.dumps(manifest, indent=2, default=str).encode())


def write_files(run_dir: Path, manifest: dict, files: dict[str, bytes]) -> None:
    """Write ``files`` into ``run_dir`` and record them in the manifest, which is written last."""
    for name, data in files.items():
        atomic_write(run_dir / name, data)
    manifest["files"] = {**manifest.get("files", {}), **{name: file_record(data) for name, data in files.items()}}
    write_manifest(run_dir, manifest)


def run_directory(out_root: Path, run: str) -> Path:
    """Where ``run`` lives under ``out_root``, refused if any part of the way is a symbolic link: a
    resumed sweep writes into the tree, and must not write through a link to somewhere else."""
    run_dir = out_root / run
    for part in [out_root / Path(*Path(run).parts[:i]) for i in range(1, len(Path(run).parts) + 1)]:
        if part.is_symlink():
            raise DamagedRun(
                f"{part}: a symbolic link inside the results tree; a run's directory must be a directory of the tree"
            )
    return run_dir


def write_result(out_root: Path, result: dict) -> Path:
    """Persist one run; the manifest goes last so that it marks a complete directory."""
    manifest = result["manifest"]
    run_dir = run_directory(out_root, manifest["run"])
    run_dir.mkdir(parents=True, exist_ok=True)
    if manifest["status"] == "completed":
        write_files(run_dir, manifest, result["files"])
    else:
        for stale in RUN_FILES:
            (run_dir / stale).unlink(missing_ok=True)
        write_manifest(run_dir, manifest)
    return run_dir


class DamagedRun(ValueError):
    """A run directory whose manifest cannot be read, whose files do not match their record or lie
    outside it, or which claims to be another run."""


# ---- reading one run's files, within bounds ---------------------------------------------------------
def _kind(mode: int) -> str:
    for test, name in (
        (stat.S_ISDIR, "directory"),
        (stat.S_ISFIFO, "FIFO"),
        (stat.S_ISCHR, "character device"),
        (stat.S_ISBLK, "block device"),
        (stat.S_ISSOCK, "socket"),
    ):
        if test(mode):
            return name
    return "special file"


class NotARegularFile(OSError):
    """A file to be read is a symbolic link, a directory, a device, a FIFO or a socket: its ``kind``."""

    def __init__(self, kind: str):
        super().__init__(f"is a {kind}, not a regular file")
        self.kind = kind


def open_regular(path: Path) -> tuple[int, int]:
    """A read-only descriptor of ``path`` and its size, if it is a regular file reached without
    following a symbolic link; otherwise :class:`NotARegularFile` (or ``FileNotFoundError``)."""
    try:
        fd = os.open(path, os.O_RDONLY | os.O_NOFOLLOW | os.O_NONBLOCK)
    except OSError as err:
        if err.errno == errno.ELOOP:
            raise NotARegularFile("symbolic link") from None
        raise
    info = os.fstat(fd)
    if not stat.S_ISREG(info.st_mode):
        os.close(fd)
        raise NotARegularFile(_kind(info.st_mode))
    return fd, info.st_size


def read_bounded(path: Path, limit: int) -> bytes:
    """A regular file outside a run (a study's trials, say), read whole if it has at most ``limit``
    bytes; ``ValueError`` naming it otherwise."""
    try:
        fd, size = open_regular(path)
    except NotARegularFile as err:
        raise ValueError(f"{path} is a {err.kind}; only regular files are read") from None
    with os.fdopen(fd, "rb") as f:
        data = f.read(limit + 1)
    if size > limit or len(data) > limit:
        raise ValueError(f"{path} has more than the {limit} bytes such a file may have; not read")
    return data


def open_run_file(run_dir: Path, name: str) -> tuple[int, int]:
    """A read-only descriptor of a run's file and its size, after checking that ``name`` is a file a
    run can have and that it is a regular file in ``run_dir`` itself."""
    if name not in MAX_BYTES:
        raise DamagedRun(f"{run_dir}: {name!r} is not a file a run has (valid names: {', '.join(sorted(MAX_BYTES))})")
    try:
        return open_regular(run_dir / name)
    except FileNotFoundError:
        raise DamagedRun(f"{run_dir}: {name} is missing") from None
    except NotARegularFile as err:
        if err.kind == "symbolic link":
            raise DamagedRun(
                f"{run_dir}: {name} is a symbolic link; a run's files are regular files in its directory"
            ) from None
        raise DamagedRun(f"{run_dir}: {name} {err}") from None
    except OSError as err:
        raise DamagedRun(f"{run_dir}: {name} cannot be opened ({err.strerror})") from None


def read_run_file(run_dir: Path, name: str, record: dict | None = None) -> bytes:
    """A run's file, read whole within its bound; with its manifest ``record``, checked against it."""
    fd, size = open_run_file(run_dir, name)
    limit = MAX_BYTES[name] if record is None else checked_size(run_dir, name, record)
    with os.fdopen(fd, "rb") as f:
        if size > limit:
            raise DamagedRun(
                f"{run_dir}: {name} has {size} bytes, "
                + (
                    f"over the {limit} that a run's {name} may have"
                    if record is None
                    else f"its manifest records {limit} (altered)"
                )
            )
        data = f.read(limit + 1)
    if len(data) > limit:
        raise DamagedRun(f"{run_dir}: {name} grew past {limit} bytes while it was read")
    if record is not None:
        check_record(run_dir, name, record, len(data), hashlib.sha256(data).hexdigest())
    return data


def checked_size(run_dir: Path, name: str, record) -> int:
    """The size a manifest records for ``name``, if it is a plausible record of a plausible file."""
    if not (
        isinstance(record, dict) and isinstance(record.get("bytes"), int) and isinstance(record.get("sha256"), str)
    ):
        raise DamagedRun(f"{run_dir}: the manifest's record of {name} is not {{bytes, sha256}}")
    if not 0 <= record["bytes"] <= MAX_BYTES[name]:
        raise DamagedRun(
            f"{run_dir}: the manifest records {record['bytes']} bytes for {name}, outside the 0 to "
            f"{MAX_BYTES[name]} that a run's {name} may have; not read"
        )
    return record["bytes"]


def check_record(run_dir: Path, name: str, record: dict, size: int, digest: str) -> None:
    if size != record["bytes"]:
        raise DamagedRun(
            f"{run_dir}: {name} has {size}{'+' if size > record['bytes'] else ''} bytes, its manifest "
            f"records {record['bytes']} (truncated or altered)"
        )
    if digest != record["sha256"]:
        raise DamagedRun(f"{run_dir}: {name} does not match the sha256 in its manifest (altered)")


def hash_run_file(run_dir: Path, name: str, record) -> None:
    """Check a recorded file as a stream, reading at most one byte past its recorded size."""
    expected = checked_size(run_dir, name, record)
    fd, _ = open_run_file(run_dir, name)
    digest, size = hashlib.sha256(), 0
    with os.fdopen(fd, "rb") as f:
        while size <= expected:
            chunk = f.read(min(CHUNK, expected + 1 - size))
            if not chunk:
                break
            digest.update(chunk)
            size += len(chunk)
    check_record(run_dir, name, record, size, digest.hexdigest())


# ---- one run ----------------------------------------------------------------------------------------
def load_manifest(run_dir: Path) -> dict:
    """A run's manifest as a JSON object, read within its bound; anything else is a DamagedRun."""
    try:
        manifest = json.loads(read_run_file(run_dir, MANIFEST))
    except (json.JSONDecodeError, UnicodeDecodeError) as err:
        raise DamagedRun(f"{run_dir}: {MANIFEST} is not valid JSON ({err})") from None
    if not isinstance(manifest, dict):
        raise DamagedRun(f"{run_dir}: {MANIFEST} is not a JSON object")
    return manifest


def read_manifest(run_dir: Path) -> dict | None:
    """A run's manifest, or None where there is no readable one."""
    try:
        return load_manifest(Path(run_dir))
    except DamagedRun:
        return None


def claimed_run(run_dir: Path, manifest: dict) -> str:
    """The run a manifest says it is, if that names a run and agrees with the manifest's config."""
    run = manifest.get("run")
    if not isinstance(run, str) or not RUN_PATH.fullmatch(run) or ".." in run.split("/"):
        raise DamagedRun(
            f"{run_dir}: its manifest's run {run!r} is not [<task>/][<robot>/]backend/reward-noise/[learner/]seedK"
        )
    cfg = manifest.get("config")
    if isinstance(cfg, dict) and {"backend", "reward", "noise", "seed"} <= set(cfg):
        try:
            from_config = run_path(
                cfg["backend"],
                Condition(cfg["reward"], cfg["noise"]),
                cfg["seed"],
                cfg.get("learner", DEFAULT_LEARNER),
                cfg.get("task", DEFAULT_TASK),
                cfg.get("robot_name", DEFAULT_ROBOT_NAME),
            )
        except ValueError as err:
            raise DamagedRun(f"{run_dir}: its manifest's config names no run: {err}") from None
        if from_config != run:
            raise DamagedRun(f"{run_dir}: its manifest's run {run!r} disagrees with its config, which is {from_config}")
    return run


def check_identity(run_dir: Path, run: str) -> None:
    """A run is its path: the last components of ``run_dir`` must be the run it claims."""
    parts = Path(run).parts
    if Path(run_dir).absolute().parts[-len(parts) :] != parts:
        raise DamagedRun(
            f"{run_dir}: its manifest says it is {run}, which is not its path; a run's identity is its "
            "path under the tree ([<task>/]backend/reward-noise/[learner/]seedK)"
        )


def check_fields(run_dir: Path, manifest: dict) -> None:
    """The fields that readers of a completed run rely on, of the types they expect."""
    cfg = manifest.get("config")
    if not isinstance(cfg, dict) or not {"backend", "reward", "noise", "seed", "steps", "robot", "env"} <= set(cfg):
        raise DamagedRun(
            f"{run_dir}: its manifest's config is not a run's (backend, reward, noise, seed, steps, "
            "robot, env and the configuration's sections)"
        )
    for key in ("versions", "platform", "evaluation"):
        if key in manifest and not isinstance(manifest[key], dict):
            raise DamagedRun(f"{run_dir}: its manifest's {key} is not a mapping")


def verify_run(run_dir: Path, run: str | None = None) -> dict:
    """The run's manifest, after checking that the directory is the run it claims (``run``, where
    the caller knows which run it should be) and every file it records, for size and sha256."""
    run_dir = Path(run_dir)
    manifest = load_manifest(run_dir)
    claimed = claimed_run(run_dir, manifest)
    if run is not None and claimed != run:
        raise DamagedRun(f"{run_dir}: its manifest says it is {claimed}, not {run}")
    check_identity(run_dir, claimed)
    if manifest.get("status") != "completed":
        return manifest
    check_fields(run_dir, manifest)
    records = manifest.get("files")
    if not records:
        raise DamagedRun(
            f"{run_dir}: manifest.json records no file sizes and hashes (made before they existed); "
            "regenerate the run with `stairbench run`"
        )
    if not isinstance(records, dict):
        raise DamagedRun(f"{run_dir}: the manifest's files are not a mapping of names to records")
    for name, record in records.items():
        if name == MANIFEST or name not in MAX_BYTES:
            raise DamagedRun(
                f"{run_dir}: the manifest records {name!r}, which is not a file a run has (valid "
                f"names: {', '.join(RUN_FILES)})"
            )
        hash_run_file(run_dir, name, record)
    return manifest


# ---- a whole tree -----------------------------------------------------------------------------------
@dataclass
class Tree:
    """What a tree holds: its verified runs by path, and one line for each run that is not one."""

    root: Path
    runs: dict[str, Path] = field(default_factory=dict)  # completed and verified
    manifests: dict[str, dict] = field(default_factory=dict)
    failed: list[str] = field(default_factory=list)  # status other than completed
    damaged: list[str] = field(default_factory=list)  # unreadable, altered, outside itself
    conflicts: list[str] = field(default_factory=list)  # a manifest that is not its path's run

    def check(self, allow_incomplete: bool = False) -> None:
        """Refuse a tree whose runs are not their paths' (always), or that has damaged runs (unless
        ``allow_incomplete``, which goes on with the verified ones)."""
        if self.conflicts:
            raise DamagedRun(
                f"{self.root}: {len(self.conflicts)} run directories are not the runs they claim; a run's "
                "identity is its path:\n  " + "\n  ".join(self.conflicts)
            )
        if self.damaged and not allow_incomplete:
            raise DamagedRun(
                f"{len(self.damaged)} damaged runs; fix or rerun them, or pass --allow-incomplete:\n  "
                + "\n  ".join(self.damaged)
            )


def run_directories(root: Path) -> tuple[list[Path], list[str]]:
    """Every directory under ``root`` with a manifest entry, and a line for each symbolic link met
    on the way (never followed: a tree's runs are inside it)."""
    found, links = [], []
    for dirpath, dirnames, filenames in os.walk(root, followlinks=False):
        here = Path(dirpath)
        links += [
            f"{here / d}: a symbolic link inside the tree, not followed"
            for d in sorted(dirnames)
            if (here / d).is_symlink()
        ]
        if MANIFEST in filenames or MANIFEST in dirnames:
            found.append(here)
    return sorted(found), links


def scan_tree(root: str | os.PathLike) -> Tree:
    """Every run under ``root``, verified, each at the path it claims."""
    tree = Tree(Path(root))
    if not tree.root.is_dir():
        raise FileNotFoundError(f"{root} is not a directory")
    directories, links = run_directories(tree.root)
    tree.damaged += links
    claims: dict[str, list[Path]] = {}
    for run_dir in directories:
        try:
            manifest = load_manifest(run_dir)
            run = claimed_run(run_dir, manifest)
        except DamagedRun as err:
            tree.damaged.append(str(err))
            continue
        claims.setdefault(run, []).append(run_dir)
    for run, dirs in sorted(claims.items()):
        if len(dirs) > 1:
            tree.conflicts.append(f"{run} is claimed by {len(dirs)} directories: " + ", ".join(map(str, dirs)))
            continue
        try:
            check_identity(dirs[0], run)
        except DamagedRun as err:
            tree.conflicts.append(str(err))
            continue
        try:
            manifest = verify_run(dirs[0], run)
        except DamagedRun as err:
            tree.damaged.append(str(err))
            continue
        if manifest.get("status") != "completed":
            tree.failed.append(f"{dirs[0]} (status {manifest.get('status')!r}; see its manifest.json)")
            continue
        tree.runs[run], tree.manifests[run] = dirs[0], manifest
    return tree


def completed_runs(out_root: str | os.PathLike) -> dict[str, Path]:
    """Run path (``[<task>/]backend/condition/[learner/]seedK``) to directory, for every verified completed run under
    ``out_root``; a tree with runs that are not their paths' is refused."""
    tree = scan_tree(out_root)
    tree.check(allow_incomplete=True)
    return tree.runs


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
    return RunSpec(
        cfg["backend"],
        Condition(cfg["reward"], cfg["noise"]),
        cfg["seed"],
        cfg["steps"],
        cfg.get("learner", DEFAULT_LEARNER),
        cfg.get("task", DEFAULT_TASK),
        cfg.get("robot_name", DEFAULT_ROBOT_NAME),
    ), cfg


def load_policy(run_dir: str | os.PathLike):
    """The stored policy of a verified run, rebuilt from its manifest's config and its tensors alone
    (:mod:`stairbench.benchmark.policies`); only a policy file its manifest records is read."""
    from stairbench.benchmark.policies import POLICY_FILE, SB3_FILE, policy_from_sb3_zip, policy_from_tensors

    run_dir = Path(run_dir)
    manifest = load_manifest(run_dir)
    records = manifest.get("files") or {}
    for name, rebuild in ((POLICY_FILE, policy_from_tensors), (SB3_FILE, policy_from_sb3_zip)):
        if name in records:
            return rebuild(read_run_file(run_dir, name, records[name]), manifest["config"], str(run_dir / name))
    raise FileNotFoundError(f"{run_dir}: its manifest records no {POLICY_FILE} or {SB3_FILE}")


# ---- a run's evaluation, rewritten by ``stairbench evaluate`` ----------------------------------
def evaluated_in(manifest: dict) -> list[str]:
    """The backends a run's ``evaluation.csv`` holds, as its manifest records them."""
    if "evaluation.csv" not in manifest.get("files", {}):
        return []
    return list(manifest.get("evaluation", {}).get("test_backends", []))


def evaluated_by(manifest: dict, backend: str, state: dict) -> bool:
    """Whether the run's latest rows of ``backend`` came from the committed code ``state`` names:
    those of the last evaluation that added them, or else the training's own."""
    if backend not in evaluated_in(manifest):
        return False
    later = [a for a in manifest["evaluation"].get("added", []) if backend in a["test_backends"]]
    source = later[-1] if later else manifest
    return source["git_commit"] == state["git_commit"] and source["git_dirty"] is False


def without_rows_of(text: str, test_backends: list[str]) -> str:
    """``evaluation.csv``'s text without the rows tested in ``test_backends``; the other rows are
    kept byte for byte."""
    header, *lines = text.splitlines(keepends=True)
    column = header.rstrip("\n").split(",").index("test_backend")
    return header + "".join(line for line in lines if line.split(",")[column] not in test_backends)


def add_evaluation(run_dir: Path, manifest: dict, rows: str, test_backends: list[str], replace: bool, state: dict):
    """Store a run's new ``evaluation.csv`` rows (CSV text with its header) of ``test_backends``:
    beside the rows it holds, or in place of theirs with ``replace``.  The manifest's
    ``evaluation.added`` names the backends each later evaluation added (and, under ``replaced``,
    those whose rows it replaced), with ``state``: the commit and package versions that produced
    their rows (the run's own ``git_commit`` is its training's)."""
    done = evaluated_in(manifest)
    text = without_rows_of(read_run_file(run_dir, "evaluation.csv", manifest["files"]["evaluation.csv"]).decode(),
                           test_backends) if done else ""  # fmt: skip
    text = text + rows.split("\n", 1)[1] if text else rows
    previous = manifest.get("evaluation", {})
    record: dict = {"test_backends": test_backends}
    if replace:
        record["replaced"] = [b for b in test_backends if b in done]
    manifest["evaluation"] = {
        **previous,
        "test_backends": done + [b for b in test_backends if b not in done],
        "added": [*previous.get("added", []), {**record, **state}],
    }
    write_files(run_dir, manifest, {"evaluation.csv": text.encode()})


def robot_evaluated(manifest: dict) -> set[tuple[str, str]]:
    """The (test robot, test backend) pairs a run's ``robots.csv`` holds, as its manifest records them."""
    if ROBOT_FILE not in manifest.get("files", {}):
        return set()
    return {(robot, backend) for robot, backend in manifest.get("robot_evaluation", {}).get("done", [])}


def add_robot_evaluation(
    run_dir: Path, manifest: dict, rows: str, test_robot: str, test_backends: list[str], state: dict
) -> None:
    """Store a run's rows on another robot (CSV text with its header) beside those its
    ``robots.csv`` holds; the manifest's ``robot_evaluation`` names every (robot, backend) pair
    done, and each addition with ``state``, the commit and versions that produced its rows."""
    records = manifest.get("files", {})
    text = read_run_file(run_dir, ROBOT_FILE, records[ROBOT_FILE]).decode() if ROBOT_FILE in records else ""
    text = text + rows.split("\n", 1)[1] if text else rows
    previous = manifest.get("robot_evaluation", {})
    pairs = [[test_robot, b] for b in test_backends]
    manifest["robot_evaluation"] = {
        "done": [*previous.get("done", []), *pairs],
        "added": [*previous.get("added", []), {"pairs": pairs, **state}],
    }
    write_files(run_dir, manifest, {ROBOT_FILE: text.encode()})


def load_robot_evaluations(runs: dict[str, Path]) -> pd.DataFrame:
    """The rows of every run's policy on another robot, from the runs that have them (none: empty)."""
    frames = [pd.read_csv(d / ROBOT_FILE) for d in runs.values() if (d / ROBOT_FILE).exists()]
    return pd.concat(frames, ignore_index=True) if frames else pd.DataFrame()


def load_evaluations(root: Path, runs: dict[str, Path]) -> pd.DataFrame:
    """Every run's evaluation rows; a run without them is an error that says how to fill them in."""
    lacking = [run for run, d in runs.items() if not (d / "evaluation.csv").exists()]
    if lacking:
        raise FileNotFoundError(
            f"{len(lacking)} runs under {root} have no evaluation.csv (first: {lacking[0]}); "
            f"run `stairbench evaluate {root}` to fill them in"
        )
    return pd.concat([pd.read_csv(d / "evaluation.csv") for d in runs.values()], ignore_index=True)
