"""The simulated robot on its own clock (simulated_robot): it integrates up to the clock,
follows a reference's previewed points when no new reference comes, asks no unbounded jerk of
a late reference, and a push parameter pushes it."""

from __future__ import annotations

import numpy as np
from rclpy.parameter import Parameter

from lmpc_walking_ros.ros import conversions as cv
from lmpc_walking_ros.ros import interface as io
from lmpc_walking_ros.ros.messages import trajectory_msg
from lmpc_walking_ros.ros.sim_robot import StandaloneRobot
from ros import harness

T0 = 3 * cv.NS
MS = 1_000_000


def test_standalone_robot_on_its_clock():
    with harness.sim_clock(StandaloneRobot, Parameter('start_y', value=0.1)) as sim:
        robot, probe, spin_until = sim.node, sim.probe, sim.spin_until
        states = []
        probe.create_subscription(io.COM_STATE.type, io.COM_STATE.name, states.append,
                                  io.COM_STATE.listener_qos(50))
        refs = probe.create_publisher(io.COM_REFERENCE.type, io.COM_REFERENCE.name,
                                      io.COM_REFERENCE.qos)

        def at(ns: int) -> None:
            sim.at(ns)
            robot.step_to_now()

        at(T0)
        assert robot.now_ns == T0 and np.allclose(robot.state[0], [0.0, 0.1])
        assert spin_until(lambda: states) and cv.state_from_msg(states[-1])[0] == T0
        # a reference: point 0 in 5 ms, then previewed points at 20, 40, 60 ms
        accs = [np.array([0.2, 0.0]), np.array([0.4, 0.1]), np.array([0.6, 0.2]),
                np.array([0.6, 0.3])]
        points = []
        for off, a in zip((5, 20, 40, 60), accs, strict=True):
            s = np.zeros((3, 2))
            s[2] = a
            points.append((off * MS, s))
        n = robot.references
        refs.publish(trajectory_msg(T0, 'world', 'com', 0.814, points))
        assert spin_until(lambda: robot.references > n)
        at(T0 + 40 * MS)  # no new reference: it follows the preview
        assert robot.now_ns == T0 + 40 * MS
        assert np.allclose(robot.state[2], accs[2], atol=1e-9)
        at(T0 + 100 * MS)  # past the preview: the acceleration held
        assert np.allclose(robot.state[2], accs[3], atol=1e-9)
        # a late reference (its point 0 already past): reached over a control period at least
        late = [(5 * MS, np.array([[0.0, 0.0], [0.0, 0.0], [1.6, 0.3]]))]
        n = robot.references
        refs.publish(trajectory_msg(T0 + 90 * MS, 'world', 'com', 0.814, late))
        assert spin_until(lambda: robot.references > n)
        assert np.all(np.abs(robot.jerk) <= np.abs(late[0][1][2] - accs[3]) / 0.005 + 1e-9)
        before = robot.state[1].copy()
        assert robot.set_parameters([Parameter('push', value=[0.0, -0.1])])[0].successful
        assert np.allclose(robot.state[1] - before, [0.0, -0.1])
        assert not robot.set_parameters([Parameter('push', value=[1.0])])[0].successful
