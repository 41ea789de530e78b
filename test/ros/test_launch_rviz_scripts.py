"""The installed files a ROS user starts from: the launch files (what they name exists; they
build a LaunchDescription where launch_ros is installed), the RViz configuration (it shows the
node's outputs), and every console script's --help (complete, and nothing else happens)."""

from __future__ import annotations

import ast
import fnmatch
import importlib
import importlib.util
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from lmpc_walking_ros.ros import entry
from lmpc_walking_ros.ros import interface as io

ROOT = Path(__file__).resolve().parents[2]
PACKAGE = 'lmpc_walking_ros'
LAUNCH_FILES = sorted((ROOT / 'launch').glob('*.launch.py'))
SETUP = (ROOT / 'setup.py').read_text()
SCRIPTS = dict(re.findall(r"'([\w-]+) = (lmpc_walking_ros[\w.]*:\w+)'", SETUP))


def _installed_share_files() -> set[str]:
    """Paths under share/lmpc_walking_ros that setup.py's data_files install."""
    out = set()
    for dest, pattern in re.findall(r"\(f'share/\{package_name\}(/?[\w/]*)', glob\('([^']+)'\)",
                                    SETUP):
        for f in ROOT.glob(pattern):
            out.add(f'{dest.strip("/")}/{f.name}'.strip('/'))
    return out


def _named(tree: ast.AST) -> tuple[set[str], set[str]]:
    """(executables of this package, share-relative files) a launch file names."""
    exes, files = set(), set()
    for node in ast.walk(tree):
        if not isinstance(node, ast.Call):
            continue
        kw = {k.arg: k.value for k in node.keywords}
        pkg, exe = kw.get('package'), kw.get('executable')
        if isinstance(exe, ast.Constant) and (isinstance(pkg, ast.Name)  # PACKAGE
                                              or getattr(pkg, 'value', '') == PACKAGE):
            exes.add(exe.value)
        if isinstance(node.func, ast.Name) and node.func.id == 'node' and node.args:
            exes.add(node.args[0].value)  # the launch file's own helper around Node
        if getattr(node.func, 'id', '') == 'PathJoinSubstitution':
            parts = [e.value for e in node.args[0].elts if isinstance(e, ast.Constant)]
            files.add('/'.join(parts))
    return exes, files


@pytest.mark.parametrize('path', LAUNCH_FILES, ids=lambda p: p.name)
def test_launch_files_name_installed_executables_and_files(path):
    exes, files = _named(ast.parse(path.read_text()))
    assert exes and exes <= set(SCRIPTS), exes - set(SCRIPTS)
    installed = _installed_share_files()
    assert files and files <= installed, files - installed
    assert f'launch/{path.name}' in installed


def test_every_launch_argument_a_file_declares_is_used():
    """A declared argument the file then overrides does nothing (``simulation.launch.py``
    passed ``autostart: 'true'`` to the generator whatever ``autostart:=`` said): every
    DeclareLaunchArgument's name is read back by a LaunchConfiguration, and the simulation
    passes ``autostart`` on to the generator's launch file."""
    for path in LAUNCH_FILES:
        tree = ast.parse(path.read_text())
        declared, read = set(), set()
        for node in ast.walk(tree):
            if isinstance(node, ast.Call) and isinstance(node.func, ast.Name) and node.args \
                    and isinstance(node.args[0], ast.Constant):
                if node.func.id == 'DeclareLaunchArgument':
                    declared.add(node.args[0].value)
                elif node.func.id == 'LaunchConfiguration':
                    read.add(node.args[0].value)
        assert 'autostart' in declared and declared <= read, (path.name, declared - read)
    text = (ROOT / 'launch' / 'simulation.launch.py').read_text()
    assert "'autostart': LaunchConfiguration('autostart')" in text


def test_launch_files_build_a_launch_description():
    pytest.importorskip('launch_ros', reason='launch and launch_ros are not on PyPI (not a '
                        'dependency of the package): tried with /work/tools ros2 launch')
    from launch import LaunchDescription
    from launch.actions import DeclareLaunchArgument

    for path in LAUNCH_FILES:
        spec = importlib.util.spec_from_file_location(path.stem.replace('.', '_'), path)
        module = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(module)
        ld = module.generate_launch_description()
        assert isinstance(ld, LaunchDescription)
        args = {e.name for e in ld.entities if isinstance(e, DeclareLaunchArgument)}
        assert {'params_file', 'namespace', 'use_sim_time'} <= args, path.name


def test_rviz_shows_only_what_the_node_publishes_and_all_of_it():
    config = yaml.safe_load((ROOT / 'rviz' / 'lmpc_walking.rviz').read_text())
    shown = {d['Topic']['Value'] for d in config['Visualization Manager']['Displays']
             if 'Topic' in d}
    published = {t.absolute for t in io.TOPICS if t.direction == 'out'}
    assert shown <= published, shown - published
    # the footprints, hulls and active edges, the previews, the CoM, ZMP and feet references
    assert {io.SUPPORT_POLYGONS.absolute, io.COM_PATH.absolute, io.ZMP_PATH.absolute,
            io.REFERENCE_MARKERS.absolute} <= shown
    assert 'rviz/lmpc_walking.rviz' in _installed_share_files()


@pytest.mark.parametrize('script', sorted(SCRIPTS))
def test_help_is_complete_and_does_nothing_else(script):
    exe = Path(sys.executable).parent / script
    out = subprocess.run([str(exe), '--help'], capture_output=True, text=True, timeout=60,
                         env=dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE='OFF'))
    assert out.returncode == 0, out.stderr
    assert out.stdout.startswith('usage:') and not out.stderr, out.stderr
    module = SCRIPTS[script].split(':')[0]
    if module == entry.__name__:  # the node's own module behind the entry point
        module = entry.MODULES[script]
    first = ' '.join(importlib.import_module(module).__doc__.split('\n\n')[0].split())
    if script == 'walking_pattern_generator':  # the node module's, not main's
        first = ' '.join(importlib.import_module('lmpc_walking_ros.ros.node').__doc__
                         .split('\n\n')[0].split())
    assert first in ' '.join(out.stdout.split()), 'the description is cut'
    if '.ros.' in module:  # a node: its ROS parameters and topics are listed
        assert 'ROS parameters' in out.stdout and 'topics:' in out.stdout
        assert '--ros-args' in out.stdout
    assert not fnmatch.filter(out.stdout.splitlines(), '*published a plan*')
