<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>toc_ros</name>
  <version>0.1.0</version>
  <description>Time-optimal control of robot arms along specified paths: phase-plane planner,
    trajectory preshaping, 1 kHz PD control and a direct-drive motor/driver/arm plant
    (after Shiller, Chang and Wong, 1996).</description>
  <maintainer email="dev@toc-ros.local">toc_ros developers</maintainer>
  <license>Apache-2.0</license>

  <!-- every package toc_ros imports; versions pinned in requirements.txt -->
  <exec_depend>rclpy</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>trajectory_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <!-- compiled plant kernels (toc_ros/core/plant); pinned numba==0.68.0 with llvmlite==0.50.0 -->
  <exec_depend>python3-numba</exec_depend>
  <!-- pip-only (no rosdep key; installed from requirements.txt by scripts/setup_venv.sh):
       toppra (the planner's second method), mcap (the recorder's MCAP writer);
       tests: mcap-ros2-support, hypothesis -->

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
