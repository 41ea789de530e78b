"""The ROS 2 layer over the numerical core: conversions, parameters, diagnostics and nodes.

Only this sub-package (and the demo and benchmarks that use it) imports rclpy.
"""
