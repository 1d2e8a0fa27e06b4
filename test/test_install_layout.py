"""The installed layout that `ros2 run toc_ros <node>` needs, checked through ament_index_python.

Runs against the prefix the README's set-up installs into (.venv); AMENT_PREFIX_PATH must
point there (scripts/test.sh sets it).
"""

import os
import subprocess
from pathlib import Path

from ament_index_python.packages import get_package_prefix, get_package_share_directory

import toc_ros

NODES = sorted(p.stem[: -len("_node")]
               for p in (Path(toc_ros.__file__).parent / "nodes").glob("*_node.py"))


def test_package_is_registered_in_the_ament_index():
    prefix = Path(get_package_prefix("toc_ros"))
    assert (prefix / "share/ament_index/resource_index/packages/toc_ros").is_file()
    share = Path(get_package_share_directory("toc_ros"))
    assert (share / "package.xml").is_file()
    assert (share / "config" / "dda.yaml").is_file()


def test_every_node_has_a_ros2_run_executable():
    lib = Path(get_package_prefix("toc_ros")) / "lib" / "toc_ros"
    for node in NODES:
        exe = lib / node
        assert exe.is_file() and os.access(exe, os.X_OK), f"{exe} missing or not executable"
        # the launcher resolves to the console script toc-ros-<node>
        target = subprocess.run(["sh", "-c", f'grep -c "toc-ros-{node}" "{exe}"'], capture_output=True,
                                text=True).stdout.strip()
        assert int(target) >= 1
        assert (lib.parent.parent / "bin" / f"toc-ros-{node}").is_file()


def test_cli_console_script_runs():
    prefix = Path(get_package_prefix("toc_ros"))
    out = subprocess.run([str(prefix / "bin" / "toc-ros"), "--version"], capture_output=True, text=True,
                         timeout=60)
    assert out.returncode == 0 and toc_ros.__version__ in out.stdout
