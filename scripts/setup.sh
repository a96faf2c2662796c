#!/usr/bin/env bash
# Create or reuse .venv, install the project (and, with --test, what the tests need), build the
# web client. Idempotent: a second run only checks what is there.
set -euo pipefail
cd "$(dirname "$0")/.."
WITH_TEST=0
[[ "${1:-}" == "--test" ]] && WITH_TEST=1

PY=${PYTHON:-python3}
if [[ ! -x .venv/bin/python ]]; then
  echo "==> creating .venv"
  "$PY" -m venv .venv
  .venv/bin/pip install -q --upgrade pip
fi
VPIP=".venv/bin/pip"
# torch first, pinned, so pip never pulls a multi-GB CUDA build; pyproject states a range.
if ! .venv/bin/python -c "import torch" 2>/dev/null; then
  echo "==> installing torch==2.13.0 (CPU build)"
  $VPIP install -q "torch==2.13.0"
fi
STAMP=".venv/.robobarista-installed"
EXTRAS=""
[[ $WITH_TEST == 1 ]] && EXTRAS="[test]"
WANT="$(sha256sum pyproject.toml | cut -c1-16)$EXTRAS"
if [[ ! -f $STAMP ]] || ! grep -qxF "$WANT" "$STAMP"; then
  echo "==> installing robobarista$EXTRAS"
  $VPIP install -q -e ".$EXTRAS"
  echo "$WANT" > "$STAMP"
fi

if [[ -f webclient/package.json ]]; then
  if [[ ! -d webclient/node_modules ]] || [[ webclient/package-lock.json -nt webclient/node_modules/.package-lock.json ]]; then
    echo "==> installing web client packages"
    (cd webclient && npm ci --no-audit --no-fund --loglevel=error)
  fi
  if [[ ! -f webclient/dist/index.html ]] || [[ -n "$(find webclient/src webclient/index.html webclient/package.json -newer webclient/dist/index.html 2>/dev/null | head -1)" ]]; then
    echo "==> building web client"
    (cd webclient && npm run --silent build)
  fi
fi
