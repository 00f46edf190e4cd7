# crossdet: the two sacred commands are `make demo` and `make test`.
PY ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
export PYOPENGL_PLATFORM ?= egl
DATA ?= ../shared/data/cmu-mbzirc-dev

.PHONY: demo test test-slow bench venv clean

$(BIN)/python:
	$(PY) -m venv $(VENV)
	$(BIN)/python -m pip install -q --upgrade pip

$(STAMP): pyproject.toml $(wildcard fisheye/*.pyx fisheye/*.pxd crossdet/detector/*.pyx crossdet/detector/*.pxd crossdet/detector/verify/*.pyx) | $(BIN)/python
	$(BIN)/python -m pip install -q -e '.[render,dev,eval,dask,fly]'
	touch $(STAMP)

venv: $(STAMP)

demo: $(STAMP)
	$(BIN)/python -m crossdet.demo --data $(DATA)

test: $(STAMP)
	$(BIN)/python -m pytest -q --durations=15 -m "not slow"

test-slow: $(STAMP)  # what make test leaves out: 100 frames of every spec through 1 and 2 workers (about 20 min on 2 cores)
	$(BIN)/python -m pytest -q -m slow tests

bench: $(STAMP)
	mkdir -p benchmarks/results
	$(BIN)/python -m pytest -q benchmarks --benchmark-only --benchmark-json=benchmarks/results/latest.json

clean:
	rm -rf $(VENV) build *.egg-info
