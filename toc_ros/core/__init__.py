"""Pure core of toc_ros: numpy/scipy only, no rclpy, no message types, no matplotlib."""
