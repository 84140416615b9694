"""Every learner under one protocol: the same test rounds, stored policies read back, plugins."""

import hashlib
import json
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest
from helpers import FAST_RUN, stairbench

from stairbench.benchmark.conditions import Condition, RunSpec
from stairbench.benchmark.learners import LEARNERS, get_learner
from stairbench.benchmark.learners.protocol import Protocol, make_env
from stairbench.benchmark.policies import policy_from_tensors, policy_to_bytes
from stairbench.benchmark.runner import config_hash, load_config
from stairbench.benchmark.store import load_run, scan_tree
from stairbench.benchmark.training import configure_torch, train

ROOT = Path(__file__).parents[1]
CEM = ROOT / "examples" / "stairbench-cem"
DEFAULT = Condition("default", "none")


def spec(learner: str, steps: int, seed: int = 0) -> RunSpec:
    return RunSpec("mujoco", DEFAULT, seed, steps, learner)


def test_the_built_in_and_example_learners_are_registered():
    assert {"ppo", "sac", "td3", "cem"} <= set(LEARNERS)
    assert get_learner("ppo").default_config == "ppo2" and set(get_learner("ppo").configs) == {"ppo2", "sb3"}
    assert LEARNERS["cem"].module == "stairbench_cem"


def test_a_second_learner_under_a_taken_name_is_refused_naming_both_modules():
    from stairbench.benchmark.learners import register_learner

    ppo = get_learner("ppo")

    def train_again(spec, config):
        return {}

    with pytest.raises(
        ValueError,
        match=r"learner 'ppo' is registered twice: by stairbench\.benchmark\.learners\.sb3 .* and by test_learners",
    ):
        register_learner("ppo", configs=ppo.configs, build_policy=ppo.build_policy)(train_again)
    assert LEARNERS["ppo"] is ppo


def test_loading_the_learners_imports_no_deep_learning_library():
    """Every command loads the installed learners, ``analyze`` and ``list`` too: none of them may
    import torch or stable-baselines3 before it trains or reads a policy."""
    probe = (
        "import sys, stairbench.cli, stairbench.analysis.ascent, stairbench.analysis.descent; "
        "from stairbench.benchmark.learners import LEARNERS; assert 'cem' in LEARNERS; "
        "print(sorted(m for m in ('torch', 'stable_baselines3') if m in sys.modules))"
    )
    out = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"


@pytest.mark.parametrize("learner", ["ppo", "sac", "td3", "cem"])
def test_the_test_rounds_fall_on_the_same_time_steps_for_every_learner(learner):
    """The ppo2 schedule's time steps, 128 and then every 1,024, and a round after the last step
    (PPO's last update ends its last 128-step rollout, at 1,280).  SAC and TD3 take a gradient step
    every 8 environment steps, not every one: the schedule cannot depend on how often they learn."""
    config = load_config(learner=learner).mapping()
    if learner in ("sac", "td3"):
        config[learner].update(train_freq=8, gradient_steps=1)
    out = train(spec(learner, 1_200), config)
    rows = [r for r in out["rows"] if r[4] == "test" and r[9] == "return"]
    rounds = sorted({(r[6], r[8]) for r in rows})
    assert [t for _, t in rounds] == [128, 1152, 1280 if learner == "ppo" else 1200]
    assert out["tests"] == 3 and {r[5] for r in rows} == {"small", "medium", "big"}
    learn_steps = [r[10] for r in out["rows"] if r[4] == "learn" and r[9] == "length"]
    assert 0 < sum(learn_steps) <= (1280 if learner == "ppo" else 1200)


@pytest.mark.parametrize("learner", ["sac", "td3"])
def test_a_reloaded_off_policy_policy_gives_identical_actions(learner):
    """Trained 300 steps (200 gradient steps after SB3's 100 random ones), stored as tensors and
    rebuilt from the run's config alone: the same deterministic action for every observation."""
    configure_torch()
    run = spec(learner, 300)
    run_config = load_config(learner=learner)
    config = run_config.mapping()
    env = make_env(run, config)
    protocol = Protocol(run, config)
    trained = get_learner(learner).train(env, protocol, config, run.seed)
    protocol.close()
    rebuilt = policy_from_tensors(policy_to_bytes(trained), run_config.payload(run))
    observations = np.stack([env.observation_space.sample() for _ in range(64)])
    env.close()
    expected = trained.predict(observations, deterministic=True)[0]
    assert np.abs(expected).max() > 0  # a real action, not an empty network
    assert np.array_equal(rebuilt.predict(observations, deterministic=True)[0], expected)
    fresh = policy_from_tensors(
        policy_to_bytes(get_learner(learner).build_policy(config, env.observation_space, env.action_space)),
        run_config.payload(run),
    )
    assert not np.array_equal(fresh.predict(observations, deterministic=True)[0], expected)


def test_sac_with_the_same_seed_gives_the_same_run():
    config = load_config(learner="sac").mapping()
    first, second = (train(spec("sac", 300, seed=3), config) for _ in range(2))
    assert first["rows"] == second["rows"] and first["policy"] == second["policy"]
    other = train(spec("sac", 300, seed=4), config)
    assert other["policy"] != first["policy"]


def test_a_learner_is_in_the_runs_path_config_and_hash():
    ppo, sac = spec("ppo", 10_000), spec("sac", 10_000)
    assert ppo.relpath == "mujoco/default-none/seed0" and sac.relpath == "mujoco/default-none/sac/seed0"
    assert "learner" not in load_config().payload(ppo)
    cfg = load_config(learner="sac").payload(sac)
    assert cfg["learner"] == "sac" and "sac" in cfg and "ppo" not in cfg
    assert config_hash(cfg) != config_hash(load_config(learner="td3").payload(spec("td3", 10_000)))
    with pytest.raises(ValueError, match=r"learner 'sac'.*'ppo'"):
        load_config().payload(sac)


# the stored trees, with the configuration of the runs whose manifests predate ``config_name``
STORED = {"results/baselines": "ppo2", "results/variants/ppo-sb3": "sb3"}
# a tuned tree's runs name their configuration "<learner>-tuned", the study's YAML beside its trials
TUNED = ROOT / "results/tuning"


def stored_config(config_name: str, learner: str):
    tuned = TUNED / learner / f"{config_name}.yaml"
    return load_config(tuned if config_name == f"{learner}-tuned" else config_name, learner)


def test_a_run_filling_in_its_configuration_leaves_the_registered_one_as_it_was():
    config = load_config(learner="sac").mapping()
    config["evaluation"]["grid"] = 7
    config["sac"]["batch_size"] = 1
    again = load_config(learner="sac")
    assert again.with_evaluation(grid=6).evaluation.grid == 6 and again.evaluation.grid == 4
    assert again.sections["sac"]["batch_size"] == 256 and again.mapping()["sac"]["batch_size"] == 256


def stored_runs() -> list[tuple[Path, dict, str]]:
    runs = []
    trees = {**STORED, **{str(t.relative_to(ROOT)): None for t in sorted(ROOT.glob("results/variants/*-tuned"))}}
    for tree, config_name in trees.items():
        scanned = scan_tree(ROOT / tree)
        runs += [
            (scanned.runs[r], scanned.manifests[r], scanned.manifests[r].get("config_name", config_name))
            for r in sorted(scanned.runs)
        ]
    return runs


def test_every_stored_run_keeps_the_config_hash_it_was_made_with():
    """Each stored run's hash is what today's code computes from its spec and its named
    configuration: PPO's runs did not move when learners became a choice, nor did the others,
    and a tuned tree's runs recompute from their study's YAML."""
    runs = stored_runs()
    assert len(runs) >= 435
    for run_dir, manifest, config_name in runs:
        run, _ = load_run(run_dir)
        config = stored_config(config_name, run.learner)
        assert config_hash(config.payload(run)) == manifest["config_hash"], run_dir


def test_the_example_plugin_learner_trains_through_the_cli(tmp_path):
    """`stairbench run --learner cem`: found through its entry point, evaluated like any learner,
    with its distribution and source hash in the manifest."""
    out = tmp_path / "runs"
    stairbench("run", "--learner", "cem", "--conditions", "default", "--workers", "1", *FAST_RUN, "--out", str(out))
    m = json.loads((out / "mujoco/default-none/cem/seed0/manifest.json").read_text())
    assert m["status"] == "completed" and m["config"]["learner"] == "cem" and m["config_name"] == "cem"
    code = m["code"]["learner"]
    assert (code["module"], code["distribution"]) == ("stairbench_cem", "stairbench-cem")
    assert code["sha256"] == hashlib.sha256((CEM / "stairbench_cem.py").read_bytes()).hexdigest()
    assert m["tests"] == 1 and m["evaluation"]["test_backends"] == ["mujoco"]


BAD_CONFIG = """
    from stairbench.benchmark.learners import register_learner

    @register_learner("half-done", configs={"half-done": {"env": {}, "half-done": {}}}, build_policy=None)
    def train(env, protocol, config, seed):
        return None
"""

RAISES = """
    from stairbench.benchmark.learners import register_learner
    from stairbench.benchmark.learners.sb3 import build_ppo, packaged

    ppo2 = {section: values for section, values in packaged("ppo2").items() if section != "ppo"}

    @register_learner("raises", configs={"raises": {**ppo2, "raises": {}}}, build_policy=build_ppo)
    def train(env, protocol, config, seed):
        raise RuntimeError("this learner cannot learn")
"""


def test_a_broken_learner_plugin_is_named_in_its_error(tmp_path):
    bad = tmp_path / "half_done.py"
    bad.write_text(textwrap.dedent(BAD_CONFIG))
    out = stairbench(
        "run", "--plugin", str(bad), "--learner", "half-done", *FAST_RUN, "--out", str(tmp_path / "a"), check=False
    )
    text = " ".join((out.stdout + out.stderr).split())
    assert out.returncode == 2 and "half_done.py" in text and "learner 'half-done'" in text
    assert "missing section(s) test, evaluation" in text
    raises = tmp_path / "raises.py"
    raises.write_text(textwrap.dedent(RAISES))
    runs = tmp_path / "b"
    out = stairbench(
        "run",
        "--plugin",
        str(raises),
        "--learner",
        "raises",
        "--workers",
        "1",
        *FAST_RUN,
        "--out",
        str(runs),
        check=False,
    )
    assert out.returncode == 1 and "failed" in out.stdout
    m = json.loads((runs / "mujoco/default-none/raises/seed0/manifest.json").read_text())
    assert m["status"] == "failed" and "this learner cannot learn" in m["traceback"]
    assert m["code"]["learner"]["module"] == "raises"


def test_an_unknown_learner_or_a_configuration_of_another_is_refused_with_the_valid_ones():
    out = stairbench("run", "--learner", "dqn", *FAST_RUN, "--dry-run", check=False)
    assert out.returncode == 2 and "valid learners" in out.stdout and "sac" in out.stdout
    out = stairbench("run", "--learner", "sac", "--config", "sb3", *FAST_RUN, "--dry-run", check=False)
    assert out.returncode == 2 and "learner 'ppo'" in " ".join(out.stdout.split())


def test_calibrate_runs_the_learners_own_untrained_behaviour():
    """PPO's untrained policy is a clipped std-1 Gaussian, a third of whose actions sit on the
    bounds; SAC's random first steps are uniform, and never do."""
    from stairbench.benchmark.calibrate import plan
    from stairbench.core.spec import DEFAULT_ROBOT

    def actions(learner):
        episodes = plan(2, 1000, DEFAULT_ROBOT, 2, tuning=False, explore=get_learner(learner).explore)
        untrained = [e for e in episodes if e.probe == "untrained"]
        assert len(untrained) == 2
        rng = np.random.default_rng(0)
        return np.stack([untrained[0].policy(None, None, rng) for _ in range(2000)])

    ppo, sac = actions("ppo"), actions("sac")
    assert np.abs(ppo).max() <= 1 and np.abs(sac).max() <= 1
    assert 0.25 < (np.abs(ppo) == 1).mean() < 0.4 and (np.abs(sac) == 1).mean() == 0
    assert abs(sac.std() - 1 / np.sqrt(3)) < 0.02


@pytest.mark.parametrize(
    "edit, complaint",
    [
        (lambda c: c.pop("evaluation"), "missing section(s) evaluation"),
        (lambda c: c.update(evaluaton={"grid": 4}), "unknown section(s) evaluaton"),
        (lambda c: c["env"].update(max_step=100), "env section has unknown key(s) max_step"),
        (lambda c: c["env"].update(control_period=-0.3), "env.control_period must be a number > 0"),
        (lambda c: c["evaluation"].update(grid=3), "evaluation section must be"),
    ],
)
def test_a_configuration_is_refused_at_registration_naming_the_section_and_the_learner(edit, complaint):
    """Before any run: a plugin learner's configuration without ``evaluation`` used to register and
    then crash ``stairbench run`` with a KeyError."""
    from stairbench.benchmark.learners import register_learner
    from stairbench.benchmark.learners.sb3 import packaged

    config = {section: dict(values) for section, values in packaged("sac").items()}
    config["checked"] = config.pop("sac")
    edit(config)
    with pytest.raises(ValueError, match="learner 'checked'") as refused:
        register_learner("checked", configs={"checked": config}, build_policy=None)(lambda *a: None)
    assert complaint in str(refused.value)


class StillPolicy:
    """A policy that holds both flippers at the middle of their range."""

    def predict(self, obs, deterministic=True):
        return np.zeros(2, dtype=np.float32), None


def rehearse(protocol: Protocol, offer_every: int, steps: int) -> None:
    """A learner's calls, without its learning: a step report each step, its policy offered every
    ``offer_every`` steps (from the start), and the last round."""
    policy = StillPolicy()
    for t in range(steps):
        if t % offer_every == 0:
            protocol.between_updates(policy, t // offer_every)
        protocol.after_step({}, t // offer_every)
    protocol.finish(policy, steps // offer_every)


def test_a_learner_that_offers_its_policy_rarely_is_tested_at_every_scheduled_step():
    """Offered every 2,048 steps (where the honour system tested 4 rounds, at 2,048 ... 8,192),
    the protocol still tests at 128, 1,152, ..., 9,344 and after the last step: eleven rounds."""
    run = spec("sac", 10_000)
    protocol = Protocol(run, load_config(learner="sac").mapping())
    try:
        rehearse(protocol, 2048, 10_000)
    finally:
        protocol.close()
    assert [t for _, t in protocol.tested_at] == [128 + 1024 * k for k in range(10)] + [10_000]


def test_a_learner_that_steps_past_its_budget_is_stopped_naming_it():
    from stairbench.benchmark.learners.protocol import ProtocolError

    protocol = Protocol(spec("sac", 300), load_config(learner="sac").mapping())
    try:
        with pytest.raises(ProtocolError, match="learner 'sac' reported step 301 of a budget of 300"):
            rehearse(protocol, 100, 301)
    finally:
        protocol.close()
    # PPO's last rollout is whole: 10,000 steps at 128 per rollout end at 10,112, and no later
    ppo = Protocol(spec("ppo", 10_000), load_config().mapping())
    assert ppo.limit == 10_112
    ppo.close()
