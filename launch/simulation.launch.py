"""A simulation bringup: the generator, the simulated robot, and a footstep source: the
default plan (planner:=default) or the velocity footstep planner (planner:=cmd_vel: drive it
with `ros2 topic pub /cmd_vel geometry_msgs/msg/Twist ...` or a teleop); RViz with the
package's configuration on rviz:=true (rviz2 is not a dependency of the package).

    ros2 launch lmpc_walking_ros simulation.launch.py [planner:=default|cmd_vel] \
        [params_file:=...] [namespace:=...] [use_sim_time:=false] [autostart:=true] \
        [rviz:=false]

Every node reads the same parameters file (T_s, T_d, the LIP, the frames).
"""

from ament_index_python.packages import PackageNotFoundError, get_package_share_directory
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, IncludeLaunchDescription, LogInfo, OpaqueFunction
from launch.conditions import IfCondition
from launch.launch_description_sources import PythonLaunchDescriptionSource
from launch.substitutions import EqualsSubstitution, LaunchConfiguration, PathJoinSubstitution
from launch_ros.actions import Node
from launch_ros.descriptions import ParameterValue
from launch_ros.substitutions import FindPackageShare

PACKAGE = 'lmpc_walking_ros'


def generate_launch_description() -> LaunchDescription:
    share = FindPackageShare(PACKAGE)
    params_file = LaunchConfiguration('params_file')
    namespace = LaunchConfiguration('namespace')
    planner = LaunchConfiguration('planner')
    sim_time = {'use_sim_time': ParameterValue(LaunchConfiguration('use_sim_time'),
                                               value_type=bool)}

    def node(executable: str, **kwargs) -> Node:
        return Node(package=PACKAGE, executable=executable, namespace=namespace,
                    output='screen', parameters=[params_file, sim_time], **kwargs)

    return LaunchDescription([
        DeclareLaunchArgument(
            'params_file', description='the parameters file of every node',
            default_value=PathJoinSubstitution([share, 'config', 'hrp2.yaml'])),
        DeclareLaunchArgument('namespace', default_value='',
                              description='namespace of the nodes and their topics'),
        DeclareLaunchArgument('use_sim_time', default_value='false',
                              description='follow /clock'),
        DeclareLaunchArgument('planner', default_value='default',
                              choices=['default', 'cmd_vel'],
                              description='default: the default plan; cmd_vel: the velocity '
                                          'footstep planner on cmd_vel'),
        DeclareLaunchArgument('autostart', default_value='true',
                              description='the generator configures and activates itself; '
                                          'false: under a lifecycle manager'),
        DeclareLaunchArgument('rviz', default_value='false',
                              description='start rviz2 with the package configuration'),
        IncludeLaunchDescription(
            PythonLaunchDescriptionSource(PathJoinSubstitution(
                [share, 'launch', 'walking_pattern_generator.launch.py'])),
            launch_arguments={'params_file': params_file, 'namespace': namespace,
                              'use_sim_time': LaunchConfiguration('use_sim_time'),
                              'autostart': LaunchConfiguration('autostart')}.items()),
        node('simulated_robot', name='simulated_robot'),
        node('default_plan_publisher', name='plan_publisher',
             condition=IfCondition(EqualsSubstitution(planner, 'default'))),
        node('velocity_footstep_planner', name='velocity_footstep_planner',
             condition=IfCondition(EqualsSubstitution(planner, 'cmd_vel'))),
        OpaqueFunction(function=_rviz, kwargs={'share': share, 'sim_time': sim_time},
                       condition=IfCondition(LaunchConfiguration('rviz'))),
    ])


def _rviz(context, share, sim_time):
    """rviz2 with the package's configuration, or a warning if rviz2 is not installed."""
    try:
        get_package_share_directory('rviz2')
    except PackageNotFoundError:
        return [LogInfo(msg='rviz:=true, but rviz2 is not installed: starting without it')]
    return [Node(package='rviz2', executable='rviz2', name='rviz2', output='screen',
                 arguments=['-d', PathJoinSubstitution([share, 'rviz', 'lmpc_walking.rviz'])],
                 parameters=[sim_time])]
