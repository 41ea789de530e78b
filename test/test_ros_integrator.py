"""What a robot team's integrator does to the node around its topics: the ROS clock going back
(a simulator reset), parameters as the ``ros2 param`` command line sends them (a dump loaded
back), start-up under a log directory it cannot write."""

from __future__ import annotations

from diagnostic_msgs.msg import DiagnosticStatus

from lmpc_walking_ros.core.plans import default_plan
from ros_harness import EPOCH, Harness, finite_reference


def test_ros_time_going_back_drops_the_walk():
    """A simulator reset sets /clock back: the loop skipped every tick until the clock passed
    its last instant again (silent, diagnostics OK), then walked the old plan from there. The
    walk is now dropped as by cleanup and configure, with an ERROR, and a plan stamped on the
    new time line walks."""
    h = Harness()
    try:
        node = h.node
        h.send_plan(default_plan())
        for k in range(50):
            h.tick(k)
        n = len(h.got['com_reference'])
        engine = node.engine
        assert not node.tick(EPOCH + 10 * h.period_ns)  # 39 periods back
        assert node.epoch_ns is None and node.controller is None and node.engine is engine
        h.spin()
        assert len(h.got['com_reference']) == n
        status = h.diagnostics()
        assert status.level == DiagnosticStatus.ERROR
        assert 'ROS time went back by 0.780 s' in status.message, status.message
        h.send_plan(default_plan(), start_ns=EPOCH + 10 * h.period_ns)
        for k in range(10, 20):
            assert finite_reference(h.tick(k))
        assert node.controller is not None and node.stats.callback_errors == 0
    finally:
        h.close()
