"""REPORT.md reads in one screen: the verdict grid first, every figure shown, long tables folded;
each inconclusive verdict says how many runs would decide it."""

import re
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from stairbench.analysis.claims import CLAIMS, evaluate_claims, runs_needed, runs_to_decide
from stairbench.analysis.verdicts import SYMBOLS, column_name, columns, verdict_grid
from stairbench.benchmark.training import COLUMNS
from stairbench.core.robots import get_robot
from stairbench.core.spec import held_out_stairs

STORED = Path(__file__).parents[1] / "results"


def test_every_claim_text_is_a_sentence_that_reads_alone():
    for claim in CLAIMS:
        text = claim.text
        assert text[0].isupper() and text.endswith(".") and "..." not in text, text
        assert len(text.split()) >= 5 and text.count(". ") == 0, text  # one sentence, not a fragment


def test_runs_to_decide_shrinks_the_interval_as_the_square_root_of_the_runs():
    # half-width 0.04 at 10 runs; inside [-0.05, 0.05] once 0.04 * sqrt(10 / N) <= 0.02, at N = 40
    assert runs_to_decide(0.03, -0.01, 0.07, (-0.05, 0.05), 10) == (40, "holds")
    # a point estimate outside the region: wholly outside once 0.1 * sqrt(10 / N) < 0.02, at N = 251 (past 100)
    assert runs_to_decide(0.07, -0.03, 0.17, (-0.05, 0.05), 10) == (None, "")
    assert runs_to_decide(0.2, 0.1, 0.3, (-0.05, 0.05), 10)[1] == "contradicted"
    # every run the same (descent's untrained policy already at 1): more runs narrow nothing, so
    # a difference of exactly 0 on the edge of "slightly lower", (0, 0.1), stays undecided
    assert runs_to_decide(0.0, 0.0, 0.0, (0.0, 0.1), 10) == (None, "")
    # a claim of several intervals holds when the last of them does, is contradicted when the first one is
    parts = [(0.03, -0.01, 0.07, (-0.05, 0.05)), (0.03, 0.0, 0.06, (-0.05, 0.05))]
    assert runs_needed(0, 0, 0, (0, 0), parts, 10) == (40, "holds")
    parts.append((0.2, 0.1, 0.3, (-0.05, 0.05)))
    assert runs_needed(0, 0, 0, (0, 0), parts, 10)[1] == "contradicted"


def synthetic_tree(difference: float, spread: float, runs: int) -> pd.DataFrame:
    """Final test returns of default/none and default/high whose per-run means and spreads are
    exactly ``difference`` apart and ``spread`` wide (a fixed standardised draw, scaled)."""
    z = np.random.default_rng(0).standard_normal(runs)
    z = (z - z.mean()) / z.std(ddof=1)
    rows = []
    for noise, centre in (("none", 0.9), ("high", 0.9 + difference)):
        for seed, value in enumerate(centre + spread * z):
            for stair in ("small", "medium", "big"):
                rows.append(("mujoco", "default", noise, seed, "test", stair, 0, 1, 128, "progress", value))
    return pd.DataFrame(
        rows,
        columns=COLUMNS,
    )


def test_the_runs_needed_on_a_synthetic_tree_match_welchs_answer():
    difference, spread, runs = -0.02, 0.05, 10
    claims = evaluate_claims(synthetic_tree(difference, spread, runs))
    row = claims[claims.claim == "high-noise-hurts-tests"].iloc[0]
    assert row.verdict == "inconclusive" and row.would_be == "holds"
    # Welch: the 95% interval of a difference of two means of N runs each is d +- 1.96 sqrt(2 s^2 / N),
    # with s the bootstrap's plug-in spread; it clears zero once N > (1.96 sqrt(2) s / |d|)^2 (about 43)
    plug_in = spread * np.sqrt((runs - 1) / runs)
    welch = (1.96 * np.sqrt(2) * plug_in / abs(difference)) ** 2
    assert int(row.runs_needed) == pytest.approx(welch, rel=0.2)
    # and at that many runs the claim is decided
    more = evaluate_claims(synthetic_tree(difference, spread, int(row.runs_needed) + 5))
    assert more[more.claim == "high-noise-hurts-tests"].iloc[0].verdict == "holds"


def test_the_grid_cells_are_the_verdicts_of_claims_csv(tmp_path):
    """On a synthetic tree of three seeds, whose claims are decided both ways: at one seed every
    verdict is inconclusive, and a cell could not show the wrong one."""
    from synthetic import build_tree

    from stairbench.analysis.pipeline import analyze

    analyze(build_tree(tmp_path / "runs", ["mujoco"], seeds=3), tmp_path / "report", figures=False)
    claims = pd.read_csv(tmp_path / "report" / "claims.csv")
    assert {"holds", "contradicted", "inconclusive"} <= set(claims.verdict)
    grid = verdict_grid(claims)
    assert len(grid) == len(CLAIMS)
    for config, backend, seeds in columns(claims):
        rows = claims[(claims.configuration == config) & (claims.backend == backend) & (claims.seeds == seeds)]
        for cell, (_, row) in zip(grid[column_name(config, backend, seeds)], rows.iterrows()):
            verdict = row.verdict if row.evaluable else "not measured"
            assert cell.split()[0] == SYMBOLS[verdict]


def test_a_claim_no_run_could_decide_has_no_column_of_its_own():
    """A transfer claim about a robot with no runs in an engine counts 0 runs; it reads as not
    measured in that engine's column, beside the claims that were decided there."""
    row = dict(text="claim", reading="reading", configuration="default-none", holds_from=0.0, holds_to=1.0)
    claims = pd.DataFrame(
        [
            {**row, "claim": "a", "backend": "pybullet", "seeds": 10, "evaluable": True, "verdict": "holds"},
            {**row, "claim": "b", "backend": "pybullet", "seeds": 0, "evaluable": False, "verdict": "inconclusive"},
            {**row, "claim": "a", "backend": "dart", "seeds": 0, "evaluable": False, "verdict": "inconclusive"},
        ],
    ).assign(value=0.5, ci_low=0.2, ci_high=0.8, runs_needed="")
    assert columns(claims) == [("default-none", "pybullet", 10), ("default-none", "dart", 0)]
    grid = verdict_grid(claims).set_index("claim")
    cells = grid.loc["claim (reading)", "pybullet default-none n=10"].tolist()
    assert cells == [SYMBOLS["holds"], SYMBOLS["not measured"]]


def test_the_transfer_verdicts_are_counted_over_the_claims_some_runs_measured():
    from stairbench.analysis.pipeline import transfer_verdicts

    claims = pd.DataFrame(
        {
            "claim": ["a", "b", "c", "a-by-staircase", "b-by-staircase", "c-by-staircase"],
            "evaluable": [True, True, False, True, True, False],
            "verdict": ["holds", "contradicted", "inconclusive", "inconclusive", "holds", "inconclusive"],
        }
    )
    text = transfer_verdicts(claims)
    assert "1 of 2 measured hold, 1 contradicted; staircase by staircase, 1 of 2 measured hold, 0" in text
    assert transfer_verdicts(claims.assign(evaluable=False)) == "No robot has both sides measured."


def reading_part(text: str) -> list[str]:
    """REPORT.md's lines outside folded <details> blocks."""
    out, folded = [], False
    for line in text.splitlines():
        if line.startswith("<details>"):
            folded = True
        if not folded:
            out.append(line)
        if line.startswith("</details>"):
            folded = False
    return out


def check_report(report: Path, descent: bool = False) -> None:
    """REPORT.md reads in one screen: its verdicts first, no long line, every figure shown, and
    the ascent part, descent's section (which the report has if and only if ``descent``) and the
    rest within their line budgets."""
    text = report.read_text()
    assert ("\n## Descent" in text) is descent
    sections = [line for line in text.splitlines() if line.startswith("## ")]
    assert sections[0] == "## The verdicts"
    verdicts = text.split("## The verdicts", 1)[1]
    assert verdicts.lstrip().split("\n", 2)[1].strip() == "" and "\n| claim " in verdicts.split("\n## ", 1)[0]
    long = [line for line in text.splitlines() if len(line) > 200 and not line.startswith("|")]
    assert long == []
    shown = set(re.findall(r"!\[[^\]]*\]\(figures/([^)]+)\)", text))
    assert {p.name for p in (report.parent / "figures").glob("*.png")} <= shown
    ascent, _, after = text.partition("\n## Descent")
    descent, _, rest = after.partition("\n## ")  # what follows it: the robots' sections, the wall time
    robots, _, wall = rest.rpartition("\n## Wall time per run")
    assert len(reading_part(ascent)) <= 250
    assert len(reading_part(descent)) <= 40  # its own report, descent/REPORT.md, has the rest
    assert len(reading_part(robots)) <= 30  # each robot's own report has the rest
    assert len(reading_part(wall)) <= 20


def test_the_smoke_report_reads_in_one_screen(smoke):
    check_report(smoke[1] / "REPORT.md")


def test_the_stored_report_reads_in_one_screen():
    check_report(STORED / "REPORT.md", descent=True)
    claims = pd.read_csv(STORED / "claims.csv")
    assert {"seeds", "runs_needed", "would_be"} <= set(claims.columns)
    undecided = claims[(claims.verdict == "inconclusive") & claims.evaluable & (claims.runs > 1)]
    assert undecided.runs_needed.notna().all()


def test_the_learners_are_a_dimension_of_the_claims_and_the_report(with_sac):
    """SAC's three rewards beside PPO's six conditions: SAC's claims are decided wherever its
    conditions exist, its column is in the grid, and REPORT.md compares it, in one screen."""
    _, report = with_sac
    check_report(report / "REPORT.md")
    claims = pd.read_csv(report / "claims.csv")
    assert set(claims.learner) == {"ppo", "sac"}
    sac = claims[claims.learner == "sac"].set_index("claim")
    assert set(sac.configuration) == {"sac"} and set(sac.backend) == {"mujoco"}
    assert sac.loc["sp-least-stable"].evaluable and not sac.loc["high-noise-slower"].evaluable
    grid = pd.read_csv(report / "tables" / "verdicts.csv")
    assert "mujoco sac n=1" in grid.columns
    text = (report / "REPORT.md").read_text()
    assert "**Across learners** (ppo, sac;" in text and "under every learner, " in text
    assert "figures/fig5_learners.png" in text.split("## Learning and testing", 1)[1].split("\n## ", 1)[0]
    assert "- `sac`:\n  - mujoco, seeds 0-2: " in text.split("## Headline", 1)[1].split("\n## ", 1)[0]
    head = pd.read_csv(report / "tables" / "learners_headline.csv")
    assert set(head.configuration) == {"ppo2", "sac"}
    poi = pd.read_csv(report / "tables" / "learners_improvement.csv")
    assert set(poi.X) == {"sac"} and set(poi.Y) == {"ppo2"} and set(poi.reward) == {"default", "nesm", "sp"}
    assert "| mujoco    | sac       |" in text.split("## Wall time per run", 1)[1]
    assert "and of other learners 3 of `sac`" in text
    # the side-by-side table: what each configuration is, and its final policies in every engine
    table = pd.read_csv(report / "tables" / "learners_table.csv").set_index(["configuration", "reward"])
    assert table.loc[("sac", "default"), "what it is"] == "the library's defaults"
    assert table.loc[("ppo2", "default"), "what it is"] == "the paper's PPO (ppo2)"
    assert table.loc[("sac", "default"), "runs"] == 1 and table.loc[("sac", "default"), "P(X > ppo2)"] != "–"
    assert table.loc[("sac", "default"), "held-out success, own engine"] != "–"
    assert "Every learner and configuration side by side" in text and "include each learner's own exploration" in text


def test_a_missing_run_of_another_learner_is_named(with_sac, tmp_path):
    import shutil

    from stairbench.analysis.pipeline import IncompleteResults, analyze

    runs = tmp_path / "runs"
    shutil.copytree(with_sac[0], runs)
    shutil.rmtree(runs / "mujoco" / "nesm-none" / "sac" / "seed0")
    with pytest.raises(IncompleteResults, match=r"missing: .*mujoco/nesm-none/sac/seed0"):
        analyze(runs, tmp_path / "out")


def test_a_tuned_ppo_owes_the_three_rewards_and_a_registered_one_the_paper_grid(tmp_path):
    """PPO's tuned configuration is trained on the paper's three rewards without noise, as the other
    learners are: such a tree is complete; the same three conditions under ``ppo2`` lack the noise
    conditions of the paper's grid."""
    from synthetic import build_tree

    from stairbench.analysis.pipeline import IncompleteResults, analyze

    rewards = ["default", "nesm", "sp"]
    tuned = Path(__file__).parents[1] / "results" / "tuning" / "ppo" / "ppo-tuned.yaml"
    runs = build_tree(tmp_path / "tuned", ["mujoco"], rewards, seeds=2, config_file=tuned)
    analyze(runs, tmp_path / "tuned-report", figures=False, tuning=tuned.parents[1])
    assert set(pd.read_csv(tmp_path / "tuned-report" / "claims.csv").configuration) == {"ppo-tuned"}
    report = (tmp_path / "tuned-report" / "REPORT.md").read_text()  # the stored study, summed up
    assert "## Tuning: the studies behind the tuned configurations" in report
    assert "| ppo       |               20 |" in report and "| trial 3  |" in report
    paper = build_tree(tmp_path / "ppo2", ["mujoco"], rewards, seeds=2)
    with pytest.raises(IncompleteResults, match=r"missing: .*mujoco/default-high/seed0"):
        analyze(paper, tmp_path / "ppo2-report", figures=False)


def test_the_headline_may_have_more_seeds_than_the_other_conditions(tmp_path):
    """The headline (default reward, no noise) is asked at 10 seeds in every engine and the other
    rewards at 3 in some: such a tree is complete, and a run missing among the others is named."""
    import shutil

    from synthetic import build_tree

    from stairbench.analysis.pipeline import IncompleteResults, analyze

    runs = build_tree(tmp_path / "runs", ["mujoco"], ["default"], seeds=3, robot="jaguar")
    build_tree(runs, ["mujoco"], ["nesm", "sp"], seeds=2, robot="jaguar")
    analyze(runs, tmp_path / "report", figures=False)
    shutil.rmtree(runs / "jaguar" / "mujoco" / "sp-none" / "seed1")
    with pytest.raises(IncompleteResults, match=r"missing: .*jaguar/mujoco/sp-none/seed1"):
        analyze(runs, tmp_path / "again", figures=False)


def test_a_task_without_an_analysis_of_its_own_is_analysed_as_every_task_is(tmp_path):
    """One analyze serves every task: a registered task that names no analysis module gets the
    same steps (claims, tables, verdicts, generalisation) under its own folder, its own
    REPORT.md and a section of the main one, and ascent's files do not change because of it."""
    from synthetic import build_tree

    from stairbench.analysis.pipeline import analyze
    from stairbench.benchmark.controller import ascent_rule
    from stairbench.benchmark.tasks import TASKS, Task, register_task
    from stairbench.benchmark.tasks.ascent import observation_bounds, on_the_landing

    register_task(
        Task(
            name="two-steps",
            env_id="StairTwoSteps-v0",
            descending=False,
            observation_bounds=observation_bounds,
            succeeded=on_the_landing,
            scripted=ascent_rule,
            conditions=("default-none", "nesm-none", "sp-none"),
        )
    )
    try:
        alone = build_tree(tmp_path / "alone", ["mujoco"], seeds=2)
        both = build_tree(tmp_path / "both", ["mujoco"], seeds=2)
        build_tree(both, ["mujoco"], seeds=2, task="two-steps")
        analyze(alone, tmp_path / "alone-report", figures=False)
        analyze(both, tmp_path / "both-report", figures=False)
    finally:
        del TASKS["two-steps"]
    own = tmp_path / "both-report" / "two-steps"
    claims = pd.read_csv(own / "claims.csv")
    assert set(claims.task) == {"two-steps"} and set(claims.learner) == {"ppo"}
    assert {"holds", "contradicted", "inconclusive"} & set(claims.verdict)
    assert (own / "tables" / "verdicts.csv").exists() and (own / "generalisation.csv").exists()
    assert "# stairbench report: two-steps" in (own / "REPORT.md").read_text()
    main = (tmp_path / "both-report" / "REPORT.md").read_text()
    assert "\n## two-steps\n" in main and main.index("## two-steps") < main.index("## Wall time per run")
    for name in ("claims.csv", "generalisation.csv", "tables/verdicts.csv"):
        assert (tmp_path / "both-report" / name).read_bytes() == (tmp_path / "alone-report" / name).read_bytes()


def test_each_robots_runs_are_analysed_apart_and_the_default_robots_files_do_not_change(tmp_path):
    """A robot is never pooled with another: the Jaguar's runs beside the default robot's are a part
    of their own, under ``jaguar/``, set beside the default's in the main report's every-robot
    section; the default robot's files are byte for byte those of its runs analysed alone.  The
    Jaguar's runs alone get a short section of their own, their grid folded."""
    from synthetic import build_tree

    from stairbench.analysis.pipeline import analyze

    alone = build_tree(tmp_path / "alone", ["mujoco"], seeds=2)
    both = build_tree(tmp_path / "both", ["mujoco"], seeds=2)
    build_tree(both, ["mujoco"], seeds=2, robot="jaguar")
    analyze(alone, tmp_path / "alone-report", figures=False)
    analyze(both, tmp_path / "both-report", figures=False)
    for name in ("claims.csv", "claims_3seeds.csv", "generalisation.csv", "tables/verdicts.csv"):
        if (tmp_path / "alone-report" / name).exists():
            assert (tmp_path / "both-report" / name).read_bytes() == (tmp_path / "alone-report" / name).read_bytes()
    own = tmp_path / "both-report" / "jaguar"
    general = pd.read_csv(own / "generalisation.csv")
    jaguar_rises = {round(s.rise, 9) for s in held_out_stairs(2, get_robot("jaguar"))}
    assert {round(r, 9) for r in general.rise} == jaguar_rises  # its own held-out grid, not the default's
    assert len(pd.read_csv(own / "claims.csv")) and (own / "REPORT.md").exists()
    main = (tmp_path / "both-report" / "REPORT.md").read_text()
    assert "\n## ascent: every robot\n" in main and "[jaguar](jaguar/REPORT.md)" in main
    assert "\n## ascent, robot jaguar\n" not in main and "- differs by robot (" in main
    assert "<summary>The verdict grid of every robot</summary>" in main and "mujoco jaguar ppo2 n=2" in main
    jaguar = build_tree(tmp_path / "jaguar", ["mujoco"], seeds=2, robot="jaguar")
    analyze(jaguar, tmp_path / "jaguar-report", figures=False)
    alone = (tmp_path / "jaguar-report" / "REPORT.md").read_text()
    assert "\n## ascent, robot jaguar\n" in alone and "[jaguar/REPORT.md](jaguar/REPORT.md)" in alone
    assert "\n- " in alone.split("<details>", 1)[0] and "<summary>The verdict grid</summary>" in alone


def test_a_tree_of_descent_alone_is_analysed_and_shown_from_its_own_folder(tmp_path):
    """No ascent run, so no main part: the command prints descent's verdicts and names the folder
    its tables are in; descent's figures are drawn there and linked from its report."""
    from helpers import stairbench
    from synthetic import build_tree

    runs = build_tree(tmp_path / "runs", ["mujoco"], task="descent", seeds=2)
    out = tmp_path / "report"
    printed = stairbench("analyze", str(runs), "--out", str(out)).stdout
    assert f"tablesin{out / 'descent' / 'tables'}," in "".join(printed.split())  # rich may wrap the path
    assert "mujoco ppo2 n=2" in printed and not (out / "claims.csv").exists()
    assert (out / "descent" / "claims.csv").exists() and (out / "REPORT.md").exists()
    assert "![peak pitch rate](figures/fig_pitch_rate.png)" in (out / "descent" / "REPORT.md").read_text()
    assert (out / "descent" / "figures" / "fig_pitch_rate.png").stat().st_size > 10_000
