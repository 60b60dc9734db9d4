# pushmpc — the two commands of the quick start, and a few more.
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
OUT    ?= runs/reproduce

.PHONY: reproduce test test-long lint docs bench mutation mutation-fresh mutation-sweep clean ros-deps ros-test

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

$(VENV)/.installed-docs: $(VENV)/.installed
	$(BIN)/python -m pip install --quiet -e '.[docs]'
	touch $@

$(VENV)/.installed-bench: $(VENV)/.installed
	$(BIN)/python -m pip install --quiet -e '.[bench]'
	touch $@

reproduce: $(VENV)/.installed
	$(BIN)/pushmpc reproduce --out $(OUT) --overwrite

# The default suite on every core (pytest-xdist; TEST_JOBS=0 runs it in this one process).
TEST_JOBS ?= auto
test: $(VENV)/.installed-test
	$(BIN)/ruff check src tests benchmarks
	$(BIN)/python -m pytest -q -m "not ros" -n $(TEST_JOBS)

# The property-based tests on >= 5,000 examples each (scenario loader, CLI path handling).
test-long: $(VENV)/.installed-test
	PUSHMPC_HYPOTHESIS_LONG=1 $(BIN)/python -m pytest -q -m hypothesis_long

lint: $(VENV)/.installed-test
	$(BIN)/python -m pip install --quiet -e '.[dev]'
	$(BIN)/ruff check src tests benchmarks
	$(BIN)/mypy src/pushmpc

# The documentation site (docs/, mkdocs.yml) into site/; any warning is an error.
docs: $(VENV)/.installed-docs
	$(BIN)/mkdocs build --strict --site-dir site

bench: $(VENV)/.installed-bench
	OPENBLAS_NUM_THREADS=1 OMP_NUM_THREADS=1 $(BIN)/python benchmarks/bench_controller.py
	@if $(BIN)/python -c "import acados" 2>/dev/null; then \
		OPENBLAS_NUM_THREADS=1 OMP_NUM_THREADS=1 $(BIN)/python benchmarks/bench_vs_acados.py; \
	else echo "acados not installed (pip install -e '.[acados]'): skipping bench_vs_acados"; fi

# ROS 1 integration tests: Debian's ROS packages are built for /usr/bin/python3, so they run in
# a venv of that interpreter that sees its site-packages (README, "ROS, MCAP and Gymnasium").
ROS_VENV := .venv-ros
ROS_APT  := ros-core python3-rospy python3-geometry-msgs python3-nav-msgs python3-rosbag \
            ros-geometry-msgs ros-nav-msgs python3-std-msgs

ros-deps:
	apt-get update -qq
	DEBIAN_FRONTEND=noninteractive apt-get install -y --no-install-recommends $(ROS_APT)

$(ROS_VENV)/.installed: pyproject.toml
	@/usr/bin/python3 -c 'import sys; sys.exit(sys.version_info < (3, 11))' || \
	  { echo "ros-test: /usr/bin/python3 is older than 3.11"; exit 1; }
	/usr/bin/python3 -m venv --system-site-packages $(ROS_VENV)
	echo '*' > $(ROS_VENV)/.gitignore
	$(ROS_VENV)/bin/python -m pip install --quiet -e '.[test,mcap,gym]'
	touch $@

ros-test: $(ROS_VENV)/.installed
	@/usr/bin/python3 -c 'import rospy' 2>/dev/null || \
	  { echo "ros-test: rospy is missing; install it with: make ros-deps"; exit 1; }
	OPENBLAS_NUM_THREADS=1 $(ROS_VENV)/bin/python -m pytest -q -m ros tests/test_ros.py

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

# The same beyond the core: the sweep modules and pushmpc.uncertainty, in a copy of the tree
# under build/mutation-sweep/ (README, "Mutation testing"); FRESH=1 starts from scratch.
mutation-sweep: $(VENV)/.installed-mutation
	MUJOCO_GL=egl $(BIN)/python tests/mutation_scope.py sweep --min-score 85 $(if $(FRESH),--fresh)

clean:
	rm -rf $(VENV) $(ROS_VENV) runs build site *.egg-info src/*.egg-info mutants
