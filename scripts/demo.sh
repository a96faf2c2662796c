#!/usr/bin/env bash
# README command one: set up, migrate, seed the demo dataset once, serve on 127.0.0.1:8000.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
export ROBOBARISTA_DATABASE_URL=${ROBOBARISTA_DATABASE_URL:-sqlite:///var/robobarista.sqlite3}
.venv/bin/robobarista db upgrade
.venv/bin/robobarista demo --if-empty
exec .venv/bin/robobarista serve --host "${HOST:-127.0.0.1}" --port "${PORT:-8000}"
