"""How long ``stairbench analyze`` takes on the stored tree, figures and all (``make bench``)."""

from pathlib import Path

import pytest

from stairbench.analysis.pipeline import analyze

ROOT = Path(__file__).parents[2]


def test_analyze_the_stored_tree(benchmark, tmp_path):
    baselines = ROOT / "results" / "baselines"
    if not baselines.is_dir():
        pytest.skip("no stored baselines in this checkout")
    benchmark.pedantic(
        analyze,
        args=(baselines, tmp_path / "analysis"),
        kwargs={
            "allow_incomplete": True,
            "variants": {"ppo-sb3": ROOT / "results" / "variants" / "ppo-sb3"},
            "calibration": ROOT / "results" / "calibration",
        },
        rounds=1,
        iterations=1,
    )
