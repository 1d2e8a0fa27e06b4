"""A two-joint serial arm (a hanging planar 2R) as URDF text, with every limit given, for the tests
of serial arms, of serial-arm configs and of `toc-ros plan --urdf`; its parameters for the
textbook dynamics."""

L1, LC1, LC2 = 0.5, 0.3, 0.25  # m: link 1's length, the centres of mass along the links
M1, M2 = 2.0, 1.5  # kg
I1, I2 = 0.04, 0.03  # kg m², about the centre of mass, around the joint axis (y)

ARM2 = f"""<?xml version="1.0"?>
<robot name="arm2">
  <link name="base"/>
  <link name="link1"><inertial><origin xyz="0 0 -{LC1}"/><mass value="{M1}"/>
    <inertia ixx="0.01" ixy="0" ixz="0" iyy="{I1}" iyz="0" izz="0.01"/></inertial></link>
  <link name="link2"><inertial><origin xyz="0 0 -{LC2}"/><mass value="{M2}"/>
    <inertia ixx="0.01" ixy="0" ixz="0" iyy="{I2}" iyz="0" izz="0.01"/></inertial></link>
  <joint name="shoulder" type="revolute"><parent link="base"/><child link="link1"/>
    <axis xyz="0 1 0"/><limit lower="-3" upper="2" effort="40" velocity="5"/></joint>
  <joint name="elbow" type="revolute"><parent link="link1"/><child link="link2"/>
    <origin xyz="0 0 -{L1}"/><axis xyz="0 1 0"/>
    <limit lower="-2.5" upper="1.5" effort="20" velocity="6"/></joint>
</robot>
"""
