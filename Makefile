# Two entry points for a fresh machine: `make run` (main job) and `make test`.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: run test venv clean

# pip would byte-compile the 6400 installed modules one by one (about 30 of the 50 s a fresh
# venv took); compileall does it on every core.
$(STAMP): requirements.txt pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/pip install --quiet --upgrade pip
	$(BIN)/pip install --quiet --no-compile -r requirements.txt
	$(BIN)/pip install --quiet --no-deps -e .
	$(BIN)/python -m compileall -q -j 0 $(VENV)/lib
	touch $(STAMP)

venv: $(STAMP)

# Each run and test first compiles the sources that changed (0.05 s when none did). Where
# PYTHONDONTWRITEBYTECODE is set, as on this project's machine, no process would write its
# .pyc, and each of a run's processes (a processes-mode run starts 8 to 26) would compile
# hhel again: about 0.1 s of CPU each (0.47 -> 0.36 s to import the orchestrator).
COMPILE := $(BIN)/python -m compileall -q $(wildcard hhel_*)

run: $(STAMP)
	$(COMPILE)
	$(BIN)/python -m hhel_bringup.compare --scenario paper --stacks smes-ablf dac --out runs/paper --force

test: $(STAMP)
	$(COMPILE)
	$(BIN)/ruff check .
	$(BIN)/lint-imports
	$(BIN)/python -m pytest -n 2 --dist loadgroup -m 'not wall_clock'
	$(BIN)/python -m pytest -m wall_clock

clean:
	rm -rf $(VENV) runs
