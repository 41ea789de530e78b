"""The walking loop: the node's work without ROS (settings, the engine a parameter change
rebuilds, the tick on its time axis: ``walking_loop``, and what it takes and gives: ``inout``;
plan intake and handover: ``intake``, ``handover``; the robot's state: ``state``; the safe
mode: ``safety``; the references, their points and feet: ``references``, ``points``; the
per-tick record and its statistics: ``record``, ``stats``; the real-time set-up:
``realtime``).

It imports the core only, never rclpy or a message package (enforced by a test); the ROS
adapters in ``lmpc_walking_ros.ros`` convert messages and call it.
"""
