"""A footstep-plan publisher: the demo's default plan (``core.plans.default_plan()``: a dozen
steps, four straight, six turning left, two straight, a closing stance) as a ``nav_msgs/Path``
on ``footstep_plan``, reliable and transient local, once the generator subscribes (with
``wait_for_subscriber``); the walk starts ``start_delay`` seconds after it is published.

    ros2 run lmpc_walking_ros default_plan_publisher --ros-args -p start_delay:=1.0 \
        -p frame_id:=world
"""

from __future__ import annotations

import dataclasses
from typing import Any

from nav_msgs.msg import Path
from rclpy.node import Node

from ..core.footsteps import FootstepPlan
from ..core.plans import default_plan
from ..loop.settings import Spec
from . import conversions as cv
from .interface import FOOTSTEP_PLAN
from .parameters import descriptor

PARAMETERS = {  # name: (default, spec)
    'frame_id': ('world', Spec(str, 'world frame of the plan')),
    'start_delay': (1.0, Spec(float, 'the plan starts this long [s] after it is published',
                              0.0, 3600.0)),
    'wait_for_subscriber': (True, Spec(bool, 'publish once footstep_plan has a subscriber '
                                       '(the generator, configured), so that the walk does '
                                       'not start in the past')),
}


class PlanPublisher(Node):
    """Publishes a plan whose time 0 is ``start_ns`` (ROS time)."""

    def __init__(self, node_name: str = 'plan_publisher', **kwargs: Any) -> None:
        super().__init__(node_name, **kwargs)
        self.declare_parameters('', [(n, d, descriptor(n, spec))
                                     for n, (d, spec) in PARAMETERS.items()])
        self.pub = self.create_publisher(FOOTSTEP_PLAN.type, FOOTSTEP_PLAN.name,
                                         FOOTSTEP_PLAN.qos)
        self._waiting = None

    def publish_plan(self, plan: FootstepPlan, start_ns: int,
                     stamp_ns: int | None = None) -> Path:
        """Publish ``plan`` with footstep times counted from ``start_ns``, stamped
        ``stamp_ns`` (default: now); returns the message."""
        frame = self.get_parameter('frame_id').value
        msg = cv.path_from_plan(plan, start_ns, frame)
        stamp = self.get_clock().now().nanoseconds if stamp_ns is None else stamp_ns
        msg.header.stamp = cv.time_msg(stamp)
        self.pub.publish(msg)
        self.get_logger().info(f'published a plan of {len(plan)} footsteps starting at '
                               f'{start_ns * 1e-9:.3f} s')
        return msg

    def publish_default(self) -> Path:
        delay = self.get_parameter('start_delay').value
        start = self.get_clock().now().nanoseconds + round(delay * 1e9)
        return self.publish_plan(default_plan(), start)

    def publish_when_subscribed(self) -> None:
        """Publish the default plan now, or (``wait_for_subscriber``) once ``footstep_plan``
        has a subscriber."""
        if not self.get_parameter('wait_for_subscriber').value:
            self.publish_default()
            return
        self.get_logger().info('waiting for a subscriber to footstep_plan')

        def check() -> None:
            if self.pub.get_subscription_count() > 0 and self.get_clock().now().nanoseconds:
                self.destroy_timer(self._waiting)
                self.publish_default()

        self._waiting = self.create_timer(0.1, check)


def main(args: list[str] | None = None) -> int:
    """The ``default_plan_publisher`` console script."""
    from .main import parse_cli, run

    parse_cli('default_plan_publisher', __doc__, args, parameters=PARAMETERS,
              topics=(dataclasses.replace(FOOTSTEP_PLAN, direction='out'),))
    return run(PlanPublisher, args, start=lambda node: node.publish_when_subscribed())
