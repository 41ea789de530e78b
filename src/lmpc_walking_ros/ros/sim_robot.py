"""A simulated robot node: the core's LIP integrated at 1 ms (``LipSimulator``), tracking
``com_reference`` and publishing ``com_state``.

Tracking: on each reference it applies the constant jerk that takes its CoM acceleration to
the reference acceleration at the reference's point 0 time (the piecewise-constant jerk of
the pattern generator, when the robot is where the generator thinks); if no new reference
comes by then (a stalled generator), it follows the reference's previewed points (the jerk
from one's acceleration to the next's), then holds its acceleration.

:class:`SimulatedRobot` is stepped by its owner (:meth:`advance`, :meth:`publish_state`), so a
demo's run is deterministic; :class:`StandaloneRobot`, the
``simulated_robot`` console script, runs on its own clock (ROS time, or ``/clock`` with
``use_sim_time``): every control period it integrates up to now and publishes its state.

    ros2 run lmpc_walking_ros simulated_robot --ros-args --params-file config/hrp2.yaml
    ros2 param set /simulated_robot push "[0.0, -0.1]"   # a push: the CoM velocity jumps
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from typing import Any

import numpy as np
from rcl_interfaces.msg import SetParametersResult
from rclpy.node import Node
from rclpy.parameter import Parameter
from trajectory_msgs.msg import MultiDOFJointTrajectory

from ..core.errors import InputError
from ..core.lip import Array
from ..core.params import LipParams
from ..core.simulation import LipSimulator, Push
from ..loop.settings import SPECS, WALKING_SPECS, Spec, default_values
from . import conversions as cv
from .interface import COM_REFERENCE, COM_STATE, QUIET_PUBLISHER, QUIET_SUBSCRIPTION
from .parameters import descriptor
from .share import params_file


class SimulatedRobot(Node):
    """The LIP robot of the demo and tests."""

    def __init__(self, lip: LipParams, state: Array, t0_ns: int = 0, dt: float = 1e-3,
                 pushes: Sequence[Push] = (), frame_id: str = 'world',
                 node_name: str = 'simulated_robot',
                 **kwargs: Any) -> None:
        super().__init__(node_name, **kwargs)
        self.t0_ns = t0_ns
        self.dt_ns = round(dt * 1e9)
        # the simulator's time is seconds after t0_ns, like the generator's axis
        self.sim = LipSimulator(lip, state, 0.0, dt, pushes)
        self.frame_id = frame_id
        self.height = lip.com_height  # the LIP's CoM stays at its height
        self.jerk = np.zeros(2)
        self.references = 0
        self.last_reference_ns: int | None = None
        self.refused = 0
        # no default QoS-event handlers: each one costs every executor wait
        self.pub = self.create_publisher(COM_STATE.type, COM_STATE.name, COM_STATE.qos,
                                         event_callbacks=QUIET_PUBLISHER)
        self.create_subscription(COM_REFERENCE.type, COM_REFERENCE.name, self._on_reference,
                                 COM_REFERENCE.qos, event_callbacks=QUIET_SUBSCRIPTION)
        self.steps = 0
        # [s] the shortest time to reach a reference's acceleration (a reference that arrives
        # late on a robot with its own clock must not ask for an unbounded jerk)
        self.min_horizon = 0.0
        self._ahead: list[tuple[int, Array]] = []  # (time [ns], acceleration) after point 0
        self._until_ns: int | None = None  # when the jerk in force reaches its point

    @property
    def now_ns(self) -> int:
        """Simulated time [ns] (ROS time)."""
        return self.t0_ns + self.steps * self.dt_ns

    @property
    def state(self) -> Array:
        return self.sim.state

    def _on_reference(self, msg: MultiDOFJointTrajectory) -> None:
        try:
            stamp, offset, ref = cv.reference_from_msg(msg)
        except InputError as exc:
            self.refused += 1
            self.get_logger().error(f'com_reference refused: {exc}')
            return
        remaining = max((stamp + offset - self.now_ns) * 1e-9, self.min_horizon)
        if remaining > 1e-9:
            self.jerk = (ref[2] - self.sim.state[2]) / remaining
        self._until_ns = stamp + offset
        self._ahead = [(stamp + cv.duration_ns(p.time_from_start),
                        np.array([p.accelerations[0].linear.x, p.accelerations[0].linear.y]))
                       for p in msg.points[1:] if p.accelerations]
        self.references += 1
        self.last_reference_ns = stamp

    def advance(self) -> None:
        """One step of dt with the jerk in force (and the pushes due)."""
        if self._until_ns is not None and self.now_ns >= self._until_ns:
            self._next_segment()
        self.sim.advance(self.jerk, self.dt_ns * 1e-9)
        self.steps += 1

    def _next_segment(self) -> None:
        """Past the point the jerk was for: on to the next previewed point, else hold the
        acceleration (zero jerk)."""
        while self._ahead and self._ahead[0][0] <= self.now_ns:
            self._ahead.pop(0)
        if self._ahead:
            t, acc = self._ahead[0]
            self.jerk = (acc - self.sim.state[2]) / ((t - self.now_ns) * 1e-9)
            self._until_ns = t
        else:
            self.jerk = np.zeros(2)
            self._until_ns = None

    def publish_state(self) -> None:
        self.pub.publish(cv.trajectory_cdr(self.now_ns, self.frame_id, 'com', self.height,
                                           [(0, self.sim.measure())]))


# the standalone robot's parameters: (default, spec); the LIP and the control period's under
# the generator's names, from the same parameters file
def _robot_specs() -> dict[str, tuple[Any, Spec]]:
    shipped = default_values(params_file())
    own = {
        'start_x': (0.0, Spec(float, 'initial CoM x [m], at rest (the middle of the first '
                              'stance: 0 for the default plan and the velocity planner)',
                              read_only=True)),
        'start_y': (0.0, Spec(float, 'initial CoM y [m]', read_only=True)),
        'push': ([0.0, 0.0], Spec(list, 'setting it pushes the robot: the CoM velocity jumps '
                                  'by [vx, vy] [m/s] at once')),
    }
    walking = {n: (shipped[n], dataclasses.replace(WALKING_SPECS[n], rebuild=False,
                                                   read_only=True))
               for n in ('com_height', 'gravity', 'sampling_period', 'sub_intervals')}
    frame = {'world_frame': (shipped['world_frame'], dataclasses.replace(
        SPECS['world_frame'], read_only=True))}
    return walking | frame | own


class StandaloneRobot(SimulatedRobot):
    """The simulated robot on its own clock (the ``simulated_robot`` console script)."""

    def __init__(self, node_name: str = 'simulated_robot', **kwargs: Any) -> None:
        super().__init__(LipParams(), np.zeros((3, 2)), node_name=node_name, **kwargs)
        specs = _robot_specs()
        self.declare_parameters('', [(n, d, descriptor(n, s)) for n, (d, s) in specs.items()])
        p = {n: self.get_parameter(n).value for n in specs}
        state = np.zeros((3, 2))
        state[0] = (p['start_x'], p['start_y'])
        self.sim = LipSimulator(LipParams(p['com_height'], p['gravity']), state, 0.0,
                                self.dt_ns * 1e-9)
        self.frame_id = p['world_frame']
        self.t0_ns = None  # set by the first timer callback (simulated time may start late)
        self.add_on_set_parameters_callback(self._on_push)
        period = p['sampling_period'] / p['sub_intervals']
        self.min_horizon = period
        self.create_timer(period, self.step_to_now)

    @property
    def now_ns(self) -> int:
        return (self.t0_ns or 0) + self.steps * self.dt_ns

    def _on_push(self, params: list[Parameter]) -> SetParametersResult:
        for p in params:
            if p.name == 'push':
                v = [float(x) for x in p.value]
                if len(v) != 2 or not all(math.isfinite(x) for x in v):
                    return SetParametersResult(successful=False,
                                               reason=f'push must be [vx, vy], got {v}')
                self.sim.state[1] += v
                self.get_logger().info(f'pushed: CoM velocity + {v} m/s')
        return SetParametersResult(successful=True)

    def step_to_now(self) -> None:
        """Integrate (1 ms steps, the held jerk) up to the clock's now and publish the state."""
        now = self.get_clock().now().nanoseconds
        if now <= 0:
            return
        if self.t0_ns is None:
            self.t0_ns = now
        steps = min((now - self.now_ns) // self.dt_ns, 1000)  # at most 1 s after a stall
        for _ in range(max(steps, 0)):
            self.advance()
        if self.now_ns < now - 1000 * self.dt_ns:  # a long stall: resume from now
            self.t0_ns = now - self.steps * self.dt_ns
        self.publish_state()


def main(args: list[str] | None = None) -> int:
    """The ``simulated_robot`` console script."""
    from .main import parse_cli, run

    parse_cli('simulated_robot', __doc__, args, topics=(
        dataclasses.replace(COM_REFERENCE, direction='in', content='tracked: the jerk that '
                            "reaches point 0's acceleration at its time"),
        dataclasses.replace(COM_STATE, direction='out', content='its LIP state every control '
                            'period, stamped with its clock')),
        parameters={n: (d, s) for n, (d, s) in _robot_specs().items()})
    return run(StandaloneRobot, args)
