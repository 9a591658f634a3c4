#!/usr/bin/env bash
# Set up .venv and re-do the paper's study: `tools/reproduce.sh [OUT_DIR]` (default: results/).
set -euo pipefail
cd "$(dirname "$0")/.."
tools/setup-venv.sh all   # the campaign, video and gym extras too: every command the README shows works after this
exec .venv/bin/tiltquad reproduce --out "${1:-results}"
