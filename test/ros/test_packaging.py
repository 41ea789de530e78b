"""Every library the installed package imports is declared in package.xml with its rosdep key
(optional backends under their condition or documented as pip-only), so rosdep installs what
``ros2 run`` needs."""

from __future__ import annotations

import ast
import sys
from pathlib import Path

import pytest
from catkin_pkg.package import parse_package

import lmpc_walking_ros

ROOT = Path(__file__).resolve().parents[2]
SRC = Path(lmpc_walking_ros.__file__).parent
# import name -> rosdep key; None: optional with no rosdep key (pip only, documented)
KEYS = {
    'rclpy': 'rclpy', 'numpy': 'python3-numpy', 'scipy': 'python3-scipy',
    'yaml': 'python3-yaml', 'matplotlib': 'python3-matplotlib', 'proxsuite': 'proxsuite',
    'rosbags': 'python3-rosbags-pip', 'ament_index_python': 'ament_index_python',
    'builtin_interfaces': 'builtin_interfaces', 'rcl_interfaces': 'rcl_interfaces',
    'launch': 'launch', 'launch_ros': 'launch_ros', 'quadprog': 'quadprog-pip', 'daqp': None,
    'threadpoolctl': 'python3-threadpoolctl',
}
OPTIONAL = {'daqp'}  # a solver the registry lists only when it imports (pip only)


def _third_party_imports() -> set[str]:
    names = set()
    files = [*SRC.rglob('*.py'), *(ROOT / 'launch').glob('*.launch.py')]
    for path in files:
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Import):
                names.update(a.name.split('.')[0] for a in node.names)
            elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                names.add(node.module.split('.')[0])
    return {n for n in names if n not in sys.stdlib_module_names and n != 'lmpc_walking_ros'}


@pytest.mark.filterwarnings('ignore::DeprecationWarning')  # catkin_pkg's pyparsing calls
def test_every_import_is_declared_with_its_rosdep_key():
    package = parse_package(ROOT / 'package.xml')
    package.evaluate_conditions({})
    required = {d.name for d in package.exec_depends if d.evaluated_condition}
    for name in _third_party_imports():
        key = name if name.endswith('_msgs') else KEYS.get(name, '?')
        assert key != '?', f'{name} is imported: add its rosdep key to KEYS and package.xml'
        if name in OPTIONAL:
            assert key is None, name
        else:
            assert key in required, f'{name} is imported but {key} is not an exec_depend'
    interface = (ROOT / 'docs' / 'interface.md').read_text()
    assert 'pip install daqp' in interface
