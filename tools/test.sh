#!/usr/bin/env bash
# Set up .venv with the test extras and run the whole test suite: `tools/test.sh [PYTEST_ARGS...]`.
set -euo pipefail
cd "$(dirname "$0")/.."
tools/setup-venv.sh test
exec .venv/bin/python -m pytest -q "$@"
