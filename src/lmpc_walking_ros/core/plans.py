"""Footstep plans for demos, tests and benchmarks: straight and turning walks."""

from __future__ import annotations

import math
from collections.abc import Sequence

from .footsteps import Footstep, FootstepPlan
from .params import GaitTiming


def walking_plan(steps: int, stride: float = 0.2, width: float = 0.19,
                 turn: float | Sequence[float] = 0.0, timing: GaitTiming | None = None,
                 first_touchdown: float = 0.8, start_time: float = 0.0,
                 left_first: bool = True) -> FootstepPlan:
    """A walk of ``steps`` steps from a standing stance, closed by a final side-by-side stance.

    The walking frame advances by ``stride`` [m] and turns by ``turn`` [rad] per step (one
    value, or one per step); feet
    sit ``width`` [m] apart across it. Footsteps 0 and 1 are the initial stance (on the ground
    at ``start_time``); footstep 1's touchdown ``start_time + first_touchdown`` ends the
    initial double support (the CoM shifts during it), then one touchdown every T_s + T_d.
    The last footstep closes the stance beside the previous one.
    """
    timing = timing or GaitTiming()
    if steps < 1:
        raise ValueError(f'steps must be >= 1, got {steps}')
    turns = [float(turn)] * steps if isinstance(turn, (int, float)) else list(turn)
    if len(turns) != steps:
        raise ValueError(f'{len(turns)} turns for {steps} steps')
    period = timing.step_period
    side = 1.0 if left_first else -1.0  # +1: the swing foot is the left one
    x = y = heading = 0.0

    def place(s: float, t: float) -> Footstep:
        off = s * width / 2.0
        return Footstep(x - off * math.sin(heading), y + off * math.cos(heading), heading, t)

    t1 = start_time + first_touchdown
    # footstep 0 is the foot that swings first; footstep 1 carries the first single support
    footsteps = [place(side, start_time), place(-side, t1)]
    for k in range(steps):
        heading += turns[k]
        x += stride * math.cos(heading)
        y += stride * math.sin(heading)
        s = side if k % 2 == 0 else -side
        footsteps.append(place(s, t1 + (k + 1) * period))
    last = footsteps[-1]
    closing = -side if steps % 2 == 1 else side
    footsteps.append(place(closing, last.time + period))
    return FootstepPlan(footsteps)


def default_plan(timing: GaitTiming | None = None) -> FootstepPlan:
    """The demo's walk: a dozen steps, four straight, six turning left by 0.12 rad, two
    straight, then the closing stance (15 footsteps, 11.2 s with the HRP-2 timing)."""
    return walking_plan(12, turn=[0.0] * 4 + [0.12] * 6 + [0.0] * 2, timing=timing)


# A walk found by the property tests (test/test_properties.py) on the paper's QP: short
# strides, wide yawed steps. With capture_weight = 0 its capture point creeps out of the
# final stance's reach after the last touchdown (1 mm at t = 5.09 s, and on); the terminal
# capture-point cost of config/hrp2.yaml (qp.SequenceQP) keeps it in.
CREEPING = FootstepPlan([Footstep(*s) for s in (
    (0.0, 0.125, 0.0, 0.0), (0.0, -0.125, 0.0, 1.1875), (0.09375, 0.125, 0.0, 2.0),
    (0.20235287297590304, -0.11233645214880103, 0.125, 2.8125),
    (0.24667857593130718, 0.1559964301488072, 0.25, 3.625),
    (0.3085295657449379, -0.08623167527885398, 0.25, 4.4375))])
