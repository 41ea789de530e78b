"""The ROS 2 adapters over the walking loop (``lmpc_walking_ros.loop``): the node, its
topic table, parameters, message conversions and diagnostics, and the helper nodes of the demo
and tests (simulated robot, plan publisher, bag recorder).

Only this sub-package (and the demo and benchmarks that use it) imports rclpy.
"""
