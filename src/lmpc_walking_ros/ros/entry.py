"""The console scripts of the nodes (``walking_pattern_generator``, ``default_plan_publisher``,
``velocity_footstep_planner``, ``simulated_robot``): SIGINT and SIGTERM (and SIGHUP, taken as
SIGTERM) end the process with code 0 whenever they come.

rclpy's handlers (from ``rclpy.init`` to ``rclpy.shutdown``) shut the context down, which
ends the spin (``main.run``); before and after them a signal met Python's default: killed by
SIGTERM (code 143), a KeyboardInterrupt traceback for SIGINT. That was about a second of the
start-up (loading numpy, scipy, rclpy and the node, reading the command line), so a launch
stopped right after it started. And rclpy chains SIGINT to Python's handler, so the
KeyboardInterrupt also came after the context went down, wherever the main thread was: in
``main.run``'s handling of it, with a traceback. Here one handler is set first, importing
only the standard library: before rclpy's handlers (and after), it ends the process with
code 0; while they are in place (they chain to it) it does nothing, the context going down
ends the spin.
"""

from __future__ import annotations

import importlib
import os
import signal
import sys
from collections.abc import Callable

SIGNALS = (signal.SIGINT, signal.SIGTERM)


def _rclpy_handles_signals() -> bool:
    signals = sys.modules.get('rclpy.signals')
    try:
        return signals.get_current_signal_handlers_options() != (
            signals.SignalHandlerOptions.NO)
    except Exception:  # noqa: BLE001 - not imported yet, or half-way (AttributeError)
        return False


def _on_signal(signum: int, frame: object) -> None:
    if not _rclpy_handles_signals():
        raise SystemExit(0)


def _on_hangup(signum: int, frame: object) -> None:
    """SIGHUP (a closed terminal, a supervisor's stop): ended as SIGTERM is, code 0."""
    os.kill(os.getpid(), signal.SIGTERM)


def load(module: str, name: str = 'main') -> Callable[[], int]:
    """``module.name``, imported with SIGINT and SIGTERM handled as the module's docstring
    says, and SIGHUP as SIGTERM (signals ignored from the start, as by a job started with
    ``&`` or ``nohup``, stay ignored)."""
    for s in SIGNALS:
        if signal.getsignal(s) is not signal.SIG_IGN:
            signal.signal(s, _on_signal)
    if signal.getsignal(signal.SIGHUP) is not signal.SIG_IGN:
        signal.signal(signal.SIGHUP, _on_hangup)
    return getattr(importlib.import_module(module), name)


# each console script's module (its ``main``)
MODULES = {'walking_pattern_generator': 'lmpc_walking_ros.ros.main',
           'default_plan_publisher': 'lmpc_walking_ros.ros.plan_publisher',
           'velocity_footstep_planner': 'lmpc_walking_ros.ros.velocity_planner',
           'simulated_robot': 'lmpc_walking_ros.ros.sim_robot'}


def walking_pattern_generator() -> int:
    return load(MODULES['walking_pattern_generator'])()


def default_plan_publisher() -> int:
    return load(MODULES['default_plan_publisher'])()


def velocity_footstep_planner() -> int:
    return load(MODULES['velocity_footstep_planner'])()


def simulated_robot() -> int:
    return load(MODULES['simulated_robot'])()
