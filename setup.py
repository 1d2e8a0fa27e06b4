"""ament_python package set-up for toc_ros.

Besides the console scripts (installed on PATH by pip, or into lib/toc_ros by colcon through
setup.cfg), every node gets a small launcher in <prefix>/lib/toc_ros/, where `ros2 run`
looks for executables; the launchers are generated here and shipped as data files.
"""

import os
import stat
from glob import glob
from pathlib import Path

from setuptools import find_packages, setup

PACKAGE = "toc_ros"
HERE = Path(__file__).resolve().parent
NODES = sorted(p.stem[: -len("_node")] for p in (HERE / PACKAGE / "nodes").glob("*_node.py"))

LAUNCHER = """#!/bin/sh
# ros2 run launcher for the toc_ros {node} node: runs the console script toc-ros-{node}
here=$(dirname "$(readlink -f "$0")")
for exe in "$here/toc-ros-{node}" "$here/../../bin/toc-ros-{node}"; do
  [ -x "$exe" ] && exec "$exe" "$@"
done
echo "toc_ros: console script toc-ros-{node} not found beside $0 or in <prefix>/bin" >&2
exit 127
"""


def node_launchers():
    out_dir = HERE / "build" / "ros2_run"
    out_dir.mkdir(parents=True, exist_ok=True)
    files = []
    for node in NODES:
        path = out_dir / node
        path.write_text(LAUNCHER.format(node=node))
        path.chmod(path.stat().st_mode | stat.S_IXUSR | stat.S_IXGRP | stat.S_IXOTH)
        files.append(os.path.relpath(path, HERE))
    return files


setup(
    name=PACKAGE,
    version="0.1.0",
    packages=find_packages(exclude=["test", "test.*"]),
    data_files=[
        ("share/ament_index/resource_index/packages", [f"resource/{PACKAGE}"]),
        (f"share/{PACKAGE}", ["package.xml"]),
        (f"share/{PACKAGE}/config", sorted(glob("config/*.yaml"))),
        (f"lib/{PACKAGE}", node_launchers()),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    maintainer="toc_ros developers",
    maintainer_email="dev@toc-ros.local",
    description="Time-optimal control of robot arms along specified paths",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [f"toc-ros={PACKAGE}.cli.main:main"]
        + [f"toc-ros-{n}={PACKAGE}.nodes.{n}_node:main" for n in NODES],
    },
)
