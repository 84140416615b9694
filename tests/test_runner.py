"""The runner at tiny scale: grid, tidy output, determinism, resuming, failures, Ray, Ctrl-C."""

import json
import os
import shutil
from pathlib import Path
from typing import ClassVar

import pandas as pd
import pytest

from stairbench import backends
from stairbench.benchmark.conditions import PAPER_CONDITIONS, Condition, RunSpec, grid, parse_condition
from stairbench.benchmark.runner import LocalExecutor, RayExecutor, execute, is_complete, load_config, sweep
from stairbench.benchmark.store import atomic_write, load_results, read_manifest, verify_run, write_manifest
from stairbench.benchmark.training import COLUMNS
from stairbench.cli import main

STEPS = 300
GOOD = [RunSpec("mujoco", Condition("default", "none"), seed, STEPS) for seed in (0, 1)]
BROKEN = RunSpec("mujoco", Condition("no-such-reward", "none"), 0, STEPS)


@pytest.fixture(scope="module")
def config():
    """The package config with a 2 x 2 held-out grid, evaluated in MuJoCo only, so each run's
    evaluation stays short."""
    return load_config().with_evaluation(grid=2, backends=["mujoco"])


@pytest.fixture(scope="module")
def swept(tmp_path_factory, config):
    out = tmp_path_factory.mktemp("runs")
    summary = sweep([*GOOD, BROKEN], out, config, LocalExecutor(2), progress=False)
    return out, summary


def test_the_paper_grid_is_six_conditions_by_three_seeds_per_backend():
    specs = grid()
    assert len(specs) == 6 * 3 * len(backends.BACKENDS)
    assert {s.condition for s in specs} == set(PAPER_CONDITIONS)
    assert {(s.backend, s.seed) for s in specs} == {(b, k) for b in backends.BACKENDS for k in range(3)}


def test_conditions_are_named_from_the_registries():
    assert parse_condition("sp-low") == Condition("sp", "low")
    assert parse_condition("nesm") == Condition("nesm", "none")
    with pytest.raises(ValueError, match="valid rewards"):
        parse_condition("speed-low")
    with pytest.raises(ValueError, match="valid noise levels"):
        parse_condition("sp-extreme")


def test_a_run_writes_a_tidy_file_a_manifest_and_a_policy(swept):
    out, summary = swept
    assert sorted(summary["completed"]) == sorted(s.relpath for s in GOOD)
    run_dir = out / GOOD[0].relpath
    df = pd.read_csv(run_dir / "metrics.csv")
    assert list(df.columns) == COLUMNS
    assert set(df.phase) == {"learn", "test"}
    assert set(df[df.phase == "test"].stair) == {"small", "medium", "big"}
    assert {"return", "instability", "projection", "success", "length"} <= set(df.metric)
    assert df["update"].max() >= 2 and df.timestep.max() >= STEPS
    manifest = json.loads((run_dir / "manifest.json").read_text())
    assert manifest["status"] == "completed" and manifest["env_id"] == "StairClimb-v1"
    for key in (
        "config",
        "config_hash",
        "versions",
        "platform",
        "command",
        "wall_seconds",
        "physics_seconds",
        "git_commit",
        "git_dirty",
        "evaluation",
        "files",
    ):
        assert key in manifest
    assert len(manifest["git_commit"]) == 40
    assert manifest["platform"]["cpu"] and manifest["platform"]["cpu_capability"]
    assert set(manifest["files"]) == {"metrics.csv", "policy.safetensors", "evaluation.csv"}
    assert manifest["files"]["policy.safetensors"]["bytes"] == (run_dir / "policy.safetensors").stat().st_size
    assert (
        manifest["config"]["ppo"]["n_steps"] == 128
        and manifest["config_name"] == "ppo2"
        and manifest["versions"]["torch"] == "2.13.0+cpu"
    )
    # the engines evaluated in are recorded, and are not part of the config that decides the numbers
    assert manifest["evaluation"]["test_backends"] == ["mujoco"]
    assert "backends" not in manifest["config"]["evaluation"]
    assert (run_dir / "policy.safetensors").stat().st_size > 1000


def test_test_episodes_come_after_the_first_update_and_at_the_end(swept, config):
    out, _ = swept
    df = pd.read_csv(out / GOOD[0].relpath / "metrics.csv")
    updates = sorted(df[df.phase == "test"]["update"].unique())
    assert updates[0] == config.test.first and config.test.unit == "update" and updates[-1] == df["update"].max()


def test_the_same_run_twice_gives_identical_metrics(swept, config):
    out, _ = swept
    again = execute(GOOD[0], config)
    assert again["files"]["metrics.csv"] == (out / GOOD[0].relpath / "metrics.csv").read_bytes()


def test_a_failing_run_is_recorded_and_the_others_complete(swept):
    out, summary = swept
    assert summary["failed"] == [BROKEN.relpath]
    manifest = json.loads((out / BROKEN.relpath / "manifest.json").read_text())
    assert manifest["status"] == "failed" and "no-such-reward" in manifest["traceback"]
    assert not (out / BROKEN.relpath / "metrics.csv").exists()
    assert len(load_results(out).seed.unique()) == 2


def test_a_second_sweep_skips_completed_runs_and_reruns_failed_ones(swept, config):
    out, _ = swept
    stamp = (out / GOOD[0].relpath / "manifest.json").stat().st_mtime_ns
    summary = sweep([*GOOD, BROKEN], out, config, LocalExecutor(1), progress=False)
    assert sorted(summary["skipped"]) == sorted(s.relpath for s in GOOD)
    assert summary["failed"] == [BROKEN.relpath]
    assert (out / GOOD[0].relpath / "manifest.json").stat().st_mtime_ns == stamp


def test_a_run_of_another_env_version_is_not_skipped(swept, config, tmp_path, monkeypatch):
    out, _ = swept
    copy = tmp_path / "copy"
    shutil.copytree(out, copy)
    assert is_complete(copy, GOOD[0], config)
    manifest = read_manifest(copy / GOOD[0].relpath)
    write_manifest(copy / GOOD[0].relpath, {**manifest, "env_id": "StairClimb-v0"})
    assert not is_complete(copy, GOOD[0], config)
    del manifest["env_id"]  # made before manifests recorded it: its config hash decides
    write_manifest(copy / GOOD[0].relpath, manifest)
    assert is_complete(copy, GOOD[0], config)


def test_a_changed_config_is_not_skipped(swept, config, tmp_path):
    out, _ = swept
    changed = config.with_sections(ppo={**config.sections["ppo"], "learning_rate": 1e-4})

    class Recorder:
        seen: ClassVar[list] = []

        def run(self, task, specs, cfg):
            self.seen.extend(specs)
            return iter(())

    sweep(GOOD, out, changed, Recorder(), progress=False)
    assert Recorder.seen == GOOD


def test_every_backend_trains_tests_and_evaluates_a_run_that_the_store_accepts(backend_name, config, tmp_path):
    """One PPO update in each registered engine, written by the sweep: the smoke pipeline covers
    MuJoCo and PyBullet only, so this is where every other engine meets training, the test rounds,
    the evaluation and the run store."""
    cfg = config.with_evaluation(backends=[backend_name])
    spec = RunSpec(backend_name, Condition("default", "none"), 0, 128)
    summary = sweep([spec], tmp_path, cfg, LocalExecutor(1), progress=False)
    assert summary["completed"] == [spec.relpath], summary
    run_dir = tmp_path / spec.relpath
    verify_run(run_dir)
    metrics = pd.read_csv(run_dir / "metrics.csv")
    assert set(metrics.backend) == {backend_name} and metrics["update"].max() >= 1
    assert set(metrics[metrics.phase == "test"].stair) == {"small", "medium", "big"}
    evaluation = pd.read_csv(run_dir / "evaluation.csv")
    assert set(evaluation.test_backend) == {backend_name}
    assert evaluation[evaluation.metric == "length"].value.between(1, 100).all()
    assert len(evaluation[evaluation.metric == "success"]) == 3 + 2 * 2  # Table I and the 2 x 2 held-out grid


def test_the_ray_executor_gives_the_local_results(swept, config, tmp_path):
    out, _ = swept
    ray_executor = RayExecutor(num_cpus=1)
    try:
        summary = sweep(GOOD[:1], tmp_path, config, ray_executor, progress=False)
        niceness = ray_executor.ray.get(ray_executor.ray.remote(lambda: os.nice(0)).remote())
    finally:
        ray_executor.close()
    run = GOOD[0].relpath
    assert summary["completed"] == [run]
    assert niceness == os.nice(0)  # not Ray's default of 15, which any busy neighbour starves
    for name in ("metrics.csv", "evaluation.csv"):
        assert (tmp_path / run / name).read_text() == (out / run / name).read_text()


def test_interrupted_writes_leave_no_partial_file(tmp_path, monkeypatch):
    target = tmp_path / "metrics.csv"

    def interrupted(src, dst):
        raise KeyboardInterrupt

    monkeypatch.setattr(os, "replace", interrupted)
    with pytest.raises(KeyboardInterrupt):
        atomic_write(target, b"a,b\n1,2\n")
    assert list(tmp_path.iterdir()) == []


def test_ctrl_c_during_a_sweep_keeps_finished_runs_whole(swept, config, tmp_path):
    _out, _ = swept
    finished = execute(GOOD[0], config)

    class InterruptedAfterOne:
        def run(self, task, specs, cfg):
            yield finished
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        sweep(GOOD, tmp_path, config, InterruptedAfterOne(), progress=False)
    files = sorted(p.relative_to(tmp_path).as_posix() for p in tmp_path.rglob("*") if p.is_file())
    assert files == [
        f"{GOOD[0].relpath}/{name}" for name in ("evaluation.csv", "manifest.json", "metrics.csv", "policy.safetensors")
    ]


def test_run_evaluates_in_the_engines_it_trains_unless_told():
    from stairbench.cli import eval_backends

    specs = grid(["mujoco"], ["default"], 1, 300)
    assert eval_backends(None, specs) == ["mujoco"]
    assert eval_backends(["pybullet", "mujoco"], specs) == ["mujoco", "pybullet"]
    with pytest.raises(ValueError, match="valid backends"):
        eval_backends(["gazebo"], specs)


def test_cli_list_and_dry_run(capsys, tmp_path):
    assert main(["list"]) == 0
    assert f"{6 * 3 * len(backends.BACKENDS)} runs" in capsys.readouterr().out
    assert (
        main(
            [
                "run",
                "--backend",
                "mujoco",
                "--conditions",
                "sp-low",
                "--seeds",
                "2",
                "--out",
                str(tmp_path),
                "--dry-run",
            ]
        )
        == 0
    )
    text = capsys.readouterr().out
    assert "would run mujoco/sp-low/seed0" in text and "seed1" in text
    assert main(["run", "--conditions", "speed", "--dry-run"]) == 2
    assert "valid rewards" in capsys.readouterr().out


def test_the_sb3_configuration_is_the_one_its_stored_runs_were_made_with():
    """``--config sb3`` names the configuration of results/variants/ppo-sb3 exactly (the same config
    hash), and the default is the PPO2 mapping, a different one."""
    from stairbench.benchmark.runner import config_hash
    from stairbench.benchmark.store import load_run

    stored = Path(__file__).parents[1] / "results" / "variants" / "ppo-sb3" / "mujoco" / "default-none" / "seed0"
    spec, _ = load_run(stored)
    recorded = json.loads((stored / "manifest.json").read_text())["config_hash"]
    assert config_hash(load_config("sb3").payload(spec)) == recorded
    assert config_hash(load_config().payload(spec)) != recorded
    assert load_config().name == "ppo2" and load_config("sb3").sections["ppo"]["n_epochs"] == 10


def test_an_unknown_configuration_is_named_with_the_valid_ones(tmp_path):
    with pytest.raises(FileNotFoundError, match="ppo2, sb3"):
        load_config("ppo3")
    bad = tmp_path / "bad.yaml"
    bad.write_text("ppo: {n_steps: 128}\n")
    with pytest.raises(ValueError, match=r"missing section\(s\) env, test, evaluation"):
        load_config(bad)


def test_two_sweeps_on_one_tree_train_each_run_once(tmp_path):
    """Started together, two sweeps of one grid on one tree split its runs between them by their
    claims: every run is trained once, and a sweep says which runs it left to the other."""
    import re
    import subprocess

    from helpers import FAST_RUN, STAIRBENCH

    out = tmp_path / "runs"
    command = [*STAIRBENCH, "run", *FAST_RUN, "--conditions", "default", "sp", "--workers", "1", "--out", str(out)]
    sweeps = [subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True) for _ in range(2)]
    texts = [p.communicate(timeout=600)[0] for p in sweeps]
    assert all(p.returncode == 0 for p in sweeps), texts
    completed = [int(re.search(r"completed (\d+), skipped", " ".join(t.split())).group(1)) for t in texts]
    assert sum(completed) == 2, texts
    assert not (out / ".claims").exists()
    for condition in ("default-none", "sp-none"):
        assert json.loads((out / "mujoco" / condition / "seed0" / "manifest.json").read_text())["status"] == "completed"


def test_a_claim_is_kept_while_its_process_lives_and_taken_over_when_it_has_ended(tmp_path):
    from stairbench.benchmark.runner import claim, claim_path, release

    spec = RunSpec("mujoco", Condition("default"), 0, 128)
    held = claim(tmp_path, spec)
    assert held is not None and claim(tmp_path, spec) is None  # our own live claim
    ended = subprocess_pid_that_has_ended()
    held.write_text(json.dumps({"pid": ended, "host": os.uname().nodename, "taken": 0}))
    again = claim(tmp_path, spec)
    assert again == claim_path(tmp_path, spec) and json.loads(again.read_text())["pid"] == os.getpid()
    release([again])
    assert not (tmp_path / ".claims").exists()


def subprocess_pid_that_has_ended() -> int:
    import subprocess

    process = subprocess.Popen(["true"])
    process.wait()
    return process.pid


def test_a_run_configuration_is_frozen_validated_and_leaves_the_registered_one_alone():
    import dataclasses

    from stairbench.benchmark.run_config import RunConfig

    config = load_config()
    with pytest.raises(dataclasses.FrozenInstanceError):
        config.evaluation = None  # type: ignore[misc]
    with pytest.raises(ValueError, match="evaluation section must be"):
        config.with_evaluation(grid=3)
    shorter = config.mapping()
    del shorter["env"]["max_steps"]
    with pytest.raises(ValueError, match=r"learner 'ppo'.*env section lacks max_steps"):
        RunConfig.parse(shorter)
    wider = config.with_evaluation(grid=6, backends=["dart"])
    assert (wider.evaluation.grid, wider.evaluation.backends, config.evaluation.grid) == (6, ("dart",), 4)
    spec = RunSpec("mujoco", Condition("default", "none"), 0, 10_000)
    assert wider.payload(spec)["evaluation"] == {"grid": 6} and "backends" not in str(config.payload(spec))
    assert RunConfig.parse(config.mapping()) == config
