#!/usr/bin/env bash
# Command (1) of the README, the main job: set up .venv, run the full ROS 2 node graph on the
# default path in lock-step simulation (scripts/launch.sh) and print the results.
# Options are passed to launch.sh (--mode, --torque-limit, --plant, --real-time, --out, --summary).
set -euo pipefail
repo=$(cd "$(dirname "$0")/.." && pwd)
bash "$repo/scripts/launch.sh" "$@"
echo
echo "The paper's whole experiment set, as a report with figures:"
echo "  source .venv/bin/activate && export AMENT_PREFIX_PATH=\$VIRTUAL_ENV"
echo "  toc-ros experiments --out out/experiments"
