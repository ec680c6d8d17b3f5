# The two commands: `make demo` and `make test`. Both (re)create .venv from
# pyproject.toml first, so they work on a fresh clone with nothing installed.
PYTHON ?= python3
VENV   := .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.installed-stamp
# Numba's on-disk JIT cache lives inside the tree (ignored by git) so repeated
# runs skip compilation.
export NUMBA_CACHE_DIR ?= $(CURDIR)/.numba_cache
export MPLBACKEND ?= Agg

.PHONY: venv demo test test-slow bench validate reproduce lint clean

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -e '.[test]'
	touch $(STAMP)

venv: $(STAMP)

# End to end on bundled data: detect a fixture scan, simulate packings matched to
# its density, compare them; prints the path of the HTML report.
demo: $(STAMP)
	$(PY) -m workflows.demo_chain --out out/demo

test: $(STAMP)
	$(VENV)/bin/ruff check .
	$(VENV)/bin/lint-imports
	$(PY) -m pytest -m "not slow" -n 2 --nbmake tests notebooks/comparison.ipynb

test-slow: $(STAMP)
	$(PY) -m pytest -m slow

bench: $(STAMP)
	$(PY) -m pip install --quiet -e '.[test,bench]'
	$(PY) benchmarks/bench_voronoi.py
	$(PY) benchmarks/bench_engine.py
	$(PY) benchmarks/bench_detect.py
	$(PY) benchmarks/sweep_looks.py
	$(PY) benchmarks/bench_stats.py
	$(PY) benchmarks/bench_roundtrip.py

# Physics validation of the engine against analytic/reference results (issue 7):
# writes validation/REPORT.md and validation/figures/ (about 5 min on 2 cores).
validate: $(STAMP)
	$(PY) -m validation.report

# The paper reproduced (issue 15): every protocol at N = 1000, 10 runs, figures
# 1-6, the statement table, the compaction-law fits and the sensitivity study;
# writes reproduction/REPORT.md (about an hour on 2 cores; a rerun resumes and
# reuses finished runs in out/reproduce/). Options: REPRODUCE_ARGS="--scale paper
# --scheduler-address tcp://host:8786".
reproduce: $(STAMP)
	$(PY) -m reproduction $(REPRODUCE_ARGS)

lint: $(STAMP)
	$(VENV)/bin/ruff check .
	$(VENV)/bin/lint-imports

clean:
	rm -rf $(VENV) out .numba_cache .pytest_cache
