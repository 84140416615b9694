"""`stairbench tune`: one budget for every learner, and nothing tuned on what is reported."""

import json

import pandas as pd
import pytest
import yaml
from helpers import stairbench

from stairbench.core.spec import TABLE_I, held_out_stairs


def test_tune_writes_its_study_and_a_configuration_run_can_read(tmp_path):
    out = tmp_path / "td3"
    text = " ".join(
        stairbench(
            "tune",
            "--learner",
            "td3",
            "--trials",
            "2",
            "--steps",
            "300",
            "--seeds",
            "1",
            "--staircases",
            "4",
            "--out",
            str(out),
        ).stdout.split()
    )
    assert "best trial" in text
    assert (out / "study.db").stat().st_size > 0
    trials = (out / "trials.csv").read_text().splitlines()
    assert len(trials) == 3 and "params_noise_type" in trials[0]  # TD3's action noise is searched
    config_text = (out / "td3-tuned.yaml").read_text()
    config = yaml.safe_load(config_text)
    assert config["learner"] == "td3" and config["policy"]["net_arch"] == [32, 32]  # the paper's actor
    assert config["test"] == {"first_timestep": 128, "every_timesteps": 1024}  # the protocol's time steps
    assert "# trial " in config_text
    dry = stairbench(
        "run",
        "--config",
        str(out / "td3-tuned.yaml"),
        "--learner",
        "td3",
        "--backend",
        "mujoco",
        "--conditions",
        "default",
        "--seeds",
        "1",
        "--out",
        str(tmp_path / "runs"),
        "--dry-run",
    )
    assert "would run mujoco/default-none/td3/seed0" in dry.stdout


def test_tuning_never_touches_table_one_or_the_held_out_staircases(tmp_path, monkeypatch):
    """Every staircase a study's trials train and score on is a generator staircase: none is a Table
    I staircase or one of the held-out grid's, and no Table I test round is run."""
    from stairbench.benchmark import tune as tuning
    from stairbench.benchmark.env import TraversalEnv
    from stairbench.benchmark.learners.protocol import Protocol

    seen, built = [], []
    reset, init = TraversalEnv.reset, Protocol.__init__

    def recording_reset(self, *, seed=None, options=None):
        obs, info = reset(self, seed=seed, options=options)
        seen.append(self.layout.stair)
        return obs, info

    def recording_init(self, spec, config, tests=True):
        built.append(tests)
        init(self, spec, config, tests)

    monkeypatch.setattr(TraversalEnv, "reset", recording_reset)
    monkeypatch.setattr(Protocol, "__init__", recording_init)
    tuning.tune("sac", trials=1, steps=200, out=tmp_path / "sac", seeds=1, staircases=3, progress=False)
    reported = list(TABLE_I.values()) + held_out_stairs(4)
    reported = {(round(s.rise, 12), round(s.angle, 12)) for s in reported}
    assert seen and built == [False]
    assert not {(round(s.rise, 12), round(s.angle, 12)) for s in seen} & reported


def test_a_resumed_study_runs_what_was_cut_short_again_with_its_values_then_draws_new_ones(tmp_path):
    """A study killed mid-trial, then run again: the finished trial is kept, the one left running is
    marked failed, not counted, and run again first with the values it had drawn (so that an
    interruption does not take the slowest configurations out of the study); the next new trial
    repeats no earlier values (TPE's first trials are random draws, which a sampler seeded again
    from the start would repeat)."""
    import optuna
    from optuna.trial import TrialState

    from stairbench.benchmark import tune as tuning

    out = tmp_path / "td3"
    kwargs = dict(steps=300, out=out, seeds=1, staircases=2, progress=False)
    tuning.tune("td3", trials=1, **kwargs)
    storage = f"sqlite:///{(out / 'study.db').resolve()}"
    cut = optuna.load_study(study_name="td3-tuning", storage=storage).ask()
    tuning.SPACES["td3"](cut)  # what a trial has drawn before its process is killed in training
    done = tuning.tune("td3", trials=3, **kwargs)
    trials = optuna.load_study(study_name="td3-tuning", storage=storage).trials
    assert [t.state for t in trials] == [TrialState.COMPLETE, TrialState.FAIL, *[TrialState.COMPLETE] * 2]
    assert done["interrupted"] == [1]
    assert trials[2].params == trials[1].params and trials[2].user_attrs["retry_of"] == 1
    assert trials[3].params not in (trials[0].params, trials[1].params)
    assert list(pd.read_csv(out / "trials.csv")["retry_of"].fillna(-1)) == [-1, -1, 1, -1]
    # each sitting is on record from its first trial, the retry it queued first: its code is known
    sittings = json.loads((out / "provenance.json").read_text())["sessions"]
    assert [s["first_trial"] for s in sittings] == [0, 2] and [s["counted_before"] for s in sittings] == [0, 1]
    assert all(len(s["git_commit"]) == 40 and s["versions"]["optuna"] for s in sittings)


def test_a_trial_whose_learner_diverges_is_pruned_and_the_study_goes_on(tmp_path, monkeypatch):
    """As rl-zoo3 prunes hyperparameters that give NaNs: a policy's non-finite action ends its
    trial as pruned, saying where, instead of stopping the study."""
    import optuna
    from optuna.trial import TrialState

    from stairbench.benchmark import tune as tuning
    from stairbench.benchmark.env import NonFiniteAction

    train = tuning.train_trial
    calls = []

    def diverging_first(*args):
        calls.append(args)
        if len(calls) == 1:
            raise NonFiniteAction("action must be finite, got [nan, nan]")
        return train(*args)

    monkeypatch.setattr(tuning, "train_trial", diverging_first)
    out = tmp_path / "td3"
    tuning.tune("td3", trials=2, steps=300, out=out, seeds=1, staircases=2, progress=False)
    trials = optuna.load_study(study_name="td3-tuning", storage=f"sqlite:///{(out / 'study.db').resolve()}").trials
    assert [t.state for t in trials] == [TrialState.PRUNED, TrialState.COMPLETE]
    assert trials[0].user_attrs["diverged"] == "training seed 90000: action must be finite, got [nan, nan]"
    assert pd.read_csv(out / "trials.csv").diverged.fillna("").str.startswith("training seed").tolist() == [True, False]


def test_a_trial_cut_short_again_and_again_is_retried_at_most_max_retries_times():
    import optuna
    from optuna.trial import TrialState

    from stairbench.benchmark import tune as tuning

    study = optuna.create_study(direction="maximize")
    first = study.ask()
    tuning.SPACES["td3"](first)
    study.tell(first, state=TrialState.FAIL)
    for _ in range(tuning.MAX_RETRIES):
        tuning.retry_cut_short(study)
        tuning.retry_cut_short(study)  # a second pass queues nothing more
        retry = study.ask()
        tuning.SPACES["td3"](retry)  # an enqueued trial's values are fixed as it draws them
        assert retry.params == first.params
        study.tell(retry, state=TrialState.FAIL)
    tuning.retry_cut_short(study)
    assert len(study.trials) == 1 + tuning.MAX_RETRIES
    assert [t.user_attrs.get("retry_of") for t in study.trials] == [None, *range(tuning.MAX_RETRIES)]


def test_tune_refuses_a_learner_it_has_no_space_for(tmp_path):
    from stairbench.benchmark.tune import tune

    with pytest.raises(ValueError, match="search spaces for ppo, sac, td3, not 'cem'"):
        tune("cem", 1, 100, tmp_path)


def test_a_tuned_ppo_is_tested_at_the_protocols_time_steps_whatever_its_rollout(tmp_path):
    """ppo2 states its rounds in updates (1, then every 8); with a tuned 1,024-step rollout those
    would be two rounds.  The tuned configuration is tested at 128 and every 1,024 steps instead."""
    from types import SimpleNamespace

    from stairbench.benchmark.runner import load_config
    from stairbench.benchmark.tune import tuned_yaml

    base = load_config(learner="ppo").mapping()
    best = SimpleNamespace(number=3, value=0.9, user_attrs={"sampled": {"ppo": {"n_steps": 1024, "batch_size": 128}}})
    path = tmp_path / "ppo-tuned.yaml"
    path.write_text(tuned_yaml("ppo", base, best, 20, 10_000, 2, "mujoco", 20))
    tuned = load_config(path)
    assert tuned.test.as_dict() == {"first_timestep": 128, "every_timesteps": 1024}
    assert tuned.sections["ppo"]["n_steps"] == 1024 and "# trial 3" in path.read_text()


def test_the_reference_scores_the_default_configuration_as_a_trial_and_leaves_the_study(tmp_path, monkeypatch):
    """`tune --reference` trains the learner's default configuration, unchanged, on the trials' seeds,
    scores it on the trials' staircases, and neither creates nor reads a study."""
    import json

    from stairbench.benchmark import tune as tuning
    from stairbench.benchmark.runner import load_config

    trained = []
    train_trial = tuning.train_trial

    def recording_train_trial(learner, config, backend, seed, steps):
        trained.append((config, seed, steps))
        return train_trial(learner, config, backend, seed, steps)

    monkeypatch.setattr(tuning, "train_trial", recording_train_trial)
    out = tmp_path / "ppo"
    record = tuning.reference("ppo", steps=256, out=out, seeds=2, staircases=2)
    assert [(seed, steps) for _, seed, steps in trained] == [(90_000, 256), (90_001, 256)]
    assert all(config == load_config(learner="ppo").mapping() for config, _, _ in trained)
    stored = json.loads((out / "reference.json").read_text())
    assert stored["config_name"] == "ppo2" and stored["scores"] == record["scores"] and len(stored["scores"]) == 2
    assert stored["score"] == pytest.approx(sum(stored["scores"]) / 2) and 0 <= stored["score"] <= 1
    assert stored["config"] == load_config(learner="ppo").mapping() and len(stored["git_commit"]) == 40
    assert not (out / "study.db").exists()
    with pytest.raises(ValueError, match="not 'cem'"):
        tuning.reference("cem", steps=256, out=out)
