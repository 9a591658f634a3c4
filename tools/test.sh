#!/usr/bin/env bash
# Set up .venv with the test extras and run the whole test suite: `tools/test.sh [PYTEST_ARGS...]`.
# The report's browser test needs Debian's chromium and chromium-driver; they are installed here
# when missing and this runs as root with apt-get (as in CI); otherwise that one test says what to install.
set -euo pipefail
cd "$(dirname "$0")/.."
if ! command -v chromium >/dev/null || ! command -v chromedriver >/dev/null; then
  if [ "$(id -u)" = 0 ] && command -v apt-get >/dev/null; then
    echo "installing chromium and chromium-driver for the report's browser test" >&2
    apt-get update -qq >/dev/null
    DEBIAN_FRONTEND=noninteractive apt-get install -y -qq chromium chromium-driver >/dev/null
  fi
fi
tools/setup-venv.sh test
exec .venv/bin/python -m pytest -q "$@"
