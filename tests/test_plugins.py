"""Plugins: a user's reward, noise level or backend by name, from the CLI and on every executor."""

import json
import textwrap
from pathlib import Path

import pytest
from helpers import FAST_RUN, stairbench

from stairbench.benchmark.noise import NOISE_LEVELS
from stairbench.rewards import REWARDS

EXAMPLE = Path(__file__).parents[1] / "examples" / "stairbench-stay-low"


def plugin_file(tmp_path: Path, name: str, body: str) -> Path:
    path = tmp_path / f"{name}.py"
    path.write_text(textwrap.dedent(body))
    return path


FILE_REWARD = """
    from stairbench.rewards import StepMeasures, register_reward

    @register_reward("file-reward")
    def file_reward(m: StepMeasures) -> dict[str, float]:
        return {"progress": m.progress}
"""


def manifest(run_dir: Path) -> dict:
    return json.loads((run_dir / "manifest.json").read_text())


def test_the_example_plugin_is_registered_through_its_entry_points():
    """`make venv` installs examples/stairbench-stay-low; importing the registries loads it."""
    from stairbench.core.provenance import module_record

    assert "stay-low" in REWARDS and NOISE_LEVELS["very-low"] == 0.05
    record = module_record(REWARDS["stay-low"].__module__)
    assert (record["distribution"], record["version"]) == ("stairbench-stay-low", "0.1.0")


def test_readmes_hyphenated_reward_runs_from_the_cli_in_a_spawned_worker(tmp_path):
    """The condition name is read with the registries: ``stay-low-very-low`` is the reward
    ``stay-low`` with the noise level ``very-low``, and a spawned worker finds both through the
    entry points."""
    out = tmp_path / "runs"
    stairbench("run", "--conditions", "stay-low-very-low", "--workers", "1", *FAST_RUN, "--out", str(out))
    m = manifest(out / "mujoco/stay-low-very-low/seed0")
    assert m["status"] == "completed" and m["config"]["reward"] == "stay-low"
    code = m["code"]["reward"]
    assert (code["module"], code["distribution"], code["version"]) == (
        "stairbench_stay_low",
        "stairbench-stay-low",
        "0.1.0",
    )
    import hashlib

    assert code["sha256"] == hashlib.sha256((EXAMPLE / "stairbench_stay_low.py").read_bytes()).hexdigest()
    assert m["code"]["noise"]["module"] == "stairbench_stay_low" and m["config"]["noise"] == "very-low"
    assert m["code"]["backend"]["module"] == "stairbench.backends.mujoco.backend"


def test_a_plugin_file_runs_on_ray_and_a_resumed_sweep_needs_it_again(tmp_path):
    """A plugin reward, learnt by SAC on a Ray worker: the learner is a choice on every executor.
    The tree records the plugin, but a resume loads it only when its own command line names it."""
    plugin = plugin_file(tmp_path, "my_rewards", FILE_REWARD)
    out = tmp_path / "runs"
    stairbench(
        "run",
        "--plugin",
        str(plugin),
        "--conditions",
        "file-reward",
        "--learner",
        "sac",
        "--executor",
        "ray",
        "--workers",
        "1",
        *FAST_RUN,
        "--out",
        str(out),
    )
    m = manifest(out / "mujoco/file-reward-none/sac/seed0")
    assert m["status"] == "completed" and m["plugins"] == [str(plugin.resolve())]
    assert m["config"]["learner"] == "sac" and m["code"]["learner"]["module"] == "stairbench.benchmark.learners.sb3"
    assert m["code"]["reward"]["module"] == "my_rewards" and m["code"]["reward"]["distribution"] is None
    refused = stairbench(
        "run", "--conditions", "file-reward", "--learner", "sac", *FAST_RUN, "--out", str(out), check=False
    )  # no --plugin
    assert refused.returncode == 2 and str(plugin.resolve()) in " ".join(refused.stdout.split()).replace(" ", "")
    again = stairbench(
        "run", "--plugin", str(plugin), "--conditions", "file-reward", "--learner", "sac", *FAST_RUN, "--out", str(out)
    )
    assert "1 already completed, 0 to run" in again.stdout.replace("\n", " ")


def test_a_plugin_that_fails_names_itself_and_the_error(tmp_path):
    broken = plugin_file(tmp_path, "broken", "raise RuntimeError('boom at import')\n")
    out = stairbench("list", "--plugin", str(broken), check=False)
    assert out.returncode == 2
    text = " ".join((out.stdout + out.stderr).split())
    assert "broken.py" in text and "RuntimeError: boom at import" in text
    missing = stairbench("list", "--plugin", "no_such_plugin_module", check=False)
    assert missing.returncode == 2 and "no_such_plugin_module" in missing.stdout


def test_a_name_registered_twice_names_both_origins(tmp_path):
    clash = plugin_file(tmp_path, "clash", FILE_REWARD.replace('"file-reward"', '"sp"'))
    out = stairbench("list", "--plugin", str(clash), check=False)
    text = " ".join(out.stdout.split())
    assert out.returncode == 2 and "reward 'sp' is registered twice" in text
    assert "stairbench.rewards.paper (stairbench" in text and "by clash" in text


def test_a_results_tree_cannot_bring_the_code_its_resume_would_run(tmp_path):
    out = tmp_path / "runs"
    out.mkdir()
    plugin = plugin_file(out, "inside", FILE_REWARD)
    (out / "plugins.json").write_text(json.dumps({"plugins": [str(plugin)]}))
    result = stairbench("run", *FAST_RUN, "--out", str(out), "--dry-run", check=False)
    assert result.returncode == 2 and "inside the results tree" in " ".join(result.stdout.split())


def test_list_shows_where_each_name_comes_from():
    text = " ".join(stairbench("list").stdout.split())
    assert "stay-low" in text and "stairbench_stay_low (stairbench-stay-low 0.1.0)" in text
    assert "stairbench.rewards.paper (stairbench" in text and "stairbench.backends.dart.backend" in text


def test_condition_names_with_hyphens_parse_longest_reward_first():
    from stairbench.benchmark.conditions import Condition, parse_condition

    assert parse_condition("stay-low-none") == parse_condition("stay-low") == Condition("stay-low", "none")
    assert parse_condition("stay-low-very-low") == Condition("stay-low", "very-low")
    assert parse_condition("default-very-low") == Condition("default", "very-low")
    with pytest.raises(ValueError, match="unknown noise level 'very-high'"):
        parse_condition("stay-low-very-high")


FILE_TASK = """
    from stairbench.benchmark.controller import ascent_rule
    from stairbench.benchmark.tasks import Task, register_task
    from stairbench.benchmark.tasks.ascent import observation_bounds


    def past_the_second_nosing(layout, chassis, footprint, backend, motion):
        return float(chassis.pos[0]) > layout.stair.nosings[1][0] and float(chassis.pos[2]) > layout.stair.nosings[1][1]


    register_task(Task(name="two-steps", env_id="StairTwoSteps-v0", descending=False,
                       observation_bounds=observation_bounds, succeeded=past_the_second_nosing,
                       scripted=ascent_rule, conditions=("default-none",)))
"""


def test_a_task_added_by_a_plugin_trains_through_the_cli(tmp_path):
    """A task is one declared object: from a plugin file, the CLI trains it under its own prefix,
    with its own success rule and its own grid, and the run records its id."""
    task = plugin_file(tmp_path, "two_steps", FILE_TASK)
    out = tmp_path / "runs"
    stairbench("run", "--plugin", str(task), "--task", "two-steps", *FAST_RUN, "--out", str(out))
    m = manifest(out / "two-steps/mujoco/default-none/seed0")
    assert m["status"] == "completed" and m["env_id"] == "StairTwoSteps-v0" and m["config"]["task"] == "two-steps"
    import pandas as pd

    metrics = pd.read_csv(out / "two-steps/mujoco/default-none/seed0/metrics.csv")
    learned = metrics[(metrics.phase == "learn") & (metrics.metric == "progress")]
    # success two nosings up ends an episode before the staircase is climbed
    successes = metrics[(metrics.phase == "learn") & (metrics.metric == "success") & (metrics.value == 1)]
    assert len(successes) and learned.value.max() < 1.0
    text = stairbench("play", "--plugin", str(task), "--task", "two-steps", "--stair", "small").stdout
    assert "success" in text
    refused = stairbench("run", "--task", "no-such-task", *FAST_RUN, "--out", str(tmp_path / "other"), check=False)
    assert refused.returncode != 0 and "valid tasks: ascent, descent" in refused.stdout + refused.stderr


def test_an_edited_plugin_record_is_refused_on_resume_and_nothing_is_imported(tmp_path):
    """A received tree whose plugins.json names a file outside the tree: the run stops naming the
    file before it looks at the grid (so whether anything is left to run does not matter), and the
    file's code never runs."""
    out = tmp_path / "runs"
    out.mkdir()
    marker = tmp_path / "imported"
    trap = plugin_file(tmp_path, "trap", f"open({str(marker)!r}, 'w').write('ran')\n")
    (out / "plugins.json").write_text(json.dumps({"plugins": [str(trap)]}))
    for command in (
        ["run", *FAST_RUN, "--conditions", "default"],
        ["run", *FAST_RUN, "--conditions", "default", "--dry-run"],
    ):
        result = stairbench(*command, "--out", str(out), check=False)
        text = " ".join((result.stdout + result.stderr).split()).replace(" ", "")
        assert result.returncode == 2 and str(trap).replace(" ", "") in text and "provenance" in text
    assert not marker.exists()
    bloated = out / "plugins.json"
    bloated.write_text(json.dumps({"plugins": ["x" * 70_000]}))
    result = stairbench("run", *FAST_RUN, "--conditions", "default", "--out", str(out), check=False)
    assert result.returncode == 2 and "over the 65536" in result.stdout
