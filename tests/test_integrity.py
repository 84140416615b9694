"""Result files prove their integrity; evaluation fills in what is missing; analyze only reads.

Every test works on a copy of the smoke pipeline's real run tree (`conftest.smoke`).
"""

import dataclasses
import json
import shutil

import pandas as pd
import pytest
from helpers import SMOKE_BACKENDS, stairbench
from synthetic import build_tree

from stairbench import backends
from stairbench.analysis.pipeline import analyze
from stairbench.backends.mujoco import MujocoBackend
from stairbench.backends.params import MUJOCO
from stairbench.benchmark.evaluation import fill_in
from stairbench.benchmark.store import DamagedRun, read_manifest, verify_run

RUN = "mujoco/default-none/seed0"


@pytest.fixture
def copy(smoke, tmp_path):
    runs, _ = smoke
    out = tmp_path / "runs"
    shutil.copytree(runs, out)
    return out


def truncate(path):
    path.write_bytes(path.read_bytes()[:500])


def corrupt_manifest(path):
    path.write_text(path.read_text()[: len(path.read_text()) // 2])


def alter_one_byte(path):
    data = bytearray(path.read_bytes())
    data[len(data) // 2] ^= 0x01
    path.write_bytes(bytes(data))


DAMAGE = {
    "truncated metrics.csv": ("metrics.csv", truncate),
    "corrupt manifest.json": ("manifest.json", corrupt_manifest),
    "missing policy.safetensors": ("policy.safetensors", lambda p: p.unlink()),
    "one byte of evaluation.csv altered": ("evaluation.csv", alter_one_byte),
}


@pytest.mark.parametrize("damage", sorted(DAMAGE))
def test_damaged_files_make_analyze_and_compare_fail_naming_the_run(smoke, copy, tmp_path, damage):
    runs, _ = smoke
    name, spoil = DAMAGE[damage]
    spoil(copy / RUN / name)
    with pytest.raises(DamagedRun):
        verify_run(copy / RUN)
    out = stairbench("analyze", str(copy), "--out", str(tmp_path / "report"), check=False)
    assert out.returncode != 0
    assert str(copy / RUN) in out.stdout.replace("\n", "")
    assert not (tmp_path / "report" / "REPORT.md").exists()
    if name != "manifest.json":  # a run without a readable manifest is not a run compare can pair
        cmp_ = stairbench("compare", str(copy), "--baseline", str(runs), check=False)
        assert cmp_.returncode != 0
        assert str(copy / RUN) in cmp_.stdout.replace("\n", "") and name in cmp_.stdout.replace("\n", "")


def test_allow_incomplete_reports_on_the_rest_and_says_what_is_missing(mujoco_copy, tmp_path):
    copy = mujoco_copy
    shutil.rmtree(copy / "mujoco/sp-none/seed0")
    truncate(copy / RUN / "metrics.csv")
    assert stairbench("analyze", str(copy), "--out", str(tmp_path / "r1"), check=False).returncode != 0
    stairbench("analyze", str(copy), "--out", str(tmp_path / "r2"), "--allow-incomplete", "--no-figures")
    report = (tmp_path / "r2" / "REPORT.md").read_text()
    top = report.split("## Headline")[0]
    assert "Incomplete: 2 runs" in top
    assert f"missing: {copy / 'mujoco/sp-none/seed0'}" in top
    assert f"damaged: {copy / RUN}: metrics.csv" in top


def test_analyze_reads_files_and_constructs_no_backend(mujoco_copy, tmp_path, monkeypatch):
    class Unbuildable(MujocoBackend):
        def __init__(self, *args, **kwargs):
            raise AssertionError("analyze constructed a physics backend")

    for name in list(backends.BACKENDS):
        monkeypatch.setitem(backends.BACKENDS, name, Unbuildable)
    # without figures: they are drawn in a spawned process, which this monkeypatch does not reach
    report = analyze(mujoco_copy, tmp_path / "report", figures=False).report
    assert "Generalisation to unseen staircases" in report.read_text()


def test_evaluate_fills_in_a_backend_registered_later_and_resumes(copy):
    @backends.register_backend("mujoco-2ms")
    class FineMujoco(MujocoBackend):
        def __init__(self, robot, control_period):
            super().__init__(robot, control_period, dataclasses.replace(MUJOCO, timestep=0.002))

    try:
        before = (copy / RUN / "evaluation.csv").read_text()
        done = fill_in(copy, SMOKE_BACKENDS, progress=False)
        assert done["evaluated"] == [] and len(done["up to date"]) == 6 * len(SMOKE_BACKENDS)
        one = copy / "mujoco/default-none"
        done = fill_in(one, ["mujoco-2ms"], progress=False)
        assert done["evaluated"] == [RUN]
        after = (copy / RUN / "evaluation.csv").read_text()
        assert after.startswith(before)
        assert "mujoco-2ms" in after and "mujoco-2ms" not in before
        manifest = verify_run(copy / RUN)
        assert manifest["evaluation"]["test_backends"] == [*SMOKE_BACKENDS, "mujoco-2ms"]
        added = manifest["evaluation"]["added"]
        assert [a["test_backends"] for a in added] == [["mujoco-2ms"]] and len(added[0]["git_commit"]) == 40
        assert added[0]["platform"]["cpu"] and added[0]["versions"]["torch"]
        stamp = (copy / RUN / "evaluation.csv").stat().st_mtime_ns
        assert fill_in(one, ["mujoco-2ms"], progress=False)["up to date"] == [RUN]
        assert (copy / RUN / "evaluation.csv").stat().st_mtime_ns == stamp
    finally:
        backends.BACKENDS.pop("mujoco-2ms")


def mujoco_at(timestep: float):
    class Fine(MujocoBackend):
        def __init__(self, robot, control_period):
            super().__init__(robot, control_period, dataclasses.replace(MUJOCO, timestep=timestep))

    return Fine


def test_evaluate_replace_swaps_the_rows_of_a_backend_whose_model_changed_and_resumes(copy, monkeypatch):
    from stairbench.core import provenance

    one = copy / "mujoco/default-none"
    monkeypatch.setitem(backends.BACKENDS, "mujoco-fine", mujoco_at(0.004))
    fill_in(one, ["mujoco-fine"], progress=False)
    before = (copy / RUN / "evaluation.csv").read_text()
    monkeypatch.setitem(backends.BACKENDS, "mujoco-fine", mujoco_at(0.002))
    monkeypatch.setattr(provenance, "git_state", lambda: {"git_commit": "f" * 40, "git_dirty": False})
    assert fill_in(one, ["mujoco-fine"], progress=False, replace=True)["evaluated"] == [RUN]
    after = (copy / RUN / "evaluation.csv").read_text()

    def rows(text, fine):
        return [line for line in text.splitlines()[1:] if (",mujoco-fine," in line) == fine]

    assert rows(after, False) == rows(before, False)  # every other engine's rows, byte for byte
    assert len(rows(after, True)) == len(rows(before, True)) and rows(after, True) != rows(before, True)
    manifest = verify_run(copy / RUN)
    assert manifest["evaluation"]["test_backends"] == [*SMOKE_BACKENDS, "mujoco-fine"]
    assert manifest["evaluation"]["added"][-1]["replaced"] == ["mujoco-fine"]
    assert fill_in(one, ["mujoco-fine"], progress=False, replace=True)["up to date"] == [RUN]
    with pytest.raises(ValueError, match="--backend"):
        fill_in(one, None, progress=False, replace=True)


def test_the_manifest_records_the_commit_and_every_file(smoke):
    runs, _ = smoke
    manifest = read_manifest(runs / RUN)
    assert len(manifest["git_commit"]) == 40 and isinstance(manifest["git_dirty"], bool)
    assert sorted(manifest["files"]) == ["evaluation.csv", "metrics.csv", "policy.safetensors"]


def test_compare_output_is_whole_when_piped_and_json_parses(smoke):
    runs, _ = smoke
    piped = stairbench("compare", str(runs), "--baseline", str(runs))
    assert "…" not in piped.stdout and "mujoco/default-none" in piped.stdout and "test_return" in piped.stdout
    data = json.loads(stairbench("compare", str(runs), "--baseline", str(runs), "--format", "json").stdout)
    assert data["ok"] is True and data["missing"] == []
    assert {r["condition"] for r in data["rows"]} >= {"mujoco/default-none", "pybullet/sp-none"}


def test_a_damaged_run_is_not_taken_as_complete_by_the_next_sweep(copy):
    from stairbench.benchmark.run_config import RunConfig
    from stairbench.benchmark.runner import is_complete, load_config
    from stairbench.benchmark.store import load_run

    spec, cfg = load_run(copy / RUN)
    config = RunConfig.parse({k: cfg[k] for k in load_config().mapping() if k != "name"})
    assert is_complete(copy, spec, config)
    truncate(copy / RUN / "evaluation.csv")
    assert not is_complete(copy, spec, config)


# ---- on the smoke tree, with a plugin's condition (tests/test_plugins.py has the rest) ----


@pytest.fixture
def damaged(smoke, tmp_path):
    runs, _ = smoke
    tree = tmp_path / "damaged"
    shutil.copytree(runs, tree)
    (tree / "mujoco/default-none/seed0/manifest.json").write_text("{not json")
    csv = tree / "pybullet/sp-none/seed0/metrics.csv"
    csv.write_bytes(csv.read_bytes()[:-100])
    policy = tree / "pybullet/nesm-none/seed0/policy.safetensors"
    data = bytearray(policy.read_bytes())
    data[-1] ^= 0xFF
    policy.write_bytes(bytes(data))
    return runs, tree


def test_compare_fails_on_a_damaged_tree_and_names_each_run(damaged):
    runs, tree = damaged
    for new, base in ((tree, runs), (runs, tree)):
        out = stairbench("compare", str(new), "--baseline", str(base), check=False)
        text = " ".join(out.stdout.split())
        assert out.returncode != 0 and "3 damaged runs" in text
        assert "mujoco/default-none/seed0: manifest.json is not valid JSON" in text
        assert (
            "pybullet/sp-none/seed0: metrics.csv has" in text and "pybullet/nesm-none/seed0: policy.safetensors" in text
        )
    allowed = stairbench("compare", str(tree), "--baseline", str(runs), "--allow-incomplete")
    assert "3 damaged runs left out" in " ".join(allowed.stdout.split())


def test_a_plugin_condition_joins_the_tables_and_aggregates_but_not_the_claims(smoke, mujoco_copy, tmp_path):
    _, report = smoke
    tree = mujoco_copy
    build_tree(tree, ["mujoco"], ["stay-low"])  # the plugin's reward, registered by its entry point
    out = tmp_path / "report"
    stairbench("analyze", str(tree), "--out", str(out), "--no-figures")
    aggregates = pd.read_csv(out / "tables/aggregates.csv")
    assert "stay-low-none" in set(aggregates.condition)
    improvement = pd.read_csv(out / "tables/improvement.csv")
    assert ((improvement.X == "stay-low-none") & (improvement.Y == "default-none")).any()
    keys = ["backend", "claim", "verdict", "value"]
    with_plugin = pd.read_csv(out / "claims.csv")[keys]
    without = pd.read_csv(report / "claims.csv")[keys]
    pd.testing.assert_frame_equal(with_plugin, without[without.backend == "mujoco"].reset_index(drop=True))
    assert "Conditions beyond the paper's six: stay-low-none" in (out / "REPORT.md").read_text()
