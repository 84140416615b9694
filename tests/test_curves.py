"""The analysis' row selections: made once per frame, never served to another frame."""

import gc

import pandas as pd

from stairbench.analysis import curves
from stairbench.analysis.claims import rows_of


def frame(value: float) -> pd.DataFrame:
    return pd.DataFrame({"reward": ["default", "nesm"], "noise": ["none", "none"], "value": [value, 2 * value]})


def test_a_selection_is_made_once_per_frame_and_key():
    df, made = frame(1.0), []
    first = curves.selection(df, ("k",), lambda: made.append(1) or len(made))
    again = curves.selection(df, ("k",), lambda: made.append(1) or len(made))
    assert first == again == 1 and made == [1]
    assert curves.selection(df, ("other",), lambda: "other") == "other"


def test_a_new_frame_gets_its_own_rows_even_at_a_dead_frames_address():
    seen = []
    for value in (1.0, 5.0, 9.0):  # each frame dies before the next, which may reuse its address
        seen.append(float(rows_of(frame(value), "default", "none").value.iloc[0]))
        gc.collect()
    assert seen == [1.0, 5.0, 9.0]


def test_a_frames_selections_go_with_it():
    df = frame(3.0)
    rows_of(df, "nesm", "none")
    assert id(df) in curves._SELECTIONS
    key = id(df)
    del df
    gc.collect()
    assert key not in curves._SELECTIONS
