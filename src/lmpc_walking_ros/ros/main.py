"""Running a node: the executor (``single`` or ``events``), the spin loop, the process around
them (``run``), and ``main``, the ``walking_pattern_generator`` console script.

    ros2 run lmpc_walking_ros walking_pattern_generator [--executor single|events] \
        --ros-args --params-file config/hrp2.yaml

Only SIGINT, SIGTERM (rclpy's handlers shut the context down), a shutdown of the context or
the lifecycle's ``shutdown`` transition end the process, with code 0, whenever they come (a
signal during start-up included); an exception out of any callback is reported and the spin
goes on (``spin``). Parameters that cannot be taken at
start-up end it before it starts, with one line per parameter and code 2.
"""

from __future__ import annotations

import argparse
import os
import sys
import textwrap
import threading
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
from .parameters import StartupParameterError
from .share import params_file

EXIT_BAD_PARAMETERS = 2
# [s] the teardown (the node's publishers, DDS) may take before the process exits anyway: Fast
# DDS can deadlock destroying a writer while its event thread checks the peers' liveliness
# (eProsima/Fast-DDS issue 6502, seen here on a SIGTERM), and a process that does not end
# keeps a launch waiting for its SIGKILL; the references stopped before the teardown began
EXIT_GRACE = 3.0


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


def log_directory() -> str:
    """Where rcl's logging writes its file: ``ROS_LOG_DIR``, else ``ROS_HOME``/log, else
    ~/.ros/log (rcl_logging_interface's rule)."""
    if os.environ.get('ROS_LOG_DIR'):
        return os.path.expanduser(os.environ['ROS_LOG_DIR'])
    home = os.path.expanduser(os.environ.get('ROS_HOME') or '~/.ros')
    return os.path.join(home, 'log')


def file_logging_refusal() -> str | None:
    """Why rcl cannot write its log file (its directory cannot be made or written), or None.
    ``rclpy.init`` then raises ("failed to initialize logging: Failed to create log
    directory") and the process would end: :func:`run` starts without the file instead."""
    path = log_directory()
    if os.path.exists(path) and not os.path.isdir(path):
        return f'{path}: not a directory'
    try:
        os.makedirs(path, exist_ok=True)
    except OSError as exc:
        return f'{path}: {exc.strerror or exc}'
    if not os.access(path, os.W_OK | os.X_OK):
        return f'{path}: not writable'
    return None


def run(make_node: Callable[[], Node], args: list[str] | None = None,
        executor: str = 'single', start: Callable[[Node], None] = lambda node: None) -> int:
    """``rclpy.init``, the node, ``start(node)``, spin until a signal, shutdown or the
    lifecycle's end, clean up. Returns the exit code: 0, or 2 if the parameters given at
    start-up cannot be taken (logged in one line each, no traceback). A log directory that
    cannot be written leaves out the log file (console and /rosout only), with a WARN."""
    no_file = file_logging_refusal()
    if no_file:
        args = [*(sys.argv if args is None else args), '--ros-args',
                '--disable-external-lib-logs']
    rclpy.init(args=args)
    node = None
    code = 0
    try:
        node = make_node()
        if no_file:
            node.get_logger().warning(f'no log file: cannot write the log directory {no_file}; '
                                      'logging to the console and /rosout only')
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
    except Exception:
        if rclpy.ok():
            raise
        # the context went down meanwhile (a signal during start-up: rclpy's lifecycle
        # publishes each transition, "publisher's context is invalid"): ending anyway, code 0
    finally:
        guard = _exit_after(EXIT_GRACE, code)
        if node is not None:
            try:
                node.destroy_node()
            except Exception:  # noqa: BLE001 - the context may be gone (a signal)
                pass
        rclpy.try_shutdown()
        guard.cancel()
    return code


def _exit_after(seconds: float, code: int) -> threading.Timer:
    """End the process with ``code`` unless the timer returned is cancelled within
    ``seconds`` (a teardown that hangs: ``EXIT_GRACE``), with one line on stderr (the logging
    may be gone)."""

    def exit_now() -> None:
        os.write(2, f'[{NODE_NAME}] the teardown did not end in {seconds:g} s (a DDS '
                 f'deadlock?): exiting with code {code}\n'.encode())
        os._exit(code)

    timer = threading.Timer(seconds, exit_now)
    timer.daemon = True
    timer.start()
    return timer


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
    """Configure and activate if the ``autostart`` parameter says so; if that fails (the
    reason is logged: e.g. parameters inconsistent with each other), the process ends with
    code 2: with autostart there is no lifecycle manager to retry."""
    if node.get_parameter('autostart').value and not node.start():
        node.get_logger().error('autostart failed (see above); exiting')
        raise StartError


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
