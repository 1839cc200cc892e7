# The front door: `make train` and `make test` set up what is missing, then run.
VENV ?= .venv
PY := $(VENV)/bin/python
export MUJOCO_GL ?= egl

.PHONY: setup train test bench docs clean
setup:
	@bash scripts/setup.sh

# the main job on a small default: Hopper, R-EA, paper's noise, a 2.5 M-step budget (the
# smallest at which seeds 0-2 all clear a best post-evaluation of 1000: docs/tutorials/first-run.md)
train: setup
	$(PY) -m mjvar.train es.max_steps=2500000 $(ARGS)

test: setup
	$(PY) -m pytest $(ARGS)

bench: setup
	$(PY) -m mjvar.bench $(ARGS)

# the documentation site into site/, strict: a broken link, anchor, include or API reference fails
# (NO_MKDOCS_2_WARNING: Material's banner about its end of life, printed on every build)
docs: setup
	NO_MKDOCS_2_WARNING=1 $(VENV)/bin/mkdocs build --strict

clean:
	rm -rf outputs multirun .pytest_cache site
