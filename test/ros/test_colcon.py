"""colcon builds the package in a ROS 2 workspace with the layout ``ros2 run`` expects."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
PACKAGE_FILES = ('package.xml', 'setup.py', 'setup.cfg', 'resource', 'config', 'launch', 'rviz',
                 'src', 'README.md')


def test_colcon_build_layout(tmp_path):
    src = tmp_path / 'ws' / 'src' / 'lmpc_walking_ros'
    src.mkdir(parents=True)
    for name in PACKAGE_FILES:
        p = ROOT / name
        if p.is_dir():
            shutil.copytree(p, src / name, ignore=shutil.ignore_patterns(
                '__pycache__', '*.egg-info'))
        else:
            shutil.copy2(p, src / name)
    ws = tmp_path / 'ws'
    colcon = Path(sys.executable).parent / 'colcon'
    env = dict(os.environ, COLCON_HOME=str(tmp_path / 'colcon_home'))
    done = subprocess.run([str(colcon), 'build', '--event-handlers', 'console_direct-'],
                          cwd=ws, env=env, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stdout + done.stderr
    prefix = ws / 'install' / 'lmpc_walking_ros'
    script = prefix / 'lib' / 'lmpc_walking_ros' / 'walking_pattern_generator'
    for name in ('walking_pattern_generator', 'default_plan_publisher',
                 'velocity_footstep_planner', 'simulated_robot'):
        exe = prefix / 'lib' / 'lmpc_walking_ros' / name
        assert exe.is_file() and os.access(exe, os.X_OK), name
    share = prefix / 'share' / 'lmpc_walking_ros'
    assert (share / 'package.xml').is_file()
    assert (share / 'config' / 'hrp2.yaml').is_file()
    for name in ('walking_pattern_generator.launch.py', 'simulation.launch.py'):
        assert (share / 'launch' / name).is_file(), name
    assert (share / 'rviz' / 'lmpc_walking.rviz').is_file()
    marker = prefix / 'share' / 'ament_index' / 'resource_index' / 'packages' / 'lmpc_walking_ros'
    assert marker.is_file()
    # the installed script runs from the install space and finds the installed config
    site = next(prefix.glob('lib/python3*/site-packages'))
    run_env = dict(os.environ, PYTHONPATH=str(site), AMENT_PREFIX_PATH=str(prefix))
    out = subprocess.run([str(script), '--help'], env=run_env, capture_output=True, text=True,
                         timeout=120)
    assert out.returncode == 0 and '--executor' in out.stdout, out.stderr
    probe = ('import lmpc_walking_ros; from lmpc_walking_ros.ros.share import params_file; '
             'print(lmpc_walking_ros.__file__); print(params_file())')
    out = subprocess.run([sys.executable, '-c', probe], env=run_env, capture_output=True,
                         text=True, timeout=120)
    module, config = out.stdout.split()
    assert module.startswith(str(site)), out
    assert Path(config) == share / 'config' / 'hrp2.yaml'
