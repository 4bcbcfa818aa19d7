#!/usr/bin/env bash
# Create .venv/ in the repo root and install the project with its test and cluster (ray) extras (pinned in
# pyproject.toml).
# pip (not uv) so that torch/torchvision come from the machine's local wheels. Idempotent.
set -euo pipefail
cd "$(dirname "$0")/.."
PY=${PYTHON:-python3}
if [ ! -x .venv/bin/python ]; then
  "$PY" -m venv .venv
fi
.venv/bin/python -m pip install --quiet --upgrade pip
.venv/bin/python -m pip install --quiet -e '.[test,cluster]'
