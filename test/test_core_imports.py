"""The numerical core and the walking loop must not depend on ROS, and imports run one way:
core, then the loop, then the ROS adapters, then the scripts."""

import ast
import subprocess
import sys
from pathlib import Path

import pytest

import lmpc_walking_ros

PACKAGE = Path(lmpc_walking_ros.__file__).parent
CORE, LOOP = PACKAGE / 'core', PACKAGE / 'loop'
FORBIDDEN = ('rclpy', 'rosidl_runtime_py', 'rosidl_parser', 'ament_index_python')
# the layer of each part of the package; a module imports only from its own layer or below
LAYERS = {'core': 0, 'loop': 1, 'ros': 2, 'bench': 3, 'demo': 3}
SCRIPTS = 3  # the scripts' sub-packages: benchmarks (bench) and demos (demo)


def _imported_modules(path: Path) -> set[str]:
    """Absolute names of the modules ``path`` imports (relative imports resolved)."""
    parts = list(path.relative_to(PACKAGE.parent).with_suffix('').parts)
    package = parts[:-1]
    names = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            names.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package[:len(package) - node.level + 1]
                mod = '.'.join(base + ([node.module] if node.module else []))
                names.update([mod] if node.module else
                             [f'{mod}.{alias.name}' for alias in node.names])
            elif node.module:
                names.add(node.module)
    return names


def _layer(module: str) -> int:
    parts = module.split('.')
    if len(parts) < 2 or parts[0] != 'lmpc_walking_ros' or parts[1] == '__init__':
        return -1
    return LAYERS[parts[1]]  # (a module outside the layers: a KeyError names it)


def test_the_package_top_holds_only_its_layers():
    """Every module lives in a layer's sub-package; the top holds ``__init__.py`` only."""
    assert sorted(p.name for p in PACKAGE.glob('*.py')) == ['__init__.py']
    subpackages = {p.name for p in PACKAGE.iterdir() if (p / '__init__.py').exists()}
    assert subpackages == set(LAYERS)


@pytest.mark.parametrize('root', [CORE, LOOP], ids=['core', 'loop'])
def test_no_core_or_loop_module_imports_rclpy_or_messages(root):
    for path in root.rglob('*.py'):
        for name in _imported_modules(path):
            top = name.split('.')[0]
            assert top not in FORBIDDEN and not top.endswith('_msgs'), (path, name)


def test_imports_run_one_way():
    """core -> loop -> ros -> scripts: no module imports from a layer above its own."""
    for path in PACKAGE.rglob('*.py'):
        own = _layer('.'.join(path.relative_to(PACKAGE.parent).with_suffix('').parts))
        for name in _imported_modules(path):
            assert _layer(name) <= max(own, 0), (path, name)


def test_core_and_loop_import_and_run_without_rclpy_loaded():
    code = (
        'import sys\n'
        'import lmpc_walking_ros.core as core\n'
        'from lmpc_walking_ros.core import controller, simulation, solvers, plans, config\n'
        'from lmpc_walking_ros.loop import engine, rebuild, record, settings, stats\n'
        'from lmpc_walking_ros.loop import inout, walking_loop\n'
        'loop = walking_loop.WalkingLoop(engine.build_engine(settings.Settings()))\n'
        'bad = [m for m in sys.modules if m.split(".")[0] in ("rclpy", "rosidl_parser",\n'
        '       "ament_index_python") or m.split(".")[0].endswith("_msgs")]\n'
        'assert not bad, bad\n'
        'loop.close()\n'
    )
    subprocess.run([sys.executable, '-c', code], check=True)
