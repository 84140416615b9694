import pytest

import benchmark  # noqa: F401  (registers StairClimb-v0)
from helpers import ALL_BACKENDS


# Under pytest-xdist (`make test` runs two workers) each module's tests share a worker, so that its
# module fixtures are built once, and so do all the users of the one smoke pipeline.
SMOKE_USERS = {"test_analysis.py", "test_integrity.py"}


def pytest_collection_modifyitems(items):
    for item in items:
        name = item.path.name
        item.add_marker(pytest.mark.xdist_group("smoke" if name in SMOKE_USERS else name))


@pytest.fixture(params=ALL_BACKENDS)
def backend_name(request):
    """Every registered backend: a new backend inherits the whole env and physics suite."""
    return request.param


@pytest.fixture(scope="session")
def smoke(tmp_path_factory):
    """The pipeline of `make smoke` for every engine: the paper's six conditions, one seed, one PPO
    update (128 steps), each policy evaluated on Table I and a 2 x 2 held-out grid in every engine."""
    from helpers import stairbench

    root = tmp_path_factory.mktemp("smoke")
    runs, report = root / "runs", root / "report"
    stairbench("run", "--seeds", "1", "--steps", "128", "--workers", "2", "--eval-grid", "2", "--out", str(runs))
    out = stairbench("analyze", str(runs), "--out", str(report))
    assert str(report / "REPORT.md") in out.stdout.replace("\n", "")
    return runs, report
