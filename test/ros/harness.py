"""In-process harness for the node tests: its own rclpy.Context, a SingleThreadedExecutor, the
node under test on simulated time (so its timers stay still and the tests drive the ticks),
and a probe node that publishes the inputs and records every output; ``sim_clock`` does the
same for any other node of the package (a probe driving its clock); and the node as its own
process, as a user runs its console script (``SCRIPT``, ``start``, ``wait_for``)."""

from __future__ import annotations

import os
import subprocess
import sys
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path as FilePath
from typing import Any

import numpy as np
import rclpy
from nav_msgs.msg import Path
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rosgraph_msgs.msg import Clock
from trajectory_msgs.msg import MultiDOFJointTrajectory

from lmpc_walking_ros.core.footsteps import FootstepPlan
from lmpc_walking_ros.core.plans import default_plan
from lmpc_walking_ros.ros import conversions as cv
from lmpc_walking_ros.ros import interface as io
from lmpc_walking_ros.ros.main import make_executor
from lmpc_walking_ros.ros.messages import trajectory_msg
from lmpc_walking_ros.ros.node import WalkingPatternGenerator

EPOCH = 5 * cv.NS  # ROS time [ns] of the plans' time 0 in the tests
MAX_SPINS = 2000  # generous cap for spin_until
LOOP_20MS = {'sampling_period': 0.02, 'sub_intervals': 1, 'control_period': 0.02,
             'sampling_scheme': 'constant', 'preview_duration': 1.5}


def spin_until(executor, cond: Callable[[], bool], max_spins: int = MAX_SPINS) -> bool:
    """Spin ``executor`` until ``cond()`` holds (at most ``max_spins`` times); its value."""
    for _ in range(max_spins):
        if cond():
            return True
        executor.spin_once(timeout_sec=0.01)
    return cond()


@dataclass
class SimClock:
    """A node under test on simulated time, and a probe node that drives its clock."""

    node: Node
    probe: Node
    executor: SingleThreadedExecutor
    clock: Any  # the probe's /clock publisher

    def spin_until(self, cond: Callable[[], bool], max_spins: int = 500) -> bool:
        return spin_until(self.executor, cond, max_spins)

    def at(self, ns: int) -> None:
        """Set the clock to ``ns`` and spin until the node's clock reads it."""
        self.clock.publish(Clock(clock=cv.time_msg(ns)))
        assert self.spin_until(lambda: self.node.get_clock().now().nanoseconds == ns)


@contextmanager
def sim_clock(make_node: Callable[..., Node], *parameters: Parameter) -> Iterator[SimClock]:
    """``make_node(context=, parameter_overrides=)`` in its own context, on simulated time
    with ``parameters``, beside a probe that publishes /clock; both destroyed after."""
    ctx = rclpy.Context()
    rclpy.init(context=ctx)
    try:
        node = make_node(context=ctx, parameter_overrides=[
            Parameter('use_sim_time', value=True), *parameters])
        probe = rclpy.create_node('probe', context=ctx)
        ex = SingleThreadedExecutor(context=ctx)
        for n in (node, probe):
            ex.add_node(n)
        yield SimClock(node, probe, ex, probe.create_publisher(Clock, '/clock', 10))
        node.destroy_node()
        probe.destroy_node()
    finally:
        rclpy.try_shutdown(context=ctx)


# what the probe records of each output (interface.py), by a short key
OUTPUTS = {'com_reference': io.COM_REFERENCE, 'zmp_reference': io.ZMP_REFERENCE,
           'solver_record': io.SOLVER_RECORD, 'diagnostics': io.DIAGNOSTICS,
           'com_path': io.COM_PATH, 'zmp_path': io.ZMP_PATH, 'markers': io.SUPPORT_POLYGONS,
           'foot_references': io.FOOT_REFERENCES, 'support_state': io.SUPPORT_STATE,
           'reference_markers': io.REFERENCE_MARKERS}


class Harness:
    def __init__(self, overrides: dict[str, Any] | None = None, start: bool = True,
                 sim_time: bool = True, executor: str = 'single') -> None:
        self.ctx = rclpy.Context()
        rclpy.init(context=self.ctx)
        # the tests' loop: 20 ms, whatever config/hrp2.yaml ships (the solver is the file's)
        values = dict(LOOP_20MS) | (overrides or {})
        params = [Parameter(k, value=v) for k, v in values.items()]
        if sim_time:
            params.append(Parameter('use_sim_time', value=True))
        self.node = WalkingPatternGenerator(context=self.ctx, parameter_overrides=params)
        self.probe = rclpy.create_node('probe', context=self.ctx)
        self.executor = (SingleThreadedExecutor(context=self.ctx) if executor == 'single'
                         else make_executor(executor, self.ctx))
        self.executor.add_node(self.node)
        self.executor.add_node(self.probe)
        self.got: dict[str, list] = {k: [] for k in OUTPUTS}
        for key, topic in OUTPUTS.items():
            self.probe.create_subscription(topic.type, topic.name, self.got[key].append,
                                           topic.listener_qos(100))
        self.plan_pub = self.probe.create_publisher(
            io.FOOTSTEP_PLAN.type, io.FOOTSTEP_PLAN.name, io.FOOTSTEP_PLAN.qos)
        self.state_pub = self.probe.create_publisher(
            io.COM_STATE.type, io.COM_STATE.name, io.COM_STATE.qos)
        self.period_ns = round(values['sampling_period'] / values['sub_intervals'] * 1e9)
        if start:
            assert self.node.start()

    def close(self) -> None:
        self.executor.shutdown()
        self.node.destroy_node()
        self.probe.destroy_node()
        rclpy.shutdown(context=self.ctx)

    def spin_until(self, cond: Callable[[], bool], max_spins: int = MAX_SPINS) -> bool:
        return spin_until(self.executor, cond, max_spins)

    def spin(self, n: int = 5) -> None:
        for _ in range(n):
            self.executor.spin_once(timeout_sec=0.005)

    def send_plan(self, plan: FootstepPlan | None = None, start_ns: int = EPOCH,
                  msg: Path | None = None) -> None:
        """Publish a plan and spin until the node has taken it in (or refused it)."""
        msg = msg or cv.path_from_plan(plan or default_plan(), start_ns, 'world')
        n = self.node.received[io.FOOTSTEP_PLAN.name]
        self.plan_pub.publish(msg)
        assert self.spin_until(lambda: self.node.received[io.FOOTSTEP_PLAN.name] > n)

    def send_state(self, state: np.ndarray, stamp_ns: int) -> None:
        """Publish a com_state and spin until the node has it (or refused it)."""
        n = self.node.received[io.COM_STATE.name]
        self.state_pub.publish(trajectory_msg(stamp_ns, 'world', 'com', 0.8, [(0, state)]))
        assert self.spin_until(lambda: self.node.received[io.COM_STATE.name] > n)

    def tick(self, k: int) -> MultiDOFJointTrajectory:
        """Tick at control instant k (ROS time EPOCH + k * period); return its com_reference."""
        n, r = len(self.got['com_reference']), len(self.got['solver_record'])
        assert self.node.tick(EPOCH + k * self.period_ns)
        assert self.spin_until(lambda: len(self.got['com_reference']) > n
                               and len(self.got['solver_record']) > r)
        return self.got['com_reference'][-1]

    def records(self) -> list[dict[str, float]]:
        return [cv.record_from_msg(m) for m in self.got['solver_record']]

    def diagnostics(self):
        """Publish /diagnostics now and return the status the probe received."""
        n = len(self.got['diagnostics'])
        self.node.publish_diagnostics()
        assert self.spin_until(lambda: len(self.got['diagnostics']) > n)
        return self.got['diagnostics'][-1].status[0]


def reference_state(msg: MultiDOFJointTrajectory, i: int = 0) -> np.ndarray:
    p = msg.points[i]
    t, v, a = p.transforms[0].translation, p.velocities[0].linear, p.accelerations[0].linear
    return np.array([[t.x, t.y], [v.x, v.y], [a.x, a.y]])


def finite_reference(msg: MultiDOFJointTrajectory) -> bool:
    return all(np.all(np.isfinite(reference_state(msg, i))) for i in range(len(msg.points)))


def logged_at(node, monkeypatch, level: str) -> list[tuple[str, float | None]]:
    """What ``node`` logs at ``level`` ('info', 'warning', 'error') from now on, as (text,
    throttle_duration_sec) pairs: what reaches the log, throttling included (each line still
    goes to the real logger)."""
    logged: list[tuple[str, float | None]] = []
    real = node.get_logger()

    class Logger:
        def __getattr__(self, name):
            return getattr(real, name)

    def log(text, throttle_duration_sec=None):
        logged.append((text, throttle_duration_sec))
        getattr(real, level)(text)

    logger = Logger()
    setattr(logger, level, log)
    monkeypatch.setattr(node, 'get_logger', lambda: logger)
    return logged


# -- the node as its own process (the console script, as a user runs it) ----------------------

SCRIPT = FilePath(sys.executable).parent / 'walking_pattern_generator'
ENV = dict(os.environ, PYTHONUNBUFFERED='1', ROS_AUTOMATIC_DISCOVERY_RANGE='OFF')
FAST = ['-p', 'sampling_scheme:=constant', '-p', 'sub_intervals:=1']  # a quicker configure


def start(args: list[str]) -> subprocess.Popen:
    return subprocess.Popen([str(SCRIPT), '--ros-args', *args], stderr=subprocess.PIPE,
                            stdout=subprocess.DEVNULL, text=True, env=ENV)


def wait_for(proc: subprocess.Popen, text: str, lines: list[str]) -> bool:
    for line in proc.stderr:
        lines.append(line)
        if text in line:
            return True
    return False
