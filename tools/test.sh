#!/usr/bin/env bash
# Set up .venv with the test extras and run the tests: `tools/test.sh [--full] [PYTEST_ARGS...]`.
# By default every test but those marked slow (the realistic set, and the README's commands and the
# wheel in fresh clones and venvs: minutes each), on two worker processes, after compiling the
# compiled code the tests share once (tools/warm_compile.py); --full runs the slow ones too.
# The report's browser test needs Debian's chromium and chromium-driver; they are installed here
# when missing and this runs as root with apt-get (as in CI); otherwise that one test says what to install.
set -euo pipefail
cd "$(dirname "$0")/.."
select=(-m "not slow")
if [ "${1:-}" = "--full" ]; then
  shift
  select=()
fi
if ! command -v chromium >/dev/null || ! command -v chromedriver >/dev/null; then
  if [ "$(id -u)" = 0 ] && command -v apt-get >/dev/null; then
    echo "installing chromium and chromium-driver for the report's browser test" >&2
    apt-get update -qq >/dev/null
    DEBIAN_FRONTEND=noninteractive apt-get install -y -qq chromium chromium-driver >/dev/null
  fi
fi
if [ -z "${TILTQUAD_PREPARED:-}" ]; then  # (.ci/run sets it: it has just done both, beside its browser install)
  tools/setup-venv.sh test
  .venv/bin/python tools/warm_compile.py
fi
exec .venv/bin/python -m pytest -q -n 2 --dist loadgroup "${select[@]}" "$@"
