"""The core imports with rclpy, ROS message packages and matplotlib unavailable."""

import subprocess
import sys
from pathlib import Path

import toc_ros.core

BLOCKER = r"""
import importlib.abc, pkgutil, sys
BLOCKED = ("rclpy", "rosidl", "trajectory_msgs", "sensor_msgs", "std_msgs", "rosgraph_msgs",
           "diagnostic_msgs", "matplotlib", "ament_index_python", "toppra", "pinocchio")

class Block(importlib.abc.MetaPathFinder):
    def find_spec(self, name, path=None, target=None):
        if name.split(".")[0] in BLOCKED:
            raise ImportError(f"blocked import {name}")
        return None

sys.meta_path.insert(0, Block())
import toc_ros.core
names = [m.name for m in pkgutil.walk_packages(toc_ros.core.__path__, "toc_ros.core.")]
for name in names:
    __import__(name)
print(len(names))
"""


def test_every_core_module_imports_without_ros():
    # toppra and pinocchio are blocked too: the toppra back end and the URDF arm import them
    # lazily, when asked for.
    root = Path(toc_ros.core.__file__).resolve().parents[2]
    out = subprocess.run([sys.executable, "-c", BLOCKER], cwd=root, capture_output=True, text=True,
                         timeout=120)
    assert out.returncode == 0, out.stderr
    assert int(out.stdout.strip()) >= 7  # config, errors, arm, path, model, friction, trajectory, ...
