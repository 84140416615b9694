"""``stairbench tune --learner L``: the same tuning budget for every learner, PPO included (Optuna).

Every learner gets the same study: ``trials`` trials of ``steps`` environment steps on each of the
tuning training seeds, one TPE sampler and one median pruner, both seeded.  A trial trains the
learner's default configuration with the sampled hyperparameters on the ``default`` reward without
noise, with no test round (the protocol's Table I is never run), and is scored by its final
deterministic policy's mean R(tau) on generator staircases of the tuning range (staircase seeds
0-99, on which the robot model was swept; ``calibrate.TUNING_SEEDS``): never Table I, the held-out
grid or the evaluation seeds.  The training seeds, from ``TRAIN_SEED``, are disjoint from every
baseline's.

The search spaces follow rl-zoo3's ``hyperparams_opt.py`` (DLR-RM/rl-baselines3-zoo, the
``sample_ppo_params``, ``sample_sac_params`` and ``sample_td3_params`` samplers; read at commit
0a9df503), with two changes, each for this protocol: the actor stays the paper's policy, 2 x 32 tanh,
for every learner, so the activation is not searched and a size is searched for the critics and
PPO's value network only; and the values of ``learning_starts`` that exceed the 10,000-step budget
are left out (and SAC's ``log_std_init``, which only gSDE reads).  TD3's action noise (normal or
Ornstein-Uhlenbeck, or none) is among them.

A trial whose learner diverges (its policy gives a non-finite action) is pruned, as rl-zoo3's
objective prunes hyperparameters that generate NaNs; ``diverged`` in ``trials.csv`` says where.

Written under ``out``: ``trials.csv`` (every trial: its number, state, score, intermediate scores,
hyperparameters and seconds), ``study.db`` (Optuna's SQLite storage), ``<learner>-tuned.yaml``,
the winning configuration, each tuned value commented with the trial that chose it, loadable by
``stairbench run --config``, and ``provenance.json``, a record of each sitting as it starts (its
first trial, the commit, the packages, the machine, the command).  ``stairbench tune --learner L
--reference`` trains and scores the learner's default configuration as a trial is, on the same
seeds and staircases, outside the study, and writes ``reference.json`` with its configuration and
provenance: the unselected score the winner's is set beside.

A study is resumable: run the same command again after an interruption.  The trials that completed
or were pruned are kept and counted; one that a killed process left running is marked failed and
queued again with its own values (``retry_of`` in ``trials.csv``), first, up to ``MAX_RETRIES``
times, so that the slowest configurations are not the ones an interruption takes out of the study;
the sampler's seed is offset by the trials the study holds (a new study's is ``sampler_seed``), so
that a resumed study does not draw its first trials' values again.  One process tunes a study at a
time.
"""

from __future__ import annotations

import copy
import json
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd
import yaml

from stairbench.benchmark.conditions import Condition, RunSpec
from stairbench.benchmark.env import NonFiniteAction
from stairbench.benchmark.learners import check_config, get_learner
from stairbench.benchmark.learners.protocol import TIMESTEP_SCHEDULE, Protocol, make_env, run_test_episode
from stairbench.benchmark.runner import load_config
from stairbench.benchmark.store import atomic_write, read_bounded
from stairbench.core.provenance import git_state, platform_record, versions

PROVENANCE = "provenance.json"  # one record per sitting of a study: the code, packages and machine
PROVENANCE_BYTES = 4 << 20
TRAIN_SEED = 90_000  # tuning's training seeds: 90000, 90001, ...; no baseline goes near them
MAX_RETRIES = 2  # a trial cut short runs again with its values at most this often
SCORE_STAIRCASES = 20  # generator staircases of the tuning range a trial is scored on (seeds 0-19)
CONDITION = Condition("default", "none")
# the value networks' and critics' sizes rl-zoo3 searches
VALUE_SIZES = {"tiny": [64], "small": [64, 64], "medium": [256, 256]}
CRITIC_SIZES = {"small": [64, 64], "medium": [256, 256], "big": [400, 300]}


def sample_ppo(trial) -> dict:
    """rl-zoo3's PPO space; ``policy.value_net_arch`` for its net_arch (the actor stays the paper's)."""
    n_steps = trial.suggest_categorical("n_steps", [32, 64, 128, 256, 512, 1024, 2048])
    batch_size = trial.suggest_categorical("batch_size", [32, 64, 128, 256, 512])
    return {
        "ppo": {
            "n_steps": n_steps,
            "batch_size": min(batch_size, n_steps),  # a minibatch is at most the rollout
            "gamma": 1 - trial.suggest_float("one_minus_gamma", 0.0001, 0.03, log=True),
            "gae_lambda": 1 - trial.suggest_float("one_minus_gae_lambda", 0.0001, 0.1, log=True),
            "learning_rate": trial.suggest_float("learning_rate", 1e-5, 0.002, log=True),
            "ent_coef": trial.suggest_float("ent_coef", 1e-8, 0.1, log=True),
            "clip_range": trial.suggest_categorical("clip_range", [0.1, 0.2, 0.3, 0.4]),
            "n_epochs": trial.suggest_categorical("n_epochs", [1, 5, 10, 20]),
            "max_grad_norm": trial.suggest_float("max_grad_norm", 0.3, 2.0),
        },
        "policy": {"value_net_arch": VALUE_SIZES[trial.suggest_categorical("value_net", list(VALUE_SIZES))]},
    }


def off_policy_common(trial, learning_starts: bool) -> dict:
    train_freq = trial.suggest_categorical("train_freq", [1, 4, 8, 16, 32, 64, 128, 256, 512])
    out = {
        "gamma": trial.suggest_categorical("gamma", [0.9, 0.95, 0.98, 0.99, 0.995, 0.999, 0.9999]),
        "learning_rate": trial.suggest_float("learning_rate", 1e-5, 1.0, log=True),
        "batch_size": trial.suggest_categorical("batch_size", [16, 32, 64, 128, 256, 512, 1024, 2048]),
        "buffer_size": trial.suggest_categorical("buffer_size", [10_000, 100_000, 1_000_000]),
        "tau": trial.suggest_categorical("tau", [0.001, 0.005, 0.01, 0.02, 0.05, 0.08]),
        "train_freq": train_freq,
        "gradient_steps": train_freq,  # rl-zoo3: as many gradient steps as environment steps between them
    }
    if learning_starts:
        out["learning_starts"] = trial.suggest_categorical("learning_starts", [0, 1000])  # rl-zoo3's below 10,000
    return out


def sample_sac(trial) -> dict:
    """rl-zoo3's SAC space (its ent_coef "auto" is the configuration's own; its log_std_init, which
    only gSDE reads, is left out)."""
    section = off_policy_common(trial, learning_starts=True)
    policy = {"critic_net_arch": CRITIC_SIZES[trial.suggest_categorical("critic_net", list(CRITIC_SIZES))]}
    return {"sac": section, "policy": policy}


def sample_td3(trial) -> dict:
    """rl-zoo3's TD3 space, its action noise included."""
    section = off_policy_common(trial, learning_starts=False)
    noise = trial.suggest_categorical("noise_type", ["ornstein-uhlenbeck", "normal", "none"])
    std = trial.suggest_float("noise_std", 0.0, 1.0)
    section["action_noise"] = None if noise == "none" else {"type": noise, "std": std}
    policy = {"critic_net_arch": CRITIC_SIZES[trial.suggest_categorical("critic_net", list(CRITIC_SIZES))]}
    return {"td3": section, "policy": policy}


SPACES = {"ppo": sample_ppo, "sac": sample_sac, "td3": sample_td3}


def trial_config(base: dict, learner: str, sampled: dict) -> dict:
    """The learner's configuration with the sampled values in their sections."""
    config = copy.deepcopy(base)
    for section, values in sampled.items():
        config.setdefault(section, {}).update(values)
    if learner == "td3" and config["td3"].get("action_noise") is None:
        config["td3"].pop("action_noise", None)
    check_config(learner, "tuned", {k: v for k, v in config.items() if k not in ("name", "learner", "plugins")})
    return config


def score(policy, spec: RunSpec, config: dict, staircases: int = SCORE_STAIRCASES) -> float:
    """The deterministic ``policy``'s mean R(tau) on generator staircases 0 .. staircases - 1 of the
    tuning range, in the trial's engine: ``reset(seed=s)`` samples staircase s as the calibration's
    tuning probe does."""
    from stairbench.benchmark.calibrate import TUNING_SEEDS

    env = make_env(spec, config)
    try:
        seeds = list(TUNING_SEEDS)[:staircases]
        return float(np.mean([run_test_episode(policy, env, seed)["progress"] for seed in seeds]))
    finally:
        env.close()


def train_trial(learner: str, config: dict, backend: str, seed: int, steps: int):
    """One training run without test rounds; its final policy."""
    from stairbench.benchmark.training import configure_torch

    configure_torch()
    spec = RunSpec(backend, CONDITION, seed, steps, learner)
    env = make_env(spec, config)
    protocol = Protocol(spec, config, tests=False)
    try:
        return get_learner(learner).train(env, protocol, config, seed), spec
    finally:
        env.close()
        protocol.close()


def trial_score(learner: str, config: dict, backend: str, seed: int, steps: int, staircases: int) -> float:
    """One training run of ``config`` on training seed ``seed``, scored as a trial is."""
    policy, spec = train_trial(learner, config, backend, seed, steps)
    return score(policy, spec, config, staircases)


def provenance() -> dict:
    """What made a study's sitting or a reference: the commit, the packages, the machine, the command."""
    from importlib.metadata import version

    packages = {**versions(), "optuna": version("optuna")}  # the sampler's draws depend on its version
    return {**git_state(), "versions": packages, "platform": platform_record(), "command": sys.argv}


def session_record(study, counted_before: int) -> dict:
    """A sitting of a study, written as it starts (a sitting may be killed): its first trial's number,
    so that each trial's code is that of the last sitting that started at or before it."""
    from optuna.trial import TrialState

    waiting = [t.number for t in study.trials if t.state == TrialState.WAITING]  # the retries, queued
    return {
        "started": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
        "first_trial": min(waiting, default=len(study.trials)),
        "counted_before": counted_before,
        **provenance(),
    }


def record_session(out: Path, record: dict) -> None:
    """Add a sitting's record to the study's ``provenance.json``, one per sitting."""
    path = out / PROVENANCE
    sessions = json.loads(read_bounded(path, PROVENANCE_BYTES))["sessions"] if path.exists() else []
    atomic_write(path, (json.dumps({"sessions": [*sessions, record]}, indent=2) + "\n").encode())


def check_learner(learner: str) -> None:
    if learner not in SPACES:
        raise ValueError(f"stairbench tune has search spaces for {', '.join(SPACES)}, not {learner!r}")


def check_budget(trials: int, steps: int, seeds: int, staircases: int) -> None:
    if not (isinstance(trials, int) and trials >= 1 and isinstance(steps, int) and steps >= 1 and seeds >= 1):
        raise ValueError(f"tune needs trials >= 1, steps >= 1 and seeds >= 1, got {trials}, {steps}, {seeds}")
    if not 1 <= staircases <= 100:
        raise ValueError(f"a trial is scored on 1 to 100 tuning staircases (seeds 0-99), got {staircases}")


def tune(
    learner: str,
    trials: int,
    steps: int,
    out: Path,
    backend: str = "mujoco",
    seeds: int = 2,
    sampler_seed: int = 0,
    staircases: int = SCORE_STAIRCASES,
    progress: bool = True,
) -> dict:
    """Run the study (see the module docstring); return where it wrote its files and the best trial."""
    import optuna

    check_learner(learner)
    check_budget(trials, steps, seeds, staircases)
    base = load_config(learner=learner).mapping()
    out.mkdir(parents=True, exist_ok=True)
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    storage = f"sqlite:///{(out / 'study.db').resolve()}"
    study = optuna.create_study(
        study_name=f"{learner}-tuning",
        storage=storage,
        direction="maximize",
        load_if_exists=True,
        sampler=optuna.samplers.TPESampler(seed=resumed_seed(storage, learner, sampler_seed)),
        pruner=optuna.pruners.MedianPruner(n_startup_trials=5),
    )
    interrupted = fail_interrupted(study)
    retry_cut_short(study)

    def objective(trial) -> float:
        sampled = SPACES[learner](trial)
        config = trial_config(base, learner, sampled)
        trial.set_user_attr("sampled", sampled)
        scores = []
        for k in range(seeds):
            try:
                scores.append(trial_score(learner, config, backend, TRAIN_SEED + k, steps, staircases))
            except NonFiniteAction as diverged:  # as rl-zoo3 prunes hyperparameters that give NaNs
                trial.set_user_attr("diverged", f"training seed {TRAIN_SEED + k}: {diverged}")
                raise optuna.TrialPruned() from diverged
            trial.report(float(np.mean(scores)), k)
            if trial.should_prune():
                raise optuna.TrialPruned()
        return float(np.mean(scores))

    started = time.perf_counter()
    done = len(counted(study))
    record_session(out, session_record(study, done))
    study.optimize(objective, n_trials=max(0, trials - done), show_progress_bar=progress)
    frame = study.trials_dataframe(attrs=("number", "state", "value", "params", "intermediate_values", "duration"))
    frame["retry_of"] = pd.array([t.user_attrs.get("retry_of") for t in study.trials], dtype="Int64")
    frame["diverged"] = [t.user_attrs.get("diverged", "") for t in study.trials]
    frame.to_csv(out / "trials.csv", index=False)
    best = study.best_trial
    path = out / f"{learner}-tuned.yaml"
    path.write_text(tuned_yaml(learner, base, best, trials, steps, seeds, backend, staircases))
    return {
        "trials": out / "trials.csv",
        "storage": out / "study.db",
        "config": path,
        "best": best.number,
        "score": best.value,
        "seconds": time.perf_counter() - started,
        "interrupted": interrupted,
    }


def reference(
    learner: str,
    steps: int,
    out: Path,
    backend: str = "mujoco",
    seeds: int = 2,
    staircases: int = SCORE_STAIRCASES,
) -> dict:
    """The learner's default configuration, trained and scored exactly as a trial is, outside the
    study: the score the study's winner is set beside.  A winner is the best of many trials, each
    judged on few seeds, so its own score is biased upward; the reference is not selected.
    Writes ``reference.json`` under ``out``; the study is neither read nor changed."""
    check_learner(learner)
    check_budget(1, steps, seeds, staircases)
    config = load_config(learner=learner)
    started = time.perf_counter()
    scores = [trial_score(learner, config.mapping(), backend, TRAIN_SEED + k, steps, staircases) for k in range(seeds)]
    record = {
        "learner": learner,
        "config_name": config.name,
        "backend": backend,
        "steps": steps,
        "training_seeds": [TRAIN_SEED + k for k in range(seeds)],
        "staircases": f"tuning staircases 0-{staircases - 1}",
        "scores": scores,
        "score": float(np.mean(scores)),
        "seconds": time.perf_counter() - started,
        "config": config.mapping(),
        **provenance(),
    }
    out.mkdir(parents=True, exist_ok=True)
    atomic_write(out / "reference.json", (json.dumps(record, indent=2) + "\n").encode())
    return record | {"path": out / "reference.json"}


def counted(study) -> list:
    """The trials the budget counts: those that completed or were pruned (not one cut short)."""
    from optuna.trial import TrialState

    return [t for t in study.trials if t.state in (TrialState.COMPLETE, TrialState.PRUNED)]


def resumed_seed(storage: str, learner: str, sampler_seed: int) -> int:
    """The sampler's seed for this process: ``sampler_seed`` in a new study; in one resumed after an
    interruption, offset by the trials it already holds.  TPE draws its first trials from a random
    sampler, which a resumed study would otherwise seed again from the start, repeating the
    hyperparameters its first trials already tried."""
    import optuna

    try:
        held = len(optuna.load_study(study_name=f"{learner}-tuning", storage=storage).trials)
    except KeyError:  # no such study yet
        held = 0
    return sampler_seed + held


def fail_interrupted(study) -> list[int]:
    """Mark the trials a killed process left running as failed (one process tunes a study at a
    time), so that ``trials.csv`` says so and the budget counts trials that ran to their end;
    returns their numbers."""
    from optuna.trial import TrialState

    stale = [t.number for t in study.trials if t.state == TrialState.RUNNING]
    for number in stale:
        study.tell(number, state=TrialState.FAIL)
    return stale


def retry_cut_short(study) -> None:
    """Queue each failed trial to run again with its own values, unless it is queued already or is
    the last of ``MAX_RETRIES`` retries.  A failure is a trial cut short, or an error in it, which
    stops the study; a retry of a diverging trial is pruned."""
    from optuna.trial import TrialState

    retry_of = {t.number: t.user_attrs.get("retry_of") for t in study.trials}
    queued = set(retry_of.values())

    def retries(number: int) -> int:
        return 0 if retry_of[number] is None else 1 + retries(retry_of[number])

    for t in study.trials:
        if t.state == TrialState.FAIL and t.number not in queued and retries(t.number) < MAX_RETRIES:
            study.enqueue_trial(t.params, user_attrs={"retry_of": t.number})


def tuned_yaml(
    learner: str, base: dict, best, trials: int, steps: int, seeds: int, backend: str, staircases: int
) -> str:
    """The winning configuration as YAML, each tuned value commented with the trial that chose it."""
    tuned = best.user_attrs["sampled"]
    config = {k: v for k, v in trial_config(base, learner, tuned).items() if k not in ("name", "learner")}
    # the tuned configuration is tested at the protocol's time steps: a tuned rollout length would
    # move an update schedule's rounds (ppo2's "every 8 updates" at 1,024 steps a rollout: 2 rounds)
    config["test"] = dict(TIMESTEP_SCHEDULE)
    header = [
        f"# {learner}, tuned by `stairbench tune --learner {learner} --trials {trials} --steps {steps}` "
        f"({seeds} training seeds from {TRAIN_SEED}, {backend}): trial {best.number} of {trials}, "
        f"mean R(tau) {best.value:.3f} on tuning staircases 0-{staircases - 1}.",
        "# Every value marked 'trial N' was chosen by the study; the rest are the learner's default configuration's.",
        f"learner: {learner}",
    ]
    lines = []
    for section, values in config.items():
        lines.append(f"{section}:")
        for key, value in values.items():
            mark = f"  # trial {best.number}" if key in tuned.get(section, {}) else ""
            if key == "action_noise" and value is None:
                continue
            text = yaml.safe_dump(value, default_flow_style=True).strip().removesuffix("\n...")
            lines.append(f"  {key}: {text}{mark}")
    return "\n".join(header + lines) + "\n"
