"""The walking pattern generator with the shipped parameters file.

    ros2 launch lmpc_walking_ros walking_pattern_generator.launch.py \
        [params_file:=...] [namespace:=...] [use_sim_time:=false] [autostart:=true]

With autostart:=false the node waits for a lifecycle manager (configure, activate).
"""

from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument
from launch.substitutions import LaunchConfiguration, PathJoinSubstitution
from launch_ros.actions import LifecycleNode
from launch_ros.descriptions import ParameterValue
from launch_ros.substitutions import FindPackageShare

PACKAGE = 'lmpc_walking_ros'


def generate_launch_description() -> LaunchDescription:
    params_file = LaunchConfiguration('params_file')
    return LaunchDescription([
        DeclareLaunchArgument(
            'params_file', description='the parameters file of the generator',
            default_value=PathJoinSubstitution([FindPackageShare(PACKAGE), 'config',
                                                'hrp2.yaml'])),
        DeclareLaunchArgument('namespace', default_value='',
                              description='namespace of the node and its topics'),
        DeclareLaunchArgument('use_sim_time', default_value='false',
                              description='follow /clock'),
        DeclareLaunchArgument('autostart', default_value='true',
                              description='configure and activate at start (false: under a '
                                          'lifecycle manager)'),
        LifecycleNode(
            package=PACKAGE, executable='walking_pattern_generator',
            name='walking_pattern_generator', namespace=LaunchConfiguration('namespace'),
            output='screen',
            parameters=[params_file, {
                'use_sim_time': ParameterValue(LaunchConfiguration('use_sim_time'),
                                               value_type=bool),
                'autostart': ParameterValue(LaunchConfiguration('autostart'),
                                            value_type=bool)}]),
    ])
