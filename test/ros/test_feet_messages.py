"""The node's feet: foot_references and support_state every tick with com_reference, on the
plan's footsteps, continuous across a new plan mid-swing; off with publish_feet false."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
from rclpy.parameter import Parameter

from lmpc_walking_ros.core.feet import support_state
from lmpc_walking_ros.core.footsteps import LEFT, FootstepPlan
from lmpc_walking_ros.core.plans import default_plan
from lmpc_walking_ros.ros import conversions as cv
from ros.harness import Harness


def test_feet_and_support_every_tick_continuous_across_a_new_plan():
    h = Harness({'left_foot_frame': 'l_sole', 'right_foot_frame': 'r_sole'})
    try:
        plan = default_plan()
        h.send_plan(plan)
        for k in range(60):  # to t = 1.2 s: single support on footstep 1 (the right foot)
            h.tick(k)
        steps = list(plan.footsteps)  # footstep 2 (in the air) moves 4 cm forward
        steps[2] = dataclasses.replace(steps[2], x=steps[2].x + 0.04)
        new = FootstepPlan(steps)
        h.send_plan(new)
        for k in range(60, 90):  # past its touchdown at 1.6 s
            h.tick(k)
        assert h.spin_until(lambda: len(h.got['support_state']) == 90)
        assert h.node.controller.plan[2].x == new[2].x and h.node.stats.refused == 0
        com, feet = h.got['com_reference'], h.got['foot_references']
        assert len(feet) == len(com) == 90
        period = h.period_ns
        points = []
        for c, f, s in zip(com, feet, h.got['support_state'], strict=True):
            assert f.header == c.header and f.joint_names == ['l_sole', 'r_sole']
            assert [p.time_from_start for p in f.points] == [p.time_from_start
                                                             for p in c.points]
            offsets, samples = cv.feet_from_msg(f)
            points.append(samples[0])
            t = (cv.stamp_ns(c.header.stamp) + offsets[0] - h.node.epoch_ns) * 1e-9
            kind, left = cv.support_from_msg(s)
            expected = support_state(h.node.controller.schedule, t)
            assert kind == expected.kind and math.isclose(left, expected.time_left,
                                                          abs_tol=1e-6)
        points = np.array(points)  # (90, 3, 2, 4): point 0 of every tick
        # the stance foot (right, on footstep 1) stays put; the left lands on the new footstep
        right = points[:, 0, 1]
        assert np.abs(right[:75] - [plan[1].x, plan[1].y, 0.0, plan[1].yaw]).max() < 1e-12
        land = round(new[2].time * 1e9 / period) - 1  # the tick whose point 0 is touchdown
        assert np.allclose(points[land, 0, 0], [new[2].x, new[2].y, 0.0, new[2].yaw],
                           atol=1e-9)
        assert np.abs(points[land, 1:, 0]).max() < 1e-9
        # continuous across the handover (tick 60): steps of point 0 bounded by the motion
        dt = period * 1e-9
        step = np.abs(np.diff(points[:, 0, 0, :3], axis=0))
        speed = np.abs(points[:, 1, 0, :3]).max(axis=0)
        assert np.all(step <= 1.05 * speed * dt + 1e-12)
        dv = np.abs(np.diff(points[:, 1, 0, :3], axis=0))
        assert np.all(dv <= 1.05 * np.abs(points[:, 2, 0, :3]).max(axis=0) * dt + 1e-12)
        assert plan.sides[2] == LEFT and points[:, 0, 0, 2].max() > 0.04  # it did swing
        # RViz markers of the feet, the CoM and the ZMP at the visualisation rate
        h.node.publish_visualization()
        assert h.spin_until(lambda: len(h.got['reference_markers']) > 0)
        marks = h.got['reference_markers'][-1].markers
        assert sorted((m.ns, m.id) for m in marks) == [('com', 0), ('feet', 0), ('feet', 1),
                                                       ('zmp', 0)]
        # off: no feet, the CoM as before
        assert h.node.set_parameters([Parameter('publish_feet', value=False)])[0].successful
        n = len(feet)
        h.tick(90)
        h.spin()
        assert len(h.got['foot_references']) == n and len(com) == 91
    finally:
        h.close()
