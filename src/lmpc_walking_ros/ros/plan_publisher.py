"""A footstep-plan publisher: ``core.plans.default_plan()`` (or any plan) as a ``nav_msgs/Path``
on ``footstep_plan``, reliable and transient local, so a generator started later still gets it.

    default_plan_publisher --ros-args -p start_delay:=1.0 -p frame_id:=world
"""

from __future__ import annotations

from typing import Any

from nav_msgs.msg import Path
from rcl_interfaces.msg import FloatingPointRange, ParameterDescriptor
from rclpy.node import Node

from ..core.footsteps import FootstepPlan
from ..core.plans import default_plan
from . import conversions as cv
from .interface import FOOTSTEP_PLAN


class PlanPublisher(Node):
    """Publishes a plan whose time 0 is ``start_ns`` (ROS time)."""

    def __init__(self, node_name: str = 'plan_publisher', **kwargs: Any) -> None:
        super().__init__(node_name, **kwargs)
        self.declare_parameter('frame_id', 'world', ParameterDescriptor(
            description='world frame of the plan'))
        self.declare_parameter('start_delay', 1.0, ParameterDescriptor(
            description='the plan starts this long [s] after the node', floating_point_range=[
                FloatingPointRange(from_value=0.0, to_value=3600.0, step=0.0)]))
        self.pub = self.create_publisher(FOOTSTEP_PLAN.type, FOOTSTEP_PLAN.name,
                                         FOOTSTEP_PLAN.qos)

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


def main(args: list[str] | None = None) -> int:
    from .main import run

    return run(PlanPublisher, args, start=lambda node: node.publish_default())
