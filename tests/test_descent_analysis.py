"""Descent's analysis: its own claims, marked, its report, and the ascent analysis untouched by it."""

import numpy as np
import pandas as pd
import pytest
from test_report import check_report

from stairbench.analysis.descent import (
    FOLLOW_UP,
    LEARNING_COURSE,
    UNINFORMATIVE_AT,
    c_pitch_rate_lowers_peak,
    mark_uninformative,
)
from stairbench.analysis.verdicts import section_of, summary_lines
from stairbench.benchmark.evaluation import COLUMNS as EVALUATION_COLUMNS
from stairbench.benchmark.training import COLUMNS


def test_the_ascent_analysis_does_not_see_the_descent_runs(with_descent):
    """The same ascent runs analysed with descent runs beside them and alone: every ascent table
    and the claims are the same."""
    _, report, alone = with_descent
    with_runs = pd.read_csv(report / "claims.csv")
    assert (with_runs.task == "ascent").all()
    pd.testing.assert_frame_equal(with_runs, pd.read_csv(alone / "claims.csv"))
    for table in (alone / "tables").glob("*.csv"):
        assert (report / "tables" / table.name).read_bytes() == table.read_bytes(), table.name


def test_the_descent_claims_are_marked_and_carry_the_follow_ups(with_descent):
    _, report, _ = with_descent
    claims = pd.read_csv(report / "descent" / "claims.csv")
    assert (claims.task == "descent").all()
    paper = claims[claims.source == "paper, asked of descent"]
    assert paper.text.str.startswith("Asked of descent: ").all()
    follow_up = claims[claims.claim == FOLLOW_UP.key]
    assert len(follow_up) and (follow_up.source == "follow-up").all() and follow_up.evaluable.all()
    # the untrained descent already returns ~1, so learning's course cannot inform: marked, with the reason
    course = claims[claims.claim.isin(LEARNING_COURSE) & claims.evaluable]
    assert len(course) and (course.verdict == "uninformative").all()
    assert course.detail.str.startswith("uninformative: the untrained policy already returns").all()


def test_the_report_has_a_descent_section_and_descent_its_own_report(with_descent):
    _, report, _ = with_descent
    check_report(report / "REPORT.md", descent=True)
    text = (report / "REPORT.md").read_text()
    section = text.split("## Descent: the follow-up's task", 1)[1].split("\n## ", 1)[0]
    # the learned policies' held-out peaks, then the fixed ones' (the stored calibration's best
    # fixed posture, chosen on its tuning staircases), then whether learning is below them
    assert "peak pitch rate on the held-out grid [rad/s]:\n  default policies" in section
    assert "flat flippers 2." in section or "flat flippers 3." in section or "flat flippers 4." in section
    assert "the best fixed posture 2." in section or "the best fixed posture 1." in section
    assert "learned policies below the best fixed posture: default" in section
    assert "learned policies below flat flippers: default" in section
    assert "The descent verdict grid" in section and "mujoco ppo2 n=2" in section
    whole = (report / "descent" / "REPORT.md").read_text()
    assert "## Is descent worth learning?" in whole and "- mujoco: **yes**" in whole
    assert "![" not in whole  # analysed without figures, so none is linked
    head = pd.read_csv(report / "descent" / "tables" / "headline.csv")
    assert list(head.backend) == ["mujoco"] and head["all seeds"].iloc[0].endswith("of 2")
    beats = pd.read_csv(report / "descent" / "tables" / "headline_claims.csv")
    assert set(beats.claim) == {
        f"learned-below-{posture}-{reward}"
        for posture in ("best-posture", "flat")
        for reward in ("default", "pitch-rate", "shock")
    }
    assert (beats.runs == 2).all() and beats.verdict.isin(["holds", "contradicted", "inconclusive"]).all()


def tidy(peaks: dict[str, list[float]], returns: dict[str, list[float]]) -> pd.DataFrame:
    """A last test round per run: one row per reward, seed, Table I staircase and metric."""
    rows = []
    for reward in peaks:
        for seed, (peak, ret) in enumerate(zip(peaks[reward], returns[reward])):
            for stair in ("small", "medium", "big"):
                for metric, value in (("peak_pitch_rate", peak), ("progress", ret)):
                    rows.append(("mujoco", reward, "none", seed, "test", stair, 9, 0, 0, metric, value))
    return pd.DataFrame(
        rows,
        columns=COLUMNS,
    )


@pytest.mark.parametrize("pitch_rate_return, verdict", [(1.0, "holds"), (0.8, "contradicted")])
def test_the_follow_ups_claim_needs_a_lower_peak_without_losing_return(pitch_rate_return, verdict):
    rng = np.random.default_rng(0)
    df = tidy(
        {"default": list(3.5 + 0.05 * rng.standard_normal(6)), "pitch-rate": list(2.5 + 0.05 * rng.standard_normal(6))},
        {"default": [1.0] * 6, "pitch-rate": [pitch_rate_return] * 6},
    )
    value, _lo, hi, got, detail, _region, parts = c_pitch_rate_lowers_peak(df)
    assert got == verdict and hi < 0 and value == pytest.approx(-1.0, abs=0.1)
    assert len(parts) == 2 and "R(tau)" in detail


def test_only_an_engine_whose_untrained_policy_returns_about_one_makes_course_claims_uninformative():
    claims = pd.DataFrame(
        {
            "backend": ["a", "a", "b"],
            "claim": [LEARNING_COURSE[0], "nesm-not-safer", LEARNING_COURSE[0]],
            "evaluable": True,
            "verdict": "holds",
            "runs_needed": "",
            "would_be": "",
            "detail": "x",
        }
    )
    untrained = pd.DataFrame(
        {
            "backend": ["a", "b"],
            "untrained": [UNINFORMATIVE_AT, UNINFORMATIVE_AT - 0.01],
            "lo": [0.9, 0.9],
            "hi": [1.0, 1.0],
            "runs": [6, 6],
        }
    )
    marked = mark_uninformative(claims, untrained)
    assert list(marked.verdict) == ["uninformative", "holds", "holds"]


def test_the_short_summary_names_the_engines_of_a_claim_that_depends_on_them():
    """Each engine at its most runs: MuJoCo's 3-run cell is left out for its 10-run one."""
    rows = [
        ("mujoco", 10, "a", "holds"),
        ("mujoco", 3, "a", "inconclusive"),
        ("dart", 3, "a", "holds"),
        ("mujoco", 10, "b", "holds"),
        ("dart", 3, "b", "inconclusive"),
        ("pybullet", 10, "b", "holds"),
        ("mujoco", 10, "c", "holds"),
        ("dart", 3, "c", "holds"),
        ("pybullet", 10, "c", "holds"),
    ]
    claims = pd.DataFrame(rows, columns=["backend", "seeds", "claim", "verdict"]).assign(evaluable=True)
    claims.loc[(claims.backend == "pybullet") & (claims.claim == "c"), "evaluable"] = False
    assert section_of(claims) == {
        "holds": ["a", "c"],
        "depends on the engine": ["b: holds in mujoco, pybullet; inconclusive in dart"],
    }


def test_the_short_summary_wraps_claim_keys_whole():
    keys = [f"claim-with-a-long-hyphenated-key-{i}" for i in range(12)]
    claims = pd.DataFrame({"backend": "mujoco", "seeds": 10, "claim": keys, "verdict": "holds", "evaluable": True})
    [item] = summary_lines(claims)
    assert item.count("\n") >= 1 and all(key in item.replace("\n  ", " ") for key in keys)
    assert all(line.startswith(("- holds (12): claim-", "  claim-")) for line in item.splitlines())


def test_the_headline_claims_set_each_run_beside_the_best_posture_chosen_on_the_tuning_staircases(tmp_path):
    """Synthetic calibration and evaluation rows, no engine: the best posture is the one lowest on the
    tuning staircases (posture 3 here, though posture 0 is lowest on the held-out grid), and each
    claim is the runs' held-out peaks minus that posture's on the same staircases."""
    from stairbench.analysis.descent import headline_claims

    tuning = [2.6, 2.5, 2.4, 2.0] + [3.0] * 21
    rows = [("mujoco", "flat", "held-out", i, "peak_pitch_rate", 3.0) for i in range(4)]
    rows += [
        ("mujoco", "postures", "held-out", k * 4 + i, "peak_pitch_rate", 1.0 if k == 0 else 2.0 + 0.1 * k)
        for k in range(25)
        for i in range(4)
    ]
    pd.DataFrame(rows, columns=["backend", "probe", "stair", "episode", "metric", "value"]).to_csv(
        tmp_path / "mujoco-descent.csv", index=False
    )
    pd.DataFrame(
        {"front": 0.0, "rear": 0.0, "tuning peak": tuning, "tuning successes": 30, "tuning episodes": 30}
    ).to_csv(tmp_path / "mujoco-descent_postures.csv", index=False)
    evaluations = pd.DataFrame(
        [
            (
                "mujoco",
                reward,
                "none",
                seed,
                "mujoco",
                "held-out",
                f"h{i}",
                0.2,
                25.0,
                "peak_pitch_rate",
                2.0 + 0.02 * seed,
            )
            for reward in ("default", "pitch-rate", "shock")
            for seed in range(5)
            for i in range(4)
        ],
        columns=EVALUATION_COLUMNS,
    )
    claims = headline_claims(evaluations, tmp_path).set_index("claim")
    best = claims.loc["learned-below-best-posture-shock"]
    assert best["posture peak"] == pytest.approx(2.3) and best.runs == 5
    assert best.value == pytest.approx(2.04 - 2.3) and best.verdict == "holds"
    flat = claims.loc["learned-below-flat-default"]
    assert flat.value == pytest.approx(2.04 - 3.0) and flat.verdict == "holds"
    evaluations["value"] += 1.5  # every run above the best posture, and above flat flippers too
    again = headline_claims(evaluations, tmp_path).set_index("claim")
    assert again.loc["learned-below-best-posture-default", "verdict"] == "contradicted"
    assert again.loc["learned-below-flat-pitch-rate", "verdict"] == "contradicted"


def test_an_engine_without_a_calibration_says_its_postures_are_not_calibrated(tmp_path):
    from stairbench.analysis.descent import fixed_postures, headline_claims, reference_peaks

    assert set(fixed_postures(tmp_path, "mujoco").values()) == {"not calibrated"}
    assert reference_peaks(tmp_path, "mujoco") is None
    rows = pd.DataFrame(
        [("mujoco", "default", "none", 0, "mujoco", "held-out", "h0", 0.1, 30.0, "peak_pitch_rate", 2.0)],
        columns=EVALUATION_COLUMNS,
    )
    assert headline_claims(rows, tmp_path).empty  # nothing to set the runs beside
