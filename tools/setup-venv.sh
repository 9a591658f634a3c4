#!/usr/bin/env bash
# Create .venv (Python 3.11+) and install tiltquad into it with the given extras, e.g. `tools/setup-venv.sh test`.
set -euo pipefail
cd "$(dirname "$0")/.."
PY=${PYTHON:-python3}
if ! "$PY" -c 'import sys; sys.exit(sys.version_info < (3, 11))' 2>/dev/null; then
  echo "error: tiltquad needs Python 3.11 or newer; '$PY' is $("$PY" --version 2>&1). Set PYTHON=/path/to/python3.11." >&2
  exit 2
fi
if [ ! -x .venv/bin/python ]; then
  "$PY" -m venv .venv
fi
extras=${1:-}
spec="."
[ -n "$extras" ] && spec=".[$extras]"
# uv (from PyPI) installs the same packages as pip, downloading them side by side: about 12 s for the test
# extras on a fresh 2-core machine against 70 s with pip. Where uv cannot be had or fails, pip does it.
pipq=(.venv/bin/python -m pip install --quiet --disable-pip-version-check)
if [ -z "${TILTQUAD_NO_UV:-}" ] && "${pipq[@]}" uv >/dev/null 2>&1 \
   && .venv/bin/python -m uv pip install --quiet --python .venv/bin/python -e "$spec"; then
  exit 0
fi
"${pipq[@]}" --upgrade pip >/dev/null
"${pipq[@]}" -e "$spec"
