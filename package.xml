<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>lmpc_walking_ros</name>
  <version>0.1.0</version>
  <description>
    Online walking pattern generation for humanoid robots with linear model predictive
    control (Dimitrov, Wieber, Ferreau, Diehl, ICRA 2008): a jerk-controlled linear inverted
    pendulum, a receding-horizon QP keeping the ZMP inside the support polygon, solved with
    proxsuite or a hot-started primal active-set method.
  </description>
  <maintainer email="maintainers@users.noreply.lmpcwalkingros.example">lmpc_walking_ros maintainers</maintainer>
  <license>BSD-3-Clause</license>

  <buildtool_depend>ament_python</buildtool_depend>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>nav_msgs</exec_depend>
  <exec_depend>trajectory_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>visualization_msgs</exec_depend>
  <exec_depend>lifecycle_msgs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>proxsuite</exec_depend>
  <!-- the demos' MCAP bags (ros/bag.py) -->
  <exec_depend>python3-rosbags-pip</exec_depend>
  <!-- the launch files (share/lmpc_walking_ros/launch); rviz2 (simulation.launch.py
       rviz:=true) is optional and not declared -->
  <exec_depend>launch</exec_depend>
  <exec_depend>launch_ros</exec_depend>
  <!-- quadprog: the recovery QP (core/recovery.py) and the `solver: quadprog` backend; the
       optional daqp backend has no rosdep key: pip install daqp==0.11.0 (docs/interface.md,
       Packaging) -->
  <exec_depend>quadprog-pip</exec_depend>
  <exec_depend>python3-threadpoolctl</exec_depend>

  <test_depend>python3-pytest</test_depend>
  <test_depend>python3-hypothesis</test_depend>
  <test_depend>ament_flake8</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
