# The front door: `make train` and `make test` set up what is missing, then run.
VENV ?= .venv
PY := $(VENV)/bin/python
export MUJOCO_GL ?= egl

.PHONY: setup train test bench clean
setup:
	@bash scripts/setup.sh

# the main job on a small default: Hopper, R-EA, paper's noise, a 1 M-step budget
train: setup
	$(PY) -m mjvar.train es.max_steps=1000000 $(ARGS)

test: setup
	$(PY) -m pytest $(ARGS)

bench: setup
	$(PY) -m mjvar.bench $(ARGS)

clean:
	rm -rf outputs multirun .pytest_cache
