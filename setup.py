from glob import glob

from setuptools import find_packages, setup

package_name = 'lmpc_walking_ros'

setup(
    name=package_name,
    version='0.1.0',
    package_dir={'': 'src'},
    packages=find_packages('src'),
    data_files=[
        ('share/ament_index/resource_index/packages', [f'resource/{package_name}']),
        (f'share/{package_name}', ['package.xml']),
        (f'share/{package_name}/config', glob('config/*.yaml')),
        (f'share/{package_name}/launch', glob('launch/*.launch.py')),
        (f'share/{package_name}/rviz', glob('rviz/*.rviz')),
    ],
    # Runtime dependencies come from package.xml (rosdep) in a ROS workspace and from
    # requirements.txt (pinned) with pip; see the README.
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='lmpc_walking_ros maintainers',
    maintainer_email='maintainers@users.noreply.lmpcwalkingros.example',
    description='Online walking pattern generation with linear MPC (Dimitrov et al. 2008)',
    license='BSD-3-Clause',
    python_requires='>=3.10',
    entry_points={
        'console_scripts': [
            'lmpc-walking-demo = lmpc_walking_ros.demo.main:main',
            'lmpc-walking-bench = lmpc_walking_ros.bench.main:main',
            'walking_pattern_generator = lmpc_walking_ros.ros.entry:walking_pattern_generator',
            'default_plan_publisher = lmpc_walking_ros.ros.entry:default_plan_publisher',
            'lmpc-walking-bench-node = lmpc_walking_ros.bench.node:main',
            'lmpc-walking-soak = lmpc_walking_ros.bench.soak:main',
            'velocity_footstep_planner = lmpc_walking_ros.ros.entry:velocity_footstep_planner',
            'simulated_robot = lmpc_walking_ros.ros.entry:simulated_robot',
        ],
    },
)
