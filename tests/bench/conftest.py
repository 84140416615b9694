"""Collect the benchmark medians so that the session ends with a control-steps/s and overhead table."""

import pytest

RATES: dict[tuple[str, str, str], float] = {}


@pytest.fixture
def record_rate():
    def record(backend: str, workload: str, kind: str, benchmark) -> None:
        RATES[(backend, workload, kind)] = 1.0 / benchmark.stats.stats.median  # robust to the VM's hiccups

    return record


def pytest_terminal_summary(terminalreporter):
    if not RATES:
        return
    tr = terminalreporter
    tr.section("control steps per second (one core, median round)")
    for backend, workload in sorted({(b, w) for b, w, _ in RATES}):
        env, raw = RATES.get((backend, workload, "env")), RATES.get((backend, workload, "raw"))
        if env and raw:
            tr.write_line(f"{backend:10s} {workload:9s} env {env:8.1f}/s   raw engine {raw:8.1f}/s   "
                          f"env overhead {100 * (raw / env - 1):5.1f}%")
