#!/usr/bin/env bash
# Create .venv and install the project with every extra. Idempotent: skips the install when
# pyproject.toml has not changed since the last successful run.
# torch is installed first and pinned (torch==2.13.0, a CPU build available here); a looser spec
# would pull a CUDA build of several GB.
set -euo pipefail
cd "$(dirname "$0")/.."
PYTHON=${PYTHON:-python3}
if [ ! -x .venv/bin/python ]; then
  echo "[setup] creating .venv with $($PYTHON --version)"
  "$PYTHON" -m venv .venv
fi
stamp=.venv/.setup-stamp
want=$(sha256sum pyproject.toml scripts/setup.sh | sha256sum | cut -d' ' -f1)
if [ -f "$stamp" ] && [ "$(cat "$stamp")" = "$want" ]; then
  echo "[setup] .venv is up to date"
  exit 0
fi
echo "[setup] installing torch==2.13.0 (CPU) ..."
.venv/bin/python -m pip install --quiet --disable-pip-version-check torch==2.13.0
echo "[setup] installing overtake_env with all extras ..."
.venv/bin/python -m pip install --quiet --disable-pip-version-check -e ".[all]"
echo "$want" > "$stamp"
echo "[setup] done"
