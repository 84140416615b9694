import pytest

import benchmark  # noqa: F401  (registers StairClimb-v0)
from helpers import ALL_BACKENDS


@pytest.fixture(params=ALL_BACKENDS)
def backend_name(request):
    """Every registered backend: a new backend inherits the whole env and physics suite."""
    return request.param
