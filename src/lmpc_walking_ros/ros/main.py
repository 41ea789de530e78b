"""Running a node: the executor (``single`` or ``events``), the spin loop, the process around
them (``run``), and ``main``, the ``walking_pattern_generator`` console script.

    ros2 run lmpc_walking_ros walking_pattern_generator [--executor single|events] \
        --ros-args --params-file config/hrp2.yaml

Only SIGINT, SIGTERM (rclpy's handlers shut the context down), a shutdown of the context or
the lifecycle's ``shutdown`` transition end the process, with code 0; an exception out of any
callback is reported and the spin goes on (``spin``). Parameters that cannot be taken at
start-up end it before it starts, with one line per parameter and code 2.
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
from .parameters import StartupParameterError

EXIT_BAD_PARAMETERS = 2


def _finalized(node: Node) -> bool:
    """A lifecycle node after its ``shutdown`` transition (no transition leaves it)."""
    return getattr(node, 'lifecycle_state', '') == 'finalized'


def spin(executor: Executor, node: Node, stop: Callable[[], bool] = lambda: False,
         timeout: float = 0.1) -> None:
    """Spin with a timeout per wait (the EventsExecutor busy-loops without one) until
    ``stop()``, the context is shut down or a lifecycle node is finalized.

    An exception out of a callback (rclpy's own services included: ours are guarded in the
    node) is reported by the node (``callback_failed``) and the spin goes on; one raised
    because the context went down meanwhile (a signal between the check and the wait: "failed
    to initialize wait set: the given context is not valid") ends it quietly.
    """
    while not stop() and node.context.ok() and not _finalized(node):
        try:
            executor.spin_once(timeout_sec=timeout)
        except ExternalShutdownException:
            break
        except Exception as exc:
            if not node.context.ok():
                break
            report = getattr(node, 'callback_failed', None)
            if report is None:
                raise
            report('executor', exc)


def make_executor(name: str, context: Context | None = None) -> Executor:
    """``single`` (rclpy SingleThreadedExecutor) or ``events`` (rclpy.experimental)."""
    if name == 'events':
        from rclpy.experimental import EventsExecutor
        return EventsExecutor(context=context)
    if name == 'single':
        return SingleThreadedExecutor(context=context)
    raise ValueError(f'unknown executor {name!r}: single or events')


class StartError(Exception):
    """The node could not start (``start`` says why, already logged)."""


def run(make_node: Callable[[], Node], args: list[str] | None = None,
        executor: str = 'single', start: Callable[[Node], None] = lambda node: None) -> int:
    """``rclpy.init``, the node, ``start(node)``, spin until a signal, shutdown or the
    lifecycle's end, clean up. Returns the exit code: 0, or 2 if the parameters given at
    start-up cannot be taken (logged in one line each, no traceback)."""
    rclpy.init(args=args)
    node = None
    code = 0
    try:
        node = make_node()
        spinner = make_executor(executor)
        spinner.add_node(node)
        start(node)
        spin(spinner, node)
    except StartupParameterError as exc:
        log = rclpy.logging.get_logger(NODE_NAME)
        for reason in exc.reasons:
            log.error(f'invalid parameter: {reason}; not started')
        code = EXIT_BAD_PARAMETERS
    except StartError:
        code = EXIT_BAD_PARAMETERS
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        if node is not None:
            try:
                node.destroy_node()
            except Exception:  # noqa: BLE001 - the context may be gone (a signal)
                pass
        rclpy.try_shutdown()
    return code


def autostart(node: WalkingPatternGenerator) -> None:
    """Configure and activate if the ``autostart`` parameter says so; if that fails (the
    reason is logged: e.g. parameters inconsistent with each other), the process ends with
    code 2: with autostart there is no lifecycle manager to retry."""
    if node.get_parameter('autostart').value and not node.start():
        node.get_logger().error('autostart failed (see above); exiting')
        raise StartError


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
