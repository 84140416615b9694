"""Collect the benchmark medians so that the run ends with a control-steps/s and overhead table."""

import pytest

RATES: dict[tuple[str, str, str], float] = {}
PAIRED: dict[tuple[str, str], float] = {}


@pytest.fixture
def record_rate():
    def record(backend: str, workload: str, kind: str, benchmark) -> None:
        RATES[(backend, workload, kind)] = 1.0 / benchmark.stats.stats.median  # robust to the VM's hiccups

    return record


@pytest.fixture
def record_overhead():
    def record(backend: str, workload: str, overhead: float) -> None:
        PAIRED[(backend, workload)] = overhead

    return record


def pytest_terminal_summary(terminalreporter):
    if not RATES and not PAIRED:
        return
    tr = terminalreporter
    tr.section("control steps per second (one core, median round); env overhead, paired rounds")
    for backend, workload in sorted({(b, w) for b, w, _ in RATES} | set(PAIRED)):
        env, raw = RATES.get((backend, workload, "env")), RATES.get((backend, workload, "raw"))
        line = f"{backend:10s} {workload:9s}"
        if env and raw:
            line += f" env {env:8.1f}/s   raw engine {raw:8.1f}/s   apart {100 * (raw / env - 1):5.1f}%"
        elif env:
            line += f" env {env:8.1f}/s"
        if (backend, workload) in PAIRED:
            line += f"   paired {100 * PAIRED[(backend, workload)]:5.1f}%"
        tr.write_line(line)
