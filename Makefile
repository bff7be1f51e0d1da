# The two commands of the README: `make demo` and `make test`.
# Each creates .venv (pinned by requirements.lock) when it is missing.
SHELL := /bin/bash
PY := .venv/bin/python
STAMP := .venv/.installed
export MUJOCO_GL ?= egl
export PYOPENGL_PLATFORM ?= egl
OUT ?= out

.PHONY: demo test test-fast lint bench evaluate benchmarks clean

$(STAMP): requirements.lock pyproject.toml scripts/bootstrap.sh
	bash scripts/bootstrap.sh

## demo: service + simulator on loopback; prints the table, writes $(OUT)/demo; then one short clutter round
demo: $(STAMP)
	$(PY) -m fuzzygrasp.simulator demo --trials 2 --report $(OUT)/demo
	$(PY) -m fuzzygrasp.simulator clutter --start-service --scene packed --objects builtin --per-round 3 --rounds 1 \
	  --report $(OUT)/demo/clutter

## test: the whole suite (slow tests included, as CI runs it)
test: $(STAMP)
	$(PY) -m pytest -q

test-fast: $(STAMP)
	$(PY) -m pytest -q -m "not slow"

## lint: ruff (lint + format check) and mypy, as CI runs them
lint: $(STAMP)
	bash scripts/lint.sh

bench: $(STAMP)
	$(PY) -m fuzzygrasp.service.tools.bench --json $(OUT)/bench.json

evaluate: $(STAMP)
	$(PY) -m fuzzygrasp.service.tools.evaluate cornell ../shared/data/cornell --json $(OUT)/cornell.json --overlays $(OUT)/cornell
	$(PY) -m fuzzygrasp.service.tools.evaluate jacquard ../shared/data/jacquard --json $(OUT)/jacquard.json --overlays $(OUT)/jacquard

## benchmarks: every benchmark into $(OUT)/, then docs/benchmarks.md from their JSON (~10 min)
benchmarks: $(STAMP)
	mkdir -p $(OUT)
	$(PY) -m fuzzygrasp.service.tools.bench --json $(OUT)/bench.json
	$(PY) -m fuzzygrasp.service.tools.evaluate cornell ../shared/data/cornell --json $(OUT)/cornell.json
	$(PY) -m fuzzygrasp.service.tools.evaluate jacquard ../shared/data/jacquard --json $(OUT)/jacquard.json
	$(PY) -m fuzzygrasp.service.tools.transport_bench --payloads background,kinect --json $(OUT)/transport.json
	$(PY) -m fuzzygrasp.deploy.scale_bench --duration 10 --json $(OUT)/scale.json
	$(PY) -m fuzzygrasp.service.tools.report $(OUT)/bench.json $(OUT)/cornell.json $(OUT)/jacquard.json \
	  $(OUT)/transport.json $(OUT)/scale.json --out docs/benchmarks.md

clean:
	rm -rf $(OUT) .pytest_cache .hypothesis .mypy_cache .mypy_farm .ruff_cache
