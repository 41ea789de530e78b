"""Running a node: the executor (``single`` or ``events``), the spin loop, the process around
them (``run``), and ``main``, the ``walking_pattern_generator`` console script.

    ros2 run lmpc_walking_ros walking_pattern_generator [--executor single|events] \
        --ros-args --params-file config/hrp2.yaml
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable

import rclpy
from rclpy.context import Context
from rclpy.executors import Executor, ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.utilities import remove_ros_args

from . import node as node_module
from .node import NODE_NAME, WalkingPatternGenerator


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


def autostart(node: WalkingPatternGenerator) -> None:
    """Configure and activate if the ``autostart`` parameter says so."""
    if node.get_parameter('autostart').value and not node.start():
        node.get_logger().error('autostart failed; waiting for lifecycle transitions')


def main(args: list[str] | None = None) -> int:
    """Create the node, configure and activate it if ``autostart``, spin until shutdown."""
    about = ' '.join(node_module.__doc__.split('\n\n')[0].split())  # its first paragraph
    parser = argparse.ArgumentParser(prog=NODE_NAME, description=about)
    parser.add_argument('--executor', default='single', choices=('single', 'events'),
                        help='rclpy executor (see docs/benchmarks.md for the measurement)')
    opts = parser.parse_args(remove_ros_args(sys.argv if args is None else args)[1:])
    return run(WalkingPatternGenerator, args, opts.executor, autostart)


if __name__ == '__main__':
    raise SystemExit(main())
