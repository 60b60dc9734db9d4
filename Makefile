# pushmpc — the two commands of the quick start, and a few more.
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
OUT    ?= runs/reproduce

.PHONY: reproduce test lint bench mutation mutation-fresh clean

$(BIN)/python:
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip

$(VENV)/.installed: $(BIN)/python pyproject.toml
	$(BIN)/python -m pip install --quiet -e .
	touch $@

$(VENV)/.installed-test: $(VENV)/.installed
	$(BIN)/python -m pip install --quiet -e '.[test]'
	touch $@

$(VENV)/.installed-mutation: $(VENV)/.installed-test
	$(BIN)/python -m pip install --quiet -e '.[mutation]'
	touch $@

$(VENV)/.installed-bench: $(VENV)/.installed
	$(BIN)/python -m pip install --quiet -e '.[bench]'
	touch $@

reproduce: $(VENV)/.installed
	$(BIN)/pushmpc reproduce --out $(OUT)

test: $(VENV)/.installed-test
	$(BIN)/ruff check src tests benchmarks
	$(BIN)/python -m pytest -q

lint: $(VENV)/.installed-test
	$(BIN)/python -m pip install --quiet -e '.[dev]'
	$(BIN)/ruff check src tests benchmarks
	$(BIN)/mypy src/pushmpc

bench: $(VENV)/.installed-bench
	OPENBLAS_NUM_THREADS=1 OMP_NUM_THREADS=1 $(BIN)/python benchmarks/bench_controller.py

# Mutation testing (README, "Mutation testing"); not part of `make test`. mutmut keeps its
# results in mutants/ and re-tests only what changed since the last run; mutation-fresh
# starts from scratch (the figures in the README are from a fresh run).
mutation: $(VENV)/.installed-mutation
	OPENBLAS_NUM_THREADS=1 OMP_NUM_THREADS=1 MUJOCO_GL=egl $(BIN)/mutmut run --max-children 2
	$(BIN)/python tests/mutation_classes.py; classes=$$?; \
	$(BIN)/python tests/mutation_report.py --markdown mutants/report.md; report=$$?; \
	exit $$((classes || report))

mutation-fresh:
	rm -rf mutants
	$(MAKE) mutation

clean:
	rm -rf $(VENV) runs build *.egg-info src/*.egg-info mutants
