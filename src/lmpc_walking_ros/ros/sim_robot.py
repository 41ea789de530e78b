"""A simulated robot node: the core's LIP integrated at 1 ms (``LipSimulator``), tracking
``com_reference`` and publishing ``com_state``.

Tracking: on each reference it applies the constant jerk that takes its CoM acceleration to
the reference acceleration at the reference's point 0 time (the piecewise-constant jerk of
the pattern generator, when the robot is where the generator thinks), and holds it until the
next reference. Its owner steps it (:meth:`advance`, :meth:`publish_state`), so a run is
deterministic.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from rclpy.node import Node
from trajectory_msgs.msg import MultiDOFJointTrajectory

from ..core.errors import InputError
from ..core.lip import Array
from ..core.params import LipParams
from ..core.simulation import LipSimulator, Push
from . import conversions as cv
from .interface import COM_REFERENCE, COM_STATE, QUIET_PUBLISHER, QUIET_SUBSCRIPTION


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
        remaining = (stamp + offset - self.now_ns) * 1e-9
        if remaining > 1e-9:
            self.jerk = (ref[2] - self.sim.state[2]) / remaining
        self.references += 1
        self.last_reference_ns = stamp

    def advance(self) -> None:
        """One step of dt with the held jerk (and the pushes due)."""
        self.sim.advance(self.jerk, self.dt_ns * 1e-9)
        self.steps += 1

    def publish_state(self) -> None:
        self.pub.publish(cv.trajectory_cdr(self.now_ns, self.frame_id, 'com', self.height,
                                           [(0, self.sim.measure())]))
