import pytest

import benchmark  # noqa: F401  (registers StairClimb-v0)
from helpers import ALL_BACKENDS


@pytest.fixture(params=ALL_BACKENDS)
def backend_name(request):
    """Every registered backend: a new backend inherits the whole env and physics suite."""
    return request.param


@pytest.fixture(scope="session")
def smoke(tmp_path_factory):
    """The pipeline of `make smoke`: both engines, the paper's six conditions, one seed, 300 steps,
    each policy evaluated on a 2 x 2 held-out grid in both engines."""
    from helpers import stairbench

    root = tmp_path_factory.mktemp("smoke")
    runs, report = root / "runs", root / "report"
    stairbench("run", "--seeds", "1", "--steps", "300", "--workers", "2", "--eval-grid", "2", "--out", str(runs))
    out = stairbench("analyze", str(runs), "--out", str(report))
    assert str(report / "REPORT.md") in out.stdout.replace("\n", "")
    return runs, report
