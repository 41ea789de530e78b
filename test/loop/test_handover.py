"""The plan handover rule (``loop/handover.py``): a new plan must keep the footsteps on the
ground where they are."""

from __future__ import annotations

import dataclasses

from core.problems import schedule_of
from lmpc_walking_ros.core.footsteps import FootstepPlan
from lmpc_walking_ros.core.params import WalkingParams
from lmpc_walking_ros.core.plans import default_plan
from lmpc_walking_ros.loop.handover import handover_error


def test_handover_rule():
    plan = default_plan()
    params = WalkingParams()
    cur = schedule_of(plan, params)
    later = FootstepPlan([s if i < 2 else dataclasses.replace(s, x=s.x + 0.05)
                          for i, s in enumerate(plan.footsteps)])
    later_s = schedule_of(later, params)
    assert handover_error(cur, later_s, 1.0, 0.01, 0.05) is None  # SS1: foot 1 kept
    # at t = 1.7 s footstep 2 is on the ground (double support 1-2): moving it is refused
    assert 'moves a foot' in handover_error(cur, later_s, 1.65, 0.01, 0.05)
    turned = FootstepPlan([dataclasses.replace(s, yaw=s.yaw + 0.1) if i == 1 else s
                           for i, s in enumerate(plan.footsteps)])
    turned_s = schedule_of(turned, params)
    assert 'deg' in handover_error(cur, turned_s, 1.0, 0.01, 0.05)
    early = FootstepPlan([dataclasses.replace(s, time=s.time - 0.2) if i >= 2 else s
                          for i, s in enumerate(plan.footsteps)])
    early_s = schedule_of(early, params)
    assert 'new plan says DS1-2' in handover_error(cur, early_s, 1.45, 0.01, 0.05)
