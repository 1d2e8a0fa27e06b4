#!/usr/bin/env bash
# Command (1) of the README, the main job: set up .venv, then run the default job and print it.
set -euo pipefail
repo=$(cd "$(dirname "$0")/.." && pwd)
source "$repo/scripts/setup_venv.sh"
cd "$repo"
toc-ros path
