# The two commands a new user runs: `make demo` (the main job) and `make test`.
# Each creates .venv and installs tactgp into it on first use.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: demo test lint bench report clean

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/pip install --quiet --upgrade pip
	$(BIN)/pip install --quiet -e '.[dev]'
	touch $(STAMP)

demo: $(STAMP)
	MUJOCO_GL=egl $(BIN)/python -m tactgp.demo $(ARGS)

lint: $(STAMP)
	$(BIN)/ruff check tactgp tests scripts

test: $(STAMP) lint
	MUJOCO_GL=egl $(BIN)/python -m pytest $(ARGS)

bench: $(STAMP)
	$(BIN)/python scripts/bench_core.py

report: $(STAMP)
	MUJOCO_GL=egl $(BIN)/python scripts/report.py

clean:
	rm -rf $(VENV) .pytest_cache
