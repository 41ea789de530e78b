"""The walking loop: the node's work without ROS (settings, the engine a parameter change
rebuilds, plan handover, the tick on its time axis and what it takes and gives, the per-tick
record and its statistics).

It imports the core only, never rclpy or a message package (enforced by a test); the ROS
adapters in ``lmpc_walking_ros.ros`` convert messages and call it.
"""
