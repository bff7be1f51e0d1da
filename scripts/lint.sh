#!/usr/bin/env bash
# `make lint`: ruff (lint + format check) over the tree, mypy over the four packages.
# mypy cannot see the editable install's import hook (fuzzygrasp.* -> client/, service/, ...), so it
# reads them through a tree of links in .mypy_farm/ (ignored by git), built here each time.
set -euo pipefail
cd "$(dirname "$0")/.."
PY=${PY:-.venv/bin/python}
DIRS=(client service simulator deploy tests scripts)
"$PY" -m ruff check "${DIRS[@]}"
"$PY" -m ruff format --check "${DIRS[@]}"
farm=.mypy_farm/fuzzygrasp
mkdir -p "$farm"
for p in client service simulator deploy; do ln -sfn "../../$p" "$farm/$p"; done
cd .mypy_farm
"../$PY" -m mypy --config-file ../pyproject.toml -p fuzzygrasp.client -p fuzzygrasp.service -p fuzzygrasp.simulator \
  -p fuzzygrasp.deploy
