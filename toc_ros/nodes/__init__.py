"""ROS 2 nodes of toc_ros: planner, preshaper, controller, plant and evaluator.

Each `<name>_node.py` holds one `Node` subclass and a tiny `main()`; the nodes only convert
messages to arrays and back and call the core (`toc_ros.core`). Shared node plumbing:
`convert` (messages <-> arrays, validation), `params` (ROS parameters from the config
metadata), `runtime` (main(), the executor thread, waiting on a hot topic directly).
"""
