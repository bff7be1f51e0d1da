# The two commands of the README: `make demo` and `make test`.
# Each creates .venv (pinned by requirements.lock) when it is missing.
SHELL := /bin/bash
PY := .venv/bin/python
STAMP := .venv/.installed
export MUJOCO_GL ?= egl
export PYOPENGL_PLATFORM ?= egl
OUT ?= out

.PHONY: demo test test-fast bench evaluate lint clean

$(STAMP): requirements.lock pyproject.toml scripts/bootstrap.sh
	bash scripts/bootstrap.sh

## demo: service + simulator on loopback; prints the table, writes $(OUT)/demo
demo: $(STAMP)
	$(PY) -m fuzzygrasp.simulator demo --trials 2 --report $(OUT)/demo

## test: the whole suite (slow tests included, as CI runs it)
test: $(STAMP)
	$(PY) -m pytest -q

test-fast: $(STAMP)
	$(PY) -m pytest -q -m "not slow"

bench: $(STAMP)
	$(PY) -m fuzzygrasp.service.tools.bench --json $(OUT)/bench.json

evaluate: $(STAMP)
	$(PY) -m fuzzygrasp.service.tools.evaluate cornell ../shared/data/cornell --json $(OUT)/cornell.json --overlays $(OUT)/cornell
	$(PY) -m fuzzygrasp.service.tools.evaluate jacquard ../shared/data/jacquard --json $(OUT)/jacquard.json --overlays $(OUT)/jacquard

clean:
	rm -rf $(OUT) .pytest_cache .hypothesis
