"""A received tree stays inside itself: every verb that reads one refuses what would make it read
outside the tree, read without bound, or take one run for another.

Each attack is built on a copy of one stored baseline run, as someone who sends a tree would: they
control every byte of it, the manifest's sizes and hashes included.
"""

import contextlib
import hashlib
import json
import os
import shutil
import signal
import subprocess
import sys
from pathlib import Path

import pytest
from helpers import FAST_RUN, stairbench

from stairbench.benchmark.policies import UnsafePolicy
from stairbench.benchmark.run_config import RunConfig
from stairbench.benchmark.runner import is_complete, load_config
from stairbench.benchmark.store import (
    MAX_BYTES,
    DamagedRun,
    load_policy,
    load_run,
    read_manifest,
    scan_tree,
    verify_run,
)
from stairbench.cli import main

BASELINES = Path(__file__).parents[1] / "results" / "baselines"
RUN = "mujoco/default-none/seed0"


@contextlib.contextmanager
def within(seconds: int):
    """Fail, instead of hanging, if the block takes longer (a FIFO read would block for ever)."""

    def expire(*_):
        raise TimeoutError(f"took more than {seconds} s")

    previous = signal.signal(signal.SIGALRM, expire)
    signal.alarm(seconds)
    try:
        yield
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, previous)


@pytest.fixture
def tree(tmp_path) -> Path:
    root = tmp_path / "tree"
    shutil.copytree(BASELINES / RUN, root / RUN)
    return root


def record(manifest_path: Path, name: str, size: int, sha256: str) -> None:
    manifest = json.loads(manifest_path.read_text())
    manifest["files"][name] = {"bytes": size, "sha256": sha256}
    manifest_path.write_text(json.dumps(manifest))


def names_dev_zero(root: Path) -> Path:
    record(root / RUN / "manifest.json", "/dev/zero", 1 << 40, "0" * 64)
    return root / RUN


def names_a_file_outside(root: Path) -> Path:
    outside = root.parent / "secret.txt"
    outside.write_text("not the tree's\n")
    data = outside.read_bytes()
    record(
        root / RUN / "manifest.json", "../" * 8 + str(outside).lstrip("/"), len(data), hashlib.sha256(data).hexdigest()
    )
    return root / RUN


def links_out_of_the_tree(root: Path) -> Path:
    outside = root.parent / "metrics.csv"
    shutil.move(root / RUN / "metrics.csv", outside)  # same bytes, so its record still matches
    (root / RUN / "metrics.csv").symlink_to(outside)
    return root / RUN


def is_a_fifo(root: Path) -> Path:
    (root / RUN / "metrics.csv").unlink()
    os.mkfifo(root / RUN / "metrics.csv")
    return root / RUN


def is_a_2_gb_sparse_file(root: Path) -> Path:
    path = root / RUN / "metrics.csv"
    with open(path, "r+b") as f:
        f.truncate(2 << 30)
    record(root / RUN / "manifest.json", "metrics.csv", 2 << 30, "0" * 64)
    return root / RUN


def disagrees_with_its_path(root: Path) -> Path:
    shutil.move(root / RUN, root / "mujoco/default-none/seed7")
    return root / "mujoco/default-none/seed7"


def two_directories_claim_one_run(root: Path) -> Path:
    shutil.copytree(root / RUN, root / "mujoco/default-none/again/seed0")
    return root / "mujoco/default-none/again/seed0"


ATTACKS = {  # what each one builds, the entry it names, and what the refusal says of it
    "/dev/zero": (names_dev_zero, "'/dev/zero'", "which is not a file a run has"),
    "a path outside the run": (names_a_file_outside, "secret.txt'", "which is not a file a run has"),
    "a symlink out of the tree": (links_out_of_the_tree, "metrics.csv", "is a symbolic link"),
    "a FIFO": (is_a_fifo, "metrics.csv", "is a FIFO, not a regular file"),
    "a 2 GB sparse metrics.csv": (is_a_2_gb_sparse_file, "metrics.csv", "records 2147483648 bytes"),
    "a manifest that disagrees with its path": (
        disagrees_with_its_path,
        "mujoco/default-none/seed0",
        "which is not its path",
    ),
    "two directories that claim one run": (
        two_directories_claim_one_run,
        "mujoco/default-none/seed0",
        "is claimed by 2 directories",
    ),
}


def verbs(root: Path, run_dir: Path, out: Path) -> dict[str, list[str]]:
    return {
        "analyze": ["analyze", str(root), "--out", str(out / "report")],
        "compare": ["compare", str(root), "--baseline", str(BASELINES)],
        "evaluate": ["evaluate", str(root), "--backend", "mujoco"],
        "render": ["render", str(run_dir), "--stair", "small", "--out", str(out / "climb.gif")],
    }


@pytest.mark.parametrize("attack", sorted(ATTACKS))
def test_every_verb_refuses_a_tampered_tree_naming_the_run_and_the_entry(tree, tmp_path, capsys, attack):
    build, entry, message = ATTACKS[attack]
    run_dir = build(tree)
    for verb, argv in verbs(tree, run_dir, tmp_path).items():
        if verb == "render" and attack == "two directories that claim one run":
            message = "which is not its path"  # render reads one directory: the one at the wrong path
        with within(20):
            code = main(argv)
        text = " ".join(capsys.readouterr().out.split())
        assert code != 0, (verb, text)
        assert message in text and entry in text and str(run_dir) in text, (verb, text)
        assert "Traceback" not in text
    assert not (tmp_path / "report" / "REPORT.md").exists() and not (tmp_path / "climb.gif").exists()
    assert read_manifest(run_dir) is not None  # refused, not destroyed


def test_the_refusal_shows_no_traceback_from_the_command_line(tree):
    is_a_fifo(tree)
    out = stairbench("compare", str(tree), "--baseline", str(BASELINES), check=False)
    assert out.returncode == 2 and "Traceback" not in out.stdout + out.stderr
    assert "metrics.csv is a FIFO" in " ".join(out.stdout.split())


def test_an_untouched_copy_compares_clean_in_a_handful_of_lines(tree, capsys):
    assert main(["compare", str(tree), "--baseline", str(BASELINES)]) == 0
    out = capsys.readouterr().out
    lines = out.strip().splitlines()
    assert len(lines) <= 12, out
    conditions = {str(m.parent.parent.relative_to(BASELINES)) for m in BASELINES.glob("**/seed*/manifest.json")}
    others = len(conditions) - 1  # every engine's and learner's condition but the one compared
    assert "compared 1 run of 1 condition in mujoco" in out and f"{others} baseline conditions have no new runs" in out
    assert lines[-1] == "all metrics within tolerance"
    assert main(["compare", str(tree), "--baseline", str(BASELINES), "--list-missing"]) == 0
    assert "  no new run: pybullet/sp-none/seed0" in capsys.readouterr().out.splitlines()
    assert main(["compare", str(tree), "--baseline", str(BASELINES), "--require-all"]) == 1
    assert f"--require-all: {others} baseline runs have no new counterpart" in capsys.readouterr().out  # their seed 0


def test_a_condition_the_baseline_lacks_is_an_error(tree, tmp_path, capsys):
    base = tmp_path / "base"
    shutil.copytree(BASELINES / "mujoco/nesm-none/seed0", base / "mujoco/nesm-none/seed0")
    assert main(["compare", str(tree), "--baseline", str(base)]) == 2
    assert "have no run in the baseline" in capsys.readouterr().out


def test_a_file_larger_than_its_record_is_read_only_one_byte_past_it(tree):
    path = tree / RUN / "evaluation.csv"
    with open(path, "ab") as f:
        f.write(b"x" * (1 << 20))
    with pytest.raises(DamagedRun, match=r"evaluation.csv has \d+\+ bytes"):
        verify_run(tree / RUN)


def test_a_manifest_above_its_bound_is_not_read(tree):
    with open(tree / RUN / "manifest.json", "ab") as f:
        f.truncate(MAX_BYTES["manifest.json"] + 1)
    with pytest.raises(DamagedRun, match=r"manifest.json has .* over the"):
        verify_run(tree / RUN)


def test_a_run_field_that_disagrees_with_the_config_is_refused(tree):
    manifest = json.loads((tree / RUN / "manifest.json").read_text())
    manifest["run"] = "mujoco/default-none/seed5"
    shutil.move(tree / RUN, tree / "mujoco/default-none/seed5")
    (tree / "mujoco/default-none/seed5/manifest.json").write_text(json.dumps(manifest))
    scan = scan_tree(tree)
    assert scan.runs == {} and "disagrees with its config" in scan.damaged[0]


def test_a_manifest_whose_fields_are_not_a_runs_is_refused_without_a_traceback(tree, capsys):
    manifest = json.loads((tree / RUN / "manifest.json").read_text())
    (tree / RUN / "manifest.json").write_text(json.dumps({**manifest, "versions": 5}))
    assert main(["compare", str(tree), "--baseline", str(BASELINES)]) == 2
    assert "its manifest's versions is not a mapping" in " ".join(capsys.readouterr().out.split())
    (tree / RUN / "manifest.json").write_text(json.dumps({**manifest, "config": {"backend": "mujoco"}}))
    with pytest.raises(DamagedRun, match="config is not a run's"):
        verify_run(tree / RUN)


def test_a_policy_file_that_the_manifest_does_not_record_is_never_read(tree):
    (tree / RUN / "policy.safetensors").symlink_to("/dev/zero")
    with within(20):
        assert load_policy(tree / RUN).predict  # the recorded policy.zip, not the planted file


def huge_network(run_dir: Path) -> None:
    manifest = json.loads((run_dir / "manifest.json").read_text())
    manifest["config"]["policy"]["net_arch"] = [1_000_000, 1_000_000]
    (run_dir / "manifest.json").write_text(json.dumps(manifest))


def test_a_config_asking_for_a_huge_network_is_refused_before_it_is_built(tree):
    huge_network(tree / RUN)
    with within(20), pytest.raises(UnsafePolicy, match="net_arch must be a list of 1 to 16 layer widths"):
        load_policy(tree / RUN)


def test_a_safetensors_header_claiming_more_than_its_bound_is_refused(tree, tmp_path):
    from stairbench.benchmark.policies import build_policy, policy_from_tensors, policy_to_bytes

    _, cfg = load_run(tree / RUN)
    data = policy_to_bytes(build_policy(cfg))
    policy_from_tensors(data, cfg)  # the genuine file loads
    forged = (1 << 40).to_bytes(8, "little") + data[8:]
    with pytest.raises(UnsafePolicy, match="header claims 1099511627776 bytes"):
        policy_from_tensors(forged, cfg)
    header_len = int.from_bytes(data[:8], "little")
    header = json.loads(data[8 : 8 + header_len])
    name = next(k for k in header if k != "__metadata__")
    header[name]["shape"] = [100_000, 100_000]
    text = json.dumps(header).encode()
    with pytest.raises(UnsafePolicy, match=f"tensor {name} is recorded as"):
        policy_from_tensors(len(text).to_bytes(8, "little") + text + data[8 + header_len :], cfg)


def test_resume_reruns_a_directory_that_claims_another_run(tree):
    spec, cfg = load_run(tree / RUN)
    config = RunConfig.parse({k: cfg[k] for k in load_config().mapping() if k != "name"})
    assert is_complete(tree, spec, config)
    shutil.move(tree / RUN, tree / "mujoco/default-none/seed1")
    impostor = type(spec)(spec.backend, spec.condition, 1, spec.steps)
    assert not is_complete(tree, impostor, config)


def test_resume_will_not_write_through_a_link_out_of_the_tree(tmp_path, capsys):
    out, elsewhere = tmp_path / "runs", tmp_path / "elsewhere"
    elsewhere.mkdir()
    (out / "mujoco").mkdir(parents=True)
    (out / "mujoco/default-none").symlink_to(elsewhere, target_is_directory=True)
    assert main(["run", "--conditions", "default-none", *FAST_RUN, "--workers", "1", "--out", str(out)]) == 2
    assert "a symbolic link inside the results tree" in capsys.readouterr().out
    assert list(elsewhere.iterdir()) == []


def test_a_run_leaves_nothing_in_the_temporary_directory(tmp_path):
    scratch = tmp_path / "tmp"
    scratch.mkdir()
    env = {**os.environ, "TMPDIR": str(scratch)}
    out = subprocess.run(
        [
            sys.executable,
            "-m",
            "stairbench",
            "run",
            "--conditions",
            "default-none",
            *FAST_RUN,
            "--workers",
            "1",
            "--out",
            str(tmp_path / "runs"),
        ],
        env=env,
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert out.returncode == 0, out.stdout + out.stderr
    assert (tmp_path / "runs" / RUN / "metrics.csv").exists()
    assert sorted(p.name for p in scratch.iterdir()) == []
