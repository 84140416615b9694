"""REPORT.md's summary of the tuning studies: the winner among completed trials, each seed's score,
the defaults beside it, and a received folder read within bounds."""

import json
import os

import pandas as pd
import pytest

from stairbench.analysis.pipeline import studies_section
from stairbench.analysis.studies import TRIALS_BYTES, studies

TRIALS = """number,state,value,intermediate_values_0,intermediate_values_1,duration,retry_of,diverged
0,COMPLETE,0.80,0.70,0.80,0 days 00:30:00,,
1,PRUNED,0.99,0.99,,0 days 00:06:00,,
2,FAIL,,,,0 days 00:12:00,,
3,COMPLETE,0.85,0.90,0.85,0 days 00:30:00,2,
4,PRUNED,,,,0 days 00:00:06,,"training seed 90000: action must be finite, got [nan, nan]"
"""


def write_study(folder, reference=None):
    folder.mkdir(parents=True)
    (folder / "trials.csv").write_text(TRIALS)
    if reference is not None:
        (folder / "reference.json").write_text(json.dumps(reference))


def test_the_winner_is_the_best_completed_trial_set_beside_the_defaults(tmp_path):
    write_study(tmp_path / "sac", {"config_name": "sac", "scores": [0.5, 0.7], "score": 0.6})
    row = studies(tmp_path).iloc[0]
    # trial 1's 0.99 is one seed of a pruned trial: not a winner; a failed trial is not counted
    assert (row.learner, row["trials counted"], row.completed, row["cut short or failed"]) == ("sac", 4, 2, 1)
    assert row["diverged (pruned)"] == 1 and row["hours of trials (wall)"] == pytest.approx(78.1 / 60)
    assert row.winner == "trial 3" and row["winner's score"] == "0.850 (n=2: 0.900, 0.800)"
    assert row["defaults, as a trial"] == "`sac` 0.600 (n=2: 0.500, 0.700)" and row["winner minus defaults"] == "+0.250"
    assert studies_section(tmp_path)[0].startswith("## Tuning") and studies_section(tmp_path / "none") == []


def test_a_received_studies_folder_is_read_within_bounds_and_without_links(tmp_path):
    outside = tmp_path / "outside"
    write_study(outside / "td3")
    received = tmp_path / "received"
    received.mkdir()
    os.symlink(outside / "td3", received / "td3")  # a linked learner folder is not followed
    assert studies(received).empty
    (received / "sac").mkdir()
    os.symlink(outside / "td3" / "trials.csv", received / "sac" / "trials.csv")
    with pytest.raises(ValueError, match=r"sac/trials.csv is a symbolic link"):
        studies(received)
    (received / "sac" / "trials.csv").unlink()
    one_more = "5,COMPLETE,0.1,0.1,0.1,0 days 00:00:01,,\n"
    (received / "sac" / "trials.csv").write_text(TRIALS + one_more * (TRIALS_BYTES // len(one_more)))
    with pytest.raises(ValueError, match=r"more than the 1048576 bytes"):
        studies(received)
    (received / "sac" / "trials.csv").write_text("a,b\n1,2\n")
    with pytest.raises(ValueError, match="is not a study's trials"):
        studies(received)
    assert list(pd.read_csv(outside / "td3" / "trials.csv").number) == [0, 1, 2, 3, 4]
