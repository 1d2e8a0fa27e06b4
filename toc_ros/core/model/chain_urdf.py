"""A 12-joint serial chain for scaling studies: two UR5 arms in series.

`write_double_ur5(file)` writes a URDF in which a second UR5 (links and joints prefixed
``b_``) is mounted rigidly on the tool flange (``tool0``) of a first one (prefixed ``a_``):
12 revolute joints with the UR5's kinematics, link masses, inertias and joint limits as
example-robot-data has them. Only the kinematic and inertial elements are kept (no visual or
collision meshes, no transmissions): the file is for dynamics, `SerialArm.from_urdf(file)`.

The second arm hangs its 17 kg (21 kg with its base link) on the first arm's flange, so the
first arm's shoulder and elbow need more than their 150 N m to hold many poses: a study on
this chain gives its own torque limits.
"""

from __future__ import annotations

import copy
import xml.etree.ElementTree as ET
from pathlib import Path

from .serial_arm import robot_urdf

KEEP_LINK_CHILDREN = ("inertial",)


def _prefixed_copy(root, prefix: str, skip_links=(), skip_joints=()):
    """The links and joints of `root` with every link and joint name prefixed."""
    out = []
    for el in root:
        if el.tag == "link" and el.get("name") not in skip_links:
            link = ET.Element("link", name=prefix + el.get("name"))
            for child in el:
                if child.tag in KEEP_LINK_CHILDREN:
                    link.append(copy.deepcopy(child))
            out.append(link)
        elif el.tag == "joint" and el.get("name") not in skip_joints:
            joint = copy.deepcopy(el)
            joint.set("name", prefix + el.get("name"))
            for tag in ("parent", "child"):
                ref = joint.find(tag)
                ref.set("link", prefix + ref.get("link"))
            out.append(joint)
    return out


def double_ur5_xml(source=None) -> str:
    """The URDF text of two UR5s in series (module docstring); `source` the UR5 URDF (default
    example-robot-data's)."""
    root = ET.parse(str(source or robot_urdf("ur5"))).getroot()
    if not any(el.tag == "link" and el.get("name") == "tool0" for el in root):
        raise ValueError(f"{source or 'ur5'}: no link 'tool0' to mount the second arm on")
    robot = ET.Element("robot", name="double_ur5")
    # the first arm keeps its fixed world joint; the second is mounted on a_tool0 instead
    robot.extend(_prefixed_copy(root, "a_"))
    robot.extend(_prefixed_copy(root, "b_", skip_links=("world",), skip_joints=("world_joint",)))
    mount = ET.SubElement(robot, "joint", name="a_tool0-b_base_link_fixed_joint", type="fixed")
    ET.SubElement(mount, "parent", link="a_tool0")
    ET.SubElement(mount, "child", link="b_base_link")
    ET.SubElement(mount, "origin", xyz="0 0 0", rpy="0 0 0")
    ET.indent(robot)
    return '<?xml version="1.0"?>\n' + ET.tostring(robot, encoding="unicode") + "\n"


def write_double_ur5(file, source=None) -> Path:
    """Write the 12-joint chain's URDF (module docstring) to `file`; return its path."""
    path = Path(file)
    path.write_text(double_ur5_xml(source))
    return path
