#!/usr/bin/env bash
# Create .venv in the repo root when missing, install the pinned dependencies and the project,
# and export AMENT_PREFIX_PATH. Sourced by scripts/demo.sh and scripts/test.sh.
set -euo pipefail
repo=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
venv="$repo/.venv"
python=${PYTHON:-$(command -v python3.11 || command -v python3)}
if [ ! -x "$venv/bin/python" ]; then
  echo "[setup] creating $venv with $python" >&2
  "$python" -m venv "$venv"
fi
stamp="$venv/.requirements.sha"
want=$(sha256sum "$repo/requirements.txt" | cut -d' ' -f1)
if [ "$(cat "$stamp" 2>/dev/null)" != "$want" ]; then
  echo "[setup] installing pinned dependencies (about 30 s)" >&2
  "$venv/bin/pip" install -q --disable-pip-version-check pip==26.3 setuptools==84.2.1 wheel==0.48.0
  "$venv/bin/pip" install -q --disable-pip-version-check -r "$repo/requirements.txt"
  echo "$want" > "$stamp"
fi
# the package is installed again only when its sources changed: the stamp is a hash of every
# file that goes into the install (the package, its config, setup.py and package.xml)
pkg_stamp="$venv/.toc_ros.sha"
pkg_want=$(cd "$repo" && find toc_ros config setup.py setup.cfg package.xml -type f \
             -not -path '*/__pycache__/*' -not -name '*.pyc' | LC_ALL=C sort \
           | xargs -d '\n' sha256sum | sha256sum | cut -d' ' -f1)
if [ "$(cat "$pkg_stamp" 2>/dev/null)" != "$pkg_want" ] || [ ! -x "$venv/bin/toc-ros-plant" ]; then
  echo "[setup] installing toc_ros into $venv" >&2
  rm -f "$pkg_stamp"
  (cd "$repo" && "$venv/bin/pip" install -q --disable-pip-version-check --no-deps \
     --no-build-isolation --force-reinstall . >/dev/null)
  rm -rf "$repo/build" "$repo"/*.egg-info
  # the numba kernels (plant, planner) compile into the installed package's cache once, here, so that
  # the nodes start in seconds (run from / so that the installed package is the one imported)
  echo "[setup] compiling the plant's and the planner's kernels (numba cache, about 20 s once per install)" >&2
  (cd / && "$venv/bin/python" -c "from toc_ros.core.model.model import load_model
from toc_ros.core.plant.plant import Plant
from toc_ros.core.planner import plan
m = load_model(); p = Plant(m); p.reset(m.path.joint([0.0])[0]); p.step((0.0, 0.0)); plan(m)")
  echo "$pkg_want" > "$pkg_stamp"
else
  echo "[setup] toc_ros in $venv is current" >&2
fi
# The ROS wheels do not set this; ament_index_python and ros2 run need it.
export AMENT_PREFIX_PATH="$venv${AMENT_PREFIX_PATH:+:$AMENT_PREFIX_PATH}"
export PATH="$venv/bin:$PATH"
