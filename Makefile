# pushmpc — the two commands of the quick start, and a few more.
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
OUT    ?= runs/reproduce

.PHONY: reproduce test test-long lint bench clean

$(BIN)/python:
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip

$(VENV)/.installed: $(BIN)/python pyproject.toml
	$(BIN)/python -m pip install --quiet -e .
	touch $@

$(VENV)/.installed-test: $(VENV)/.installed
	$(BIN)/python -m pip install --quiet -e '.[test]'
	touch $@

$(VENV)/.installed-bench: $(VENV)/.installed
	$(BIN)/python -m pip install --quiet -e '.[bench]'
	touch $@

reproduce: $(VENV)/.installed
	$(BIN)/pushmpc reproduce --out $(OUT) --overwrite

test: $(VENV)/.installed-test
	$(BIN)/ruff check src tests benchmarks
	$(BIN)/python -m pytest -q

# The property-based tests on >= 5,000 examples each (scenario loader, CLI path handling).
test-long: $(VENV)/.installed-test
	PUSHMPC_HYPOTHESIS_LONG=1 $(BIN)/python -m pytest -q -m hypothesis_long

lint: $(VENV)/.installed-test
	$(BIN)/python -m pip install --quiet -e '.[dev]'
	$(BIN)/ruff check src tests benchmarks
	$(BIN)/mypy src/pushmpc

bench: $(VENV)/.installed-bench
	OPENBLAS_NUM_THREADS=1 OMP_NUM_THREADS=1 $(BIN)/python benchmarks/bench_controller.py

clean:
	rm -rf $(VENV) runs build *.egg-info src/*.egg-info
