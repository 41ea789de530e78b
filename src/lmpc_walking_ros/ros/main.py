"""Running a node: the executor (``single`` or ``events``), the spin loop, the process around
them (``run``), and ``main``, the ``walking_pattern_generator`` console script.

    ros2 run lmpc_walking_ros walking_pattern_generator [--executor single|events] \
        --ros-args --params-file config/hrp2.yaml
"""

from __future__ import annotations

import argparse
import sys
import textwrap
from collections.abc import Callable, Mapping, Sequence
from typing import Any

import rclpy
from rclpy.context import Context
from rclpy.executors import Executor, ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.utilities import remove_ros_args

from ..loop.settings import SPECS, Spec, default_values
from . import node as node_module
from .interface import TOPICS, Topic, qos_text, type_name
from .node import NODE_NAME, WalkingPatternGenerator
from .share import params_file


def spin(executor: Executor, node: Node, stop: Callable[[], bool] = lambda: False,
         timeout: float = 0.1) -> None:
    """Spin with a timeout per wait (the EventsExecutor busy-loops without one)."""
    while not stop() and node.context.ok():
        executor.spin_once(timeout_sec=timeout)


def make_executor(name: str, context: Context | None = None) -> Executor:
    """``single`` (rclpy SingleThreadedExecutor) or ``events`` (rclpy.experimental)."""
    if name == 'events':
        from rclpy.experimental import EventsExecutor
        return EventsExecutor(context=context)
    if name == 'single':
        return SingleThreadedExecutor(context=context)
    raise ValueError(f'unknown executor {name!r}: single or events')


def run(make_node: Callable[[], Node], args: list[str] | None = None,
        executor: str = 'single', start: Callable[[Node], None] = lambda node: None) -> int:
    """``rclpy.init``, the node, ``start(node)``, spin until Ctrl-C or shutdown, clean up."""
    rclpy.init(args=args)
    node = None
    try:
        node = make_node()
        spinner = make_executor(executor)
        spinner.add_node(node)
        start(node)
        spin(spinner, node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    return 0


def first_paragraph(doc: str) -> str:
    """The first paragraph of a docstring, on one line."""
    return ' '.join(doc.strip().split('\n\n')[0].split()) + '\n'


def parse_cli(prog: str, doc: str, args: list[str] | None,
              parameters: Mapping[str, tuple[Any, Spec]] | None = None,
              topics: Sequence[Topic] = (),
              add_arguments: Callable[[argparse.ArgumentParser], None] | None = None,
              ) -> argparse.Namespace:
    """The options of a node's console script (``--help`` prints the module's docstring, the
    ROS parameters with their defaults and ranges and the topics, and exits before anything
    starts); the ROS arguments (``--ros-args ...``) are left to rclpy."""
    lines = []
    if parameters:
        lines += ['ROS parameters (--ros-args -p NAME:=VALUE, or --params-file FILE):']
        for name, (default, spec) in parameters.items():
            span = f' in [{spec.low:g}, {spec.high:g}]' if spec.low is not None else ''
            ro = ', read-only' if spec.read_only else ''
            lines.append(f'  {name} ({spec.type.__name__}, default {default!r}{span}{ro})')
            text = spec.description + (f' ({spec.choices})' if spec.choices else '')
            lines += textwrap.wrap(text, 76, initial_indent='      ',
                                   subsequent_indent='      ')
    if topics:
        lines += ['', 'topics:'] if lines else ['topics:']
        for t in topics:
            lines.append(f'  {t.name} ({type_name(t.type)}, {t.direction}, {qos_text(t.qos)})')
            text = t.content.replace('`', '')
            lines += textwrap.wrap(text, 76, initial_indent='      ',
                                   subsequent_indent='      ')
    parser = argparse.ArgumentParser(prog=prog, description=doc.strip(),
                                     epilog='\n'.join(lines),
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    if add_arguments is not None:
        add_arguments(parser)
    return parser.parse_args(remove_ros_args(sys.argv if args is None else args)[1:])


def autostart(node: WalkingPatternGenerator) -> None:
    """Configure and activate if the ``autostart`` parameter says so."""
    if node.get_parameter('autostart').value and not node.start():
        node.get_logger().error('autostart failed; waiting for lifecycle transitions')


def main(args: list[str] | None = None) -> int:
    """Create the node, configure and activate it if ``autostart``, spin until shutdown."""
    defaults = default_values(params_file())
    opts = parse_cli(
        NODE_NAME, first_paragraph(node_module.__doc__) + USAGE, args,
        parameters={name: (defaults[name], spec) for name, spec in SPECS.items()},
        topics=TOPICS,
        add_arguments=lambda p: p.add_argument(
            '--executor', default='single', choices=('single', 'events'),
            help='rclpy executor (see docs/benchmarks.md for the measurement)'))
    return run(WalkingPatternGenerator, args, opts.executor, autostart)


USAGE = """
    ros2 run lmpc_walking_ros walking_pattern_generator [--executor single|events] \\
        --ros-args --params-file config/hrp2.yaml [-p NAME:=VALUE ...]

The defaults below are the shipped config/hrp2.yaml's; docs/interface.md has the whole
interface (lifecycle, topics, the per-tick record, diagnostics, bad input).
"""


if __name__ == '__main__':
    raise SystemExit(main())
