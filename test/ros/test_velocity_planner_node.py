"""The velocity_footstep_planner node in process: cmd_vel in, plans out (the standing one
first, then one per step), a command over the strides clamped and reported, a stale command
taken as zero, a bad one refused; its parameters from the generator's file."""

from __future__ import annotations

import math

from diagnostic_msgs.msg import DiagnosticStatus
from geometry_msgs.msg import Twist
from rclpy.parameter import Parameter

from lmpc_walking_ros.ros import conversions as cv
from lmpc_walking_ros.ros import interface as io
from lmpc_walking_ros.ros.diagnostics import values_of
from lmpc_walking_ros.ros.velocity_planner import VelocityFootstepPlanner
from ros import harness

START = 2 * cv.NS


def test_cmd_vel_to_plans_clamped_and_stale_commands():
    with harness.sim_clock(VelocityFootstepPlanner, Parameter('update_rate', value=0.0)) as sim:
        node, probe, spin_until = sim.node, sim.probe, sim.spin_until
        plans = []
        probe.create_subscription(io.FOOTSTEP_PLAN.type, io.FOOTSTEP_PLAN.name, plans.append,
                                  io.FOOTSTEP_PLAN.listener_qos(10))
        cmd = probe.create_publisher(io.CMD_VEL.type, io.CMD_VEL.name, 10)

        def at(t: float) -> None:
            sim.at(START + round(t * 1e9))

        def send(vx=0.0, vy=0.0, wz=0.0):
            msg, n = Twist(), node.received
            msg.linear.x, msg.linear.y, msg.angular.z = vx, vy, wz
            cmd.publish(msg)
            assert spin_until(lambda: node.received > n)

        at(0.0)
        assert node.get_parameter('single_support_duration').value == 0.7  # the file's T_s
        node.update()  # the standing plan, then nothing without a command
        assert spin_until(lambda: len(plans) == 1) and len(plans[0].poses) == 2
        at(0.5)
        assert node.update() is None
        send(0.6)  # beyond max_step_forward / T: clamped
        plan = node.update()
        assert plan is not None and len(plan) == 2 + 4 + 1  # the stance, 4 steps, closing
        assert spin_until(lambda: len(plans) == 2)
        stride = node.last_stride
        assert stride.clamped == ('vx',) and stride.applied.vx == 0.25 / 0.8
        status = node.diagnostic_status()
        assert status.level == DiagnosticStatus.WARN and 'max_step_forward' in status.message
        assert values_of(status)['clamped'] == 'vx'
        steps = [cv.stamp_ns(p.header.stamp) for p in plans[1].poses]
        assert steps[1] == START + round(1.3e9)  # start_duration after the command
        at(1.32)  # after footstep 1's touchdown: the next plan, for the (now stale) command
        assert node.command(node.get_clock().now().nanoseconds).is_zero
        plan = node.update()  # zero before the first lift-off: a step in place, then stand
        assert plan is not None and len(plan) == 3
        assert (plan[2].x, plan[2].y) == (plan[0].x, plan[0].y)  # (taken late, it still fits)
        bad, n = Twist(), node.refused
        bad.linear.x = math.nan
        cmd.publish(bad)
        assert spin_until(lambda: node.refused > n)
        assert 'non-finite' in node.diagnostic_status().message
        assert not node.set_parameters([Parameter('max_step_yaw', value=5.0)])[0].successful
        assert node.set_parameters([Parameter('steps_ahead', value=2)])[0].successful
        assert node.planner.steps_ahead == 2
