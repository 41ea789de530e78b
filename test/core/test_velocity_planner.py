"""The velocity-command footstep planner (core/velocity_planner.py) through the walking loop:
every re-plan taken by the generator, the ZMP inside along a forward, turning, sideways walk,
and a stop in double support on a closing stance; clamping of commands beyond the strides."""

from __future__ import annotations

import math

import numpy as np
import pytest

from lmpc_walking_ros.core.errors import InputError
from lmpc_walking_ros.core.feet import support_state
from lmpc_walking_ros.core.footsteps import lateral_offsets
from lmpc_walking_ros.core.simulation import LipSimulator, initial_state
from lmpc_walking_ros.core.velocity_planner import (
    Command,
    StrideLimits,
    VelocityPlanner,
    stride_of,
)
from lmpc_walking_ros.loop.engine import build_engine
from lmpc_walking_ros.loop.inout import Level, StampedPlan
from lmpc_walking_ros.loop.settings import Settings
from lmpc_walking_ros.loop.walking_loop import WalkingLoop

EPOCH = 3_000_000_000
# (from [s], command): stand, forward, forward and turn left, sideways left, then stop
SCRIPT = ((0.0, Command()), (0.3, Command(0.2)), (3.5, Command(0.15, 0.0, 0.2)),
          (6.7, Command(0.0, 0.05)), (9.1, Command(-0.05)), (10.7, Command()))
# sideways, then stop when the feet are side by side (after the following foot's step) or not
SIDEWAYS = tuple(((0.0, Command()), (0.3, Command(0.0, 0.05)), (stop, Command()))
                 for stop in (4.3, 5.1))


def command_at(script, t: float) -> Command:
    return [c for start, c in script if start <= t][-1]


def test_strides_are_clamped_and_said_so():
    limits, T = StrideLimits(), 0.8
    within = stride_of(Command(0.2, 0.05, 0.2), limits, T)
    assert within.applied == within.commanded and within.clamped == () and not within.reason
    over = stride_of(Command(0.5, -0.2, 0.0), limits, T)
    assert over.clamped == ('vx', 'vy')
    assert over.applied.vx == pytest.approx(0.25 / T) and over.applied.vy == pytest.approx(
        -0.1 / (2 * T))
    assert 'max_step_forward 0.25' in over.reason and 'max_step_lateral' in over.reason
    assert stride_of(Command(-1.0), limits, T).applied.vx == pytest.approx(-0.1 / T)
    with pytest.raises(InputError, match='non-finite'):
        stride_of(Command(math.nan), limits, T)


@pytest.mark.parametrize('latency, script', [(0.0, SCRIPT), (0.3, SCRIPT), (0.3, SIDEWAYS[0]),
                                             (0.3, SIDEWAYS[1])],
                         ids=['walk', 'walk-late', 'sideways-late-a', 'sideways-late-b'])
def test_a_commanded_walk_is_taken_at_every_replan_and_stops_in_double_support(latency, script):
    """Each plan reaches the generator ``latency`` [s] after it is made (0.3 s: after the next
    lift-off): taken all the same. The planner's clock runs 3.7 ms ahead of the generator's
    control grid (its touchdowns fall between two ticks)."""
    settings = Settings()  # constant 20 ms sampling, one tick per window
    loop = WalkingLoop(build_engine(settings), on_event=(events := []).append)
    try:
        period = settings.control_period_ns
        planner = VelocityPlanner(settings.walking.timing)
        loop.offer_plan(StampedPlan.of(planner.plan, EPOCH, stamp_ns=EPOCH))
        sim = None
        margins, replans, t, sent = [], 0, 0.0, []
        delay = round(latency * 1e9 / period)
        for k in range(round(16.0e9 / period)):
            t = k * period * 1e-9
            made, _ = planner.update(t + 0.0037, command_at(script, t))
            if made is not None:
                sent.append((k + delay, made))
            plan = sent.pop(0)[1] if sent and sent[0][0] <= k else None
            if plan is not None:
                assert loop.offer_plan(StampedPlan.of(plan, EPOCH,
                                                      stamp_ns=EPOCH + k * period)) is None
                replans += 1
            if sim is not None:
                loop.offer_state(sim.state, EPOCH + k * period)
            out = loop.tick(EPOCH + k * period)
            schedule = loop.controller.schedule
            if plan is not None:  # taken at this tick: its footsteps are the loop's
                assert np.allclose(schedule.plan.array[:, :3], plan.array[:, :3])
            if sim is None:
                sim = LipSimulator(settings.walking.lip, initial_state(schedule))
            sim.advance(out.references.jerk, period * 1e-9,
                        lambda t_, s, p=schedule, z=sim.lip.zeta: margins.append(
                            float(p.phase_at(t_).polygon.margin(s[0] - z * s[2]))))
            if t > script[-1][0] and sim.t > schedule.plan.last_touchdown + 1.0:
                break  # stopped for a second
        assert not [e.text for e in events if e.level is Level.REFUSED]
        steps = round((script[-1][0] - script[1][0]) / 0.8)
        assert replans >= steps - 1  # one per step while walking
        assert min(margins) >= -1e-3, f'ZMP left the support by {-min(margins) * 1e3:.2f} mm'
        # it walked, then stopped on a closing stance
        plan = loop.controller.plan
        a = plan.array
        if script is SCRIPT:  # forward, then left 0.64 rad
            assert a[-1, 0] > 0.6 and a[-1, 2] > 0.5
        else:
            assert a[-2:, 1].mean() > 0.1  # to the left
        assert support_state(loop.controller.schedule, sim.t).kind == 'double'
        assert script[-1][0] < plan.last_touchdown < t < 16.0
        width = abs(lateral_offsets(a[-2:])[0])
        assert width == pytest.approx(planner.limits.step_width, abs=1e-9)
        assert abs(a[-1, 2] - a[-2, 2]) < 1e-9  # side by side, the same heading
    finally:
        loop.close()
