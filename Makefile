# Two commands do all the set-up on a fresh machine (Python 3.11, Debian with libegl1 and
# libgl1-mesa-dri): `make render` and `make test`. Each creates .venv when it is missing and
# installs exactly the versions in requirements/test.txt (hashes checked; `make lock`;
# docs/dependencies.md).
PYTHON ?= python3
VENV   ?= .venv
BIN    := $(VENV)/bin
LOCK   := requirements/test.txt
# uv installs the locks (pip took minutes over the same files) and compiles them; it comes
# itself from a lock of its own, installed by pip with hashes into a venv of its own
UV_VENV := .venv-uv
UV      := $(UV_VENV)/bin/uv
UV_LOCK := requirements/lock-tool.txt
UV_STAMP := $(UV_VENV)/.installed-$(shell cksum < $(UV_LOCK) | cut -d' ' -f1)
# the stamp's name changes with pyproject.toml and the lock: either edited, the venv is rebuilt
STAMP  := $(VENV)/.installed-$(shell cat pyproject.toml $(LOCK) | cksum | cut -d' ' -f1)
# what lint, test and render need first; `make test INSTALL=` runs on the venv as it is
# (.github/workflows/ranges.yml: the lowest and newest versions pyproject's ranges allow)
INSTALL ?= $(STAMP)
SCENES ?= scenes/*.json
OUT    ?= out

.PHONY: render test lint bench lock lock-upgrade clean

$(UV_STAMP):
	$(PYTHON) -m venv --clear $(UV_VENV)
	$(UV_VENV)/bin/python -m pip install --quiet --disable-pip-version-check \
	    --require-hashes -r $(UV_LOCK)
	touch $@

# the venv made exactly the lock (sync removes what it does not list), then batchrender
# itself with no dependencies and no build isolation: hatchling, its build backend, and
# editables come from the lock too
$(STAMP): | $(UV_STAMP)
	rm -f $(VENV)/.installed-*
	$(PYTHON) -m venv $(VENV)
	$(UV) pip sync --quiet --python $(BIN)/python --require-hashes $(LOCK)
	$(UV) pip install --quiet --python $(BIN)/python --no-deps --no-build-isolation -e .
	$(UV) pip check --quiet --python $(BIN)/python
	touch $@

render: $(INSTALL)
	$(BIN)/batchrender --out $(OUT) $(SCENES)

lint: $(INSTALL)
	$(BIN)/ruff check .
	$(BIN)/mypy
	$(BIN)/lint-imports
	$(BIN)/vulture

test: lint
	$(BIN)/python -m pytest -q

# the benchmarks' extras (pyproject's `bench` group: the PNG encoders, matplotlib) in the same
# venv from requirements/bench.txt (the test lock's versions plus those), behind a stamp of
# their own so `make test` does not install them
BENCH_LOCK  := requirements/bench.txt
BENCH_STAMP := $(VENV)/.installed-bench-$(shell cat pyproject.toml $(BENCH_LOCK) | cksum | cut -d' ' -f1)

$(BENCH_STAMP): $(STAMP)
	$(UV) pip install --quiet --python $(BIN)/python --require-hashes -r $(BENCH_LOCK)
	$(UV) pip check --quiet --python $(BIN)/python
	touch $@

# every benchmark once, with the options bench/README.md gives for `make bench`; tables on
# stdout, files under $(OUT)/bench. bench.throughput runs bench.memory and bench.levers in
# processes of their own, so those two are not run again here
bench: $(BENCH_STAMP)
	mkdir -p $(OUT)/bench
	$(BIN)/python -m bench.effects
	$(BIN)/python -m bench.hard_cases
	$(BIN)/python -m bench.exact_sphere
	$(BIN)/python -m bench.compile_check
	$(BIN)/python -m bench.driver_cache
	$(BIN)/python -m bench.encoders
	$(BIN)/python -m bench.accuracy --plot $(OUT)/bench/accuracy.png --json $(OUT)/bench/accuracy.json
	$(BIN)/python -m bench.grading
	$(BIN)/python -m bench.fit_trust
	$(BIN)/python -m bench.check_cost
	$(BIN)/python -m bench.check_trust --out $(OUT)/bench/check_trust
	$(BIN)/python -m bench.hostile --json $(OUT)/bench/hostile.json
	$(BIN)/python -m bench.throughput

# `make lock`: requirements/*.txt again from pyproject.toml, keeping every pin that still
# fits (after a dependency is added or a range changed); `make lock-upgrade`: every package
# at the newest version the ranges allow
COMPILE = $(UV) pip compile --quiet --universal --python-version 3.11 --generate-hashes \
          --custom-compile-command 'make lock' $(UPGRADE)

lock: $(UV_STAMP)
	$(COMPILE) pyproject.toml --extra test -o $(LOCK)
	$(COMPILE) pyproject.toml --extra test --extra bench -c $(LOCK) -o $(BENCH_LOCK)
	$(COMPILE) requirements/lock-tool.in -o $(UV_LOCK)

lock-upgrade:
	$(MAKE) lock UPGRADE=--upgrade

clean:
	rm -rf $(VENV) $(UV_VENV) $(OUT) .pytest_cache .mypy_cache .ruff_cache
