# stairbench — `make reproduce` regenerates the paper's tables and figures; `make test` runs the tests.
PYTHON ?= python3.11
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
BACKENDS ?= mujoco pybullet
SEEDS ?= 3
STEPS ?= 10000
WORKERS ?= $(shell nproc)
# make reproduce writes under results/reproduce/ only: the stored results beside it stay as committed
OUT ?= results/reproduce/runs
REPORT_DIR ?= results/reproduce
BASELINE ?= results/baselines
EVAL_GRID ?= 4
# the learners to train: ppo (the paper's) alone by default; LEARNERS="ppo sac td3" adds the others
LEARNERS ?= ppo
# the tasks: ascent (the paper's) alone by default; TASKS="ascent descent" adds the follow-up's descent
TASKS ?= ascent
# the robots: the default alone by default; ROBOTS="default absolem jaguar" adds the follow-up's two
# (the paper's three rewards without noise) and evaluates each robot's default-reward policies on the others
ROBOTS ?= default
# other PPO configurations' trees, analysed beside the runs (the claims under SB3's defaults too)
VARIANTS ?= ppo-sb3=results/variants/ppo-sb3 ppo-tuned=results/variants/ppo-tuned td3-tuned=results/variants/td3-tuned sac-tuned=results/variants/sac-tuned

.PHONY: venv lint typecheck test test-all bench reproduce smoke clean

# the example plugins, which the tests load: a reward and a noise level, and a learner
EXAMPLE_PLUGINS := examples/stairbench-stay-low examples/stairbench-cem

# uv installs what pip would, from the same indexes, in a third of the time (30 s against about
# 100 s here); it reads pip's find-links from PIP_FIND_LINKS (where a local CPU build of torch lies).
# Bytecode is written as modules are first imported, so only what runs is compiled (compiling all
# of torch up front took 30 s of a fresh `make test`); where PYTHONDONTWRITEBYTECODE is set,
# nothing would be, and every process would compile pandas and matplotlib again (3 s a command)
UV := $(BIN)/uv pip install --python $(BIN)/python --quiet
unexport PYTHONDONTWRITEBYTECODE
export UV_FIND_LINKS ?= $(PIP_FIND_LINKS)

$(STAMP): pyproject.toml $(addsuffix /pyproject.toml,$(EXAMPLE_PLUGINS))
	@command -v $(PYTHON) >/dev/null || { echo "need $(PYTHON) (pybullet 3.2.7 has wheels only up to CPython 3.11)"; exit 1; }
	test -d $(VENV) || $(PYTHON) -m venv $(VENV)
	$(BIN)/pip install --quiet "uv==0.13.*"
	$(UV) -e ".[test,ray]"
	$(UV) --no-deps $(addprefix -e ,$(EXAMPLE_PLUGINS))
	touch $(STAMP)

venv: $(STAMP)

# `make test` leaves out the tests marked slow (DART's and PyBullet's calibrations); `make test-all` runs them too.
# Both run on two pytest-xdist workers, a module's tests on one worker (tests/conftest.py says why).
TEST_WORKERS ?= 2
PYTEST := $(BIN)/python -m pytest -q --benchmark-skip -n $(TEST_WORKERS) --dist loadgroup

# ruff (lint and format) and mypy (tests/typecheck.py says why mypy) are configured in pyproject.toml
lint: $(STAMP)
	$(BIN)/ruff check .
	$(BIN)/ruff format --check .

typecheck: $(STAMP)
	$(BIN)/python tests/typecheck.py

# mypy (40 s from cold, one core) runs beside the tests rather than before them; its findings print
# after theirs, and either failing fails the target
TYPECHECKED = $(BIN)/python tests/typecheck.py > $(VENV)/typecheck.log 2>&1 & types=$$!; \
	$(1); tests=$$?; wait $$types; typed=$$?; cat $(VENV)/typecheck.log; \
	[ $$tests -eq 0 ] && [ $$typed -eq 0 ]

test: lint
	@$(call TYPECHECKED,$(PYTEST) -m "not slow")

test-all: lint
	@$(call TYPECHECKED,$(PYTEST))

bench: $(STAMP)
	$(BIN)/python -m pytest -q --benchmark-only --benchmark-columns=min,mean,median,ops,rounds tests/bench

# PPO trains the task's paper grid on the default robot (descent: the paper's six conditions,
# pitch-rate-none and shock-none); every other learner and robot the paper's three rewards without
# noise (descent: and its two)
reproduce: $(STAMP)
	set -e; for robot in $(ROBOTS); do for task in $(TASKS); do for learner in $(LEARNERS); do \
		if [ $$learner = ppo ] && [ $$robot = default ]; then conditions=paper; else conditions="default nesm sp"; fi; \
		if [ "$$conditions" != paper ] && [ $$task = descent ]; then conditions="$$conditions pitch-rate shock"; fi; \
		$(BIN)/stairbench run --task $$task --learner $$learner --robot $$robot --conditions $$conditions \
			--backend $(BACKENDS) --seeds $(SEEDS) --steps $(STEPS) --workers $(WORKERS) --eval-grid $(EVAL_GRID) \
			--out $(OUT); \
	done; done; done
	set -e; if [ $(words $(ROBOTS)) -gt 1 ]; then for robot in $(ROBOTS); do \
		$(BIN)/stairbench evaluate $(OUT) --robot $$robot --conditions default-none --task ascent; \
	done; fi
	$(BIN)/stairbench analyze $(OUT) --out $(REPORT_DIR) $(foreach v,$(VARIANTS),--variant $(v))
	$(BIN)/stairbench compare $(OUT) --baseline $(BASELINE)
	@echo "tables: $(REPORT_DIR)/tables  figures: $(REPORT_DIR)/figures  report: $(REPORT_DIR)/REPORT.md"

# The same pipeline at a tiny scale; it compares its runs with themselves (exact mode).
smoke: $(STAMP)
	$(MAKE) reproduce OUT=results/smoke/runs REPORT_DIR=results/smoke BASELINE=results/smoke/runs \
		SEEDS=1 STEPS=128 EVAL_GRID=2 BACKENDS="$(BACKENDS)" VARIANTS=

clean:
	rm -rf $(VENV) results/smoke .pytest_cache
