"""The ``velocity_footstep_planner`` node: ``cmd_vel`` (``geometry_msgs/Twist``) in,
``footstep_plan`` out, a few steps ahead, re-planned at every touchdown so that the walking
pattern generator takes each plan; a zero (or stale) command stops the robot in double
support. A thin layer over ``core.velocity_planner.VelocityPlanner``; its parameters are
:data:`SPECS`, T_s and T_d under the generator's names, so one parameters file serves both
nodes.

    ros2 run lmpc_walking_ros velocity_footstep_planner --ros-args \\
        --params-file config/hrp2.yaml -p max_step_forward:=0.2
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

from diagnostic_msgs.msg import DiagnosticStatus
from geometry_msgs.msg import Twist
from rcl_interfaces.msg import SetParametersResult
from rclpy.node import Node
from rclpy.parameter import Parameter

from ..core.errors import InputError
from ..core.footsteps import FootstepPlan
from ..core.params import GaitTiming
from ..core.velocity_planner import Command, Stride, StrideLimits, VelocityPlanner
from ..loop.settings import WALKING_SPECS, Spec, default_values
from ..loop.stats import Health, Report
from . import conversions as cv
from . import interface as io
from .diagnostics import diagnostic_array, diagnostic_status
from .parameters import descriptor
from .share import params_file

NODE_NAME = 'velocity_footstep_planner'
_LIMITS = ('step_width', 'max_step_forward', 'max_step_backward', 'max_step_lateral',
           'max_step_yaw')

# the node's parameters: (default, spec); T_s, T_d and world_frame default to the shipped
# parameters file's, like the generator's
SPECS: dict[str, tuple[Any, Spec]] = {
    'single_support_duration': (None, dataclasses.replace(
        WALKING_SPECS['single_support_duration'], description="T_s [s]: the generator's "
        '(read from the same parameters file)', rebuild=False, read_only=True)),
    'double_support_duration': (None, dataclasses.replace(
        WALKING_SPECS['double_support_duration'], description="T_d [s]: the generator's",
        rebuild=False, read_only=True)),
    'world_frame': (None, Spec(str, "frame of the plan (the generator's world_frame)",
                               read_only=True)),
    'step_width': (0.19, Spec(float, 'distance between the feet across the walking frame [m]',
                              0.05, 1.0)),
    'max_step_forward': (0.25, Spec(float, "the walking frame's advance per step, forward [m]; "
                                    'a faster vx is clamped (WARN)', 0.0, 1.0)),
    'max_step_backward': (0.10, Spec(float, 'the same, backward [m]', 0.0, 1.0)),
    'max_step_lateral': (0.10, Spec(float, "the leading foot's sideways step beyond step_width "
                                    '[m] (2 vy T, every other step)', 0.0, 0.5)),
    'max_step_yaw': (0.40, Spec(float, "the leading foot's turn per step [rad] (2 wz T, every "
                                'other step)', 0.0, 1.5)),
    'steps_ahead': (4, Spec(int, 'steps planned with the command (then a closing step)', 1,
                            20)),
    'start_duration': (0.8, Spec(float, 'from a stop, the first touchdown comes this long [s] '
                                 'after the command (the CoM shifts over the stance foot)',
                                 0.05, 10.0)),
    'start_x': (0.0, Spec(float, "the standing stance's centre, x [m] (the robot's start)",
                          read_only=True)),
    'start_y': (0.0, Spec(float, 'the same, y [m]', read_only=True)),
    'start_yaw': (0.0, Spec(float, "the standing stance's heading [rad]", -math.pi, math.pi,
                            read_only=True)),
    'cmd_timeout': (0.5, Spec(float, 'a cmd_vel older than this [s] counts as zero: the robot '
                              'stops', 0.01, 60.0)),
    'update_rate': (50.0, Spec(float, 'rate [Hz] at which it checks for a touchdown or a '
                               'command; 0: its owner calls update()', 0.0, 1000.0,
                               read_only=True)),
    'diagnostics_rate': (1.0, Spec(float, 'rate [Hz] of /diagnostics', 0.1, 100.0,
                                   read_only=True)),
}


class VelocityFootstepPlanner(Node):
    """cmd_vel -> footstep_plan, one plan per step (see the module's docstring)."""

    def __init__(self, node_name: str = NODE_NAME, **kwargs: Any) -> None:
        super().__init__(node_name, **kwargs)
        defaults = planner_defaults()
        self.declare_parameters('', [(name, defaults[name], descriptor(name, spec))
                                     for name, (_, spec) in SPECS.items()])
        self.add_on_set_parameters_callback(self._on_set_parameters)
        p = self._values()
        self.planner = VelocityPlanner(
            GaitTiming(p['single_support_duration'], p['double_support_duration']),
            self._limits(p), p['steps_ahead'], p['start_duration'],
            (p['start_x'], p['start_y'], p['start_yaw']))
        self.frame = p['world_frame']
        self.timeout_ns = round(p['cmd_timeout'] * 1e9)
        self.pub = self.create_publisher(io.PLANNER_PLAN.type, io.PLANNER_PLAN.name,
                                         io.PLANNER_PLAN.qos)
        d = io.PLANNER_DIAGNOSTICS
        self.diagnostics_pub = self.create_publisher(d.type, d.name, d.qos)
        self.create_subscription(io.CMD_VEL.type, io.CMD_VEL.name, self._on_cmd_vel,
                                 io.CMD_VEL.qos)
        self.epoch_ns: int | None = None  # ROS time of t = 0 on the planner's axis
        self._command = Command()
        self._command_ns: int | None = None
        self.received = 0  # cmd_vel messages taken in
        self.refused = 0
        self.published = 0  # plans
        self.clamped = 0  # updates whose command was clamped
        self.last_stride: Stride | None = None
        self._last_reason = ''
        self._clamped_window = 0
        if p['update_rate'] > 0.0:
            self.create_timer(1.0 / p['update_rate'], self.update)
        self.create_timer(1.0 / p['diagnostics_rate'], self.publish_diagnostics)

    # -- parameters ----------------------------------------------------------------------------

    def _values(self) -> dict[str, Any]:
        return {name: self.get_parameter(name).value for name in SPECS}

    @staticmethod
    def _limits(p: dict[str, Any]) -> StrideLimits:
        return StrideLimits(**{k: p[k] for k in _LIMITS})

    def _on_set_parameters(self, params: list[Parameter]) -> SetParametersResult:
        mine = {p.name: p.value for p in params if p.name in SPECS}
        if not mine:
            return SetParametersResult(successful=True)
        p = self._values() | mine
        try:
            self.planner.tune(self._limits(p), p['steps_ahead'], p['start_duration'])
        except InputError as exc:
            return SetParametersResult(successful=False, reason=str(exc))
        self.timeout_ns = round(p['cmd_timeout'] * 1e9)
        return SetParametersResult(successful=True)

    # -- inputs and the update -----------------------------------------------------------------

    def _on_cmd_vel(self, msg: Twist) -> None:
        self.received += 1
        cmd = Command(float(msg.linear.x), float(msg.linear.y), float(msg.angular.z))
        if not all(math.isfinite(v) for v in (cmd.vx, cmd.vy, cmd.wz)):
            self.refused += 1
            self._last_reason = f'cmd_vel refused: non-finite {cmd}'
            self.get_logger().error(self._last_reason, throttle_duration_sec=1.0)
            return
        self._command, self._command_ns = cmd, self.get_clock().now().nanoseconds

    def command(self, now_ns: int) -> Command:
        """The newest command, or zero if there is none or it is older than cmd_timeout."""
        if self._command_ns is None or now_ns - self._command_ns > self.timeout_ns:
            return Command()
        return self._command

    def update(self) -> FootstepPlan | None:
        """Check for a touchdown or a command from a stop and publish the plan it makes (the
        standing plan on the first call); returns what was published."""
        now = self.get_clock().now().nanoseconds
        if now <= 0:  # simulated time not started yet
            return None
        if self.epoch_ns is None:
            self.epoch_ns = now
            return self._publish(self.planner.plan, now)
        plan, stride = self.planner.update((now - self.epoch_ns) * 1e-9, self.command(now))
        self.last_stride = stride
        if stride.clamped:
            self.clamped += 1
            self._clamped_window += 1
            self.get_logger().warning(f'cmd_vel clamped: {stride.reason}',
                                      throttle_duration_sec=2.0)
        return None if plan is None else self._publish(plan, now)

    def _publish(self, plan: FootstepPlan, now: int) -> FootstepPlan:
        self.pub.publish(cv.path_from_plan(plan, self.epoch_ns, self.frame, stamp=now))
        self.published += 1
        return plan

    # -- diagnostics ---------------------------------------------------------------------------

    def diagnostic_status(self) -> DiagnosticStatus:
        now = self.get_clock().now().nanoseconds
        t = (now - self.epoch_ns) * 1e-9 if self.epoch_ns is not None else 0.0
        s = self.last_stride
        state = 'walking' if self.planner.walking(t) else 'standing'
        level, message = Health.OK, state
        if self._clamped_window and s is not None and s.clamped:
            level, message = Health.WARN, f'{state}; cmd_vel clamped: {s.reason}'
        elif self._clamped_window:
            level, message = Health.WARN, f'{state}; cmd_vel was clamped since the last report'
        if self.refused and self._last_reason:
            level = Health.WARN
            message += f'; {self._last_reason}'
        self._clamped_window = 0

        def three(c: Command | None) -> str:
            return 'none' if c is None else f'{c.vx:.3f}, {c.vy:.3f}, {c.wz:.3f}'

        values = {
            'state': state,
            'command (vx, vy, wz)': three(self.command(now)),
            'applied (vx, vy, wz)': three(s.applied if s else None),
            'clamped': ', '.join(s.clamped) if s and s.clamped else 'no',
            'clamped updates total': str(self.clamped),
            'plans published': str(self.published),
            'cmd_vel received': str(self.received),
            'cmd_vel refused': str(self.refused),
            'footsteps in the plan': str(len(self.planner.plan)),
        }
        name = self.get_fully_qualified_name()
        return diagnostic_status(Report(level, message, values),
                                 f'{name}: velocity footstep planner', name)

    def publish_diagnostics(self) -> None:
        self.diagnostics_pub.publish(diagnostic_array(self.get_clock().now().to_msg(),
                                                      self.diagnostic_status()))


def planner_defaults() -> dict[str, Any]:
    """Name -> default: T_s, T_d and world_frame from the shipped parameters file (the
    generator's values), the others the table's."""
    shipped = default_values(params_file())
    return {name: shipped[name] if default is None else default
            for name, (default, _) in SPECS.items()}


def main(args: list[str] | None = None) -> int:
    """The ``velocity_footstep_planner`` console script."""
    from .main import parse_cli, run

    defaults = planner_defaults()
    parse_cli(NODE_NAME, __doc__, args, topics=io.PLANNER_TOPICS,
              parameters={name: (defaults[name], spec) for name, (_, spec) in SPECS.items()})
    return run(VelocityFootstepPlanner, args)
