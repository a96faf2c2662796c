#!/usr/bin/env bash
# README command two: install what the tests need (Python test extras, Debian Chromium, npm
# packages), then run the web client's unit tests and the whole pytest suite, on SQLite and on
# PostgreSQL (ROBOBARISTA_TEST_POSTGRES_URL, default the local `test` database).
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh --test
if ! command -v chromium >/dev/null 2>&1; then
  echo "==> installing Debian chromium for browser tests"
  if [[ $(id -u) == 0 ]]; then apt-get update -qq && apt-get install -y -qq chromium >/dev/null
  else sudo apt-get update -qq && sudo apt-get install -y -qq chromium >/dev/null; fi
fi
export ROBOBARISTA_TEST_POSTGRES_URL=${ROBOBARISTA_TEST_POSTGRES_URL:-postgresql+psycopg://postgres@127.0.0.1:5432/test}
if [[ -f webclient/package.json ]]; then
  echo "==> web client unit tests (vitest)"
  (cd webclient && npx vitest run --reporter=dot)
fi
echo "==> lint and types (ruff, mypy)"
.venv/bin/ruff check .
.venv/bin/ruff format --check . >/dev/null
.venv/bin/mypy app ml
echo "==> pytest"
set +e
.venv/bin/python -m pytest "$@"
rc=$?
set -e
# pytest's exit 5 (no tests collected) is passed on as a failure: a run that tests nothing
# must not look green.
[[ $rc == 5 ]] && echo "pytest collected no tests" >&2
exit $rc
