# Two commands do all the set-up on a fresh machine (Python 3.11, Debian with libegl1 and
# libgl1-mesa-dri): `make render` and `make test`. Each creates .venv when it is missing.
PYTHON ?= python3
VENV   ?= .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed-$(shell cksum < pyproject.toml | cut -d' ' -f1)
SCENES ?= scenes/*.json
OUT    ?= out

.PHONY: render test lint bench clean

$(STAMP):
	rm -f $(VENV)/.installed-*
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --disable-pip-version-check -e '.[test]'
	touch $@

render: $(STAMP)
	$(BIN)/batchrender --out $(OUT) $(SCENES)

lint: $(STAMP)
	$(BIN)/ruff check .
	$(BIN)/mypy
	$(BIN)/lint-imports

test: lint
	$(BIN)/python -m pytest -q

# the benchmarks' extras (pyproject's `bench` group: the PNG encoders, matplotlib) in the same
# venv, behind a stamp of their own so `make test` does not install them
BENCH_STAMP := $(VENV)/.installed-bench-$(shell cksum < pyproject.toml | cut -d' ' -f1)

$(BENCH_STAMP): $(STAMP)
	$(BIN)/python -m pip install --quiet --disable-pip-version-check -e '.[test,bench]'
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

clean:
	rm -rf $(VENV) $(OUT) .pytest_cache .mypy_cache .ruff_cache
