#!/usr/bin/env bash
# Set up .venv and re-do the paper's study: `tools/reproduce.sh [OUT_DIR]` (default: results/).
set -euo pipefail
cd "$(dirname "$0")/.."
tools/setup-venv.sh
exec .venv/bin/tiltquad reproduce --out "${1:-results}"
