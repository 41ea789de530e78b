"""The numerical core must not depend on ROS."""

import ast
import subprocess
import sys
from pathlib import Path

import lmpc_walking_ros.core

CORE = Path(lmpc_walking_ros.core.__file__).parent
FORBIDDEN = ('rclpy', 'rosidl_runtime_py', 'rosidl_parser')


def _imported_modules(path: Path) -> set[str]:
    names = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            names.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            names.add(node.module)
    return names


def test_no_core_module_imports_rclpy_or_messages():
    for path in CORE.rglob('*.py'):
        for name in _imported_modules(path):
            top = name.split('.')[0]
            assert top not in FORBIDDEN and not top.endswith('_msgs'), (path, name)


def test_core_imports_and_runs_without_rclpy_loaded():
    code = (
        'import sys\n'
        'import lmpc_walking_ros.core as core\n'
        'from lmpc_walking_ros.core import controller, simulation, solvers, plans\n'
        'bad = [m for m in sys.modules if m.split(".")[0] in ("rclpy", "rosidl_parser")\n'
        '       or m.split(".")[0].endswith("_msgs")]\n'
        'assert not bad, bad\n'
    )
    subprocess.run([sys.executable, '-c', code], check=True)
