#!/usr/bin/env bash
# Command (2) of the README: set up .venv, then run ruff and the whole test suite.
set -euo pipefail
repo=$(cd "$(dirname "$0")/.." && pwd)
source "$repo/scripts/setup_venv.sh"
cd "$repo"
ruff check .
python -m pytest "$@"
