"""Closed-loop walks on the simulated robot (1 ms): the ZMP never leaves the support polygon.

The controller solves every 20 ms with proxsuite; the simulated robot integrates the LIP at
1 ms, and the ZMP is checked against the polygon of the current phase at every step.
"""

import functools

import numpy as np
import pytest

from lmpc_walking_ros.core.controller import RecedingHorizonController
from lmpc_walking_ros.core.plans import walking_plan
from lmpc_walking_ros.core.simulation import (
    REST_DISTANCE,
    REST_SPEED,
    Push,
    StateNoise,
    at_rest,
    simulate,
)
from lmpc_walking_ros.core.solvers import make_solver

TOL = 1e-3  # [m]


def walk(params, plan, pushes=(), noise=None, settle=1.5, until_rest=False):
    controller = RecedingHorizonController(params, plan, make_solver('proxsuite'))
    rest = (lambda t, state: at_rest(controller.schedule, t, state)) if until_rest else None
    log = simulate(controller, plan.last_touchdown + settle, pushes=pushes, noise=noise,
                   until=rest)
    return controller, log


def assert_walked(controller, log, plan):
    arrays = log.arrays()
    assert len(plan) >= 12  # at least 10 steps beyond the initial stance
    assert np.all(np.diff(arrays['t']) > 0) and np.allclose(np.diff(arrays['t']), 1e-3)
    assert log.worst_margin >= -TOL, f'ZMP left the polygon by {-log.worst_margin * 1e3} mm'
    final = controller.schedule.final
    assert final.polygon.margin(arrays['com'][-1]) > 0.0, 'CoM does not end over the feet'
    assert arrays['t'][-1] > plan.last_touchdown
    assert all(step.solution.ok for step in log.steps)
    return arrays


@pytest.mark.parametrize('turn', [0.0, 0.15])
def test_ten_step_walk_keeps_zmp_inside_and_ends_at_rest(params, turn):
    """The walk, then the robot comes to rest on the final stance: the CoM within 2 cm of its
    reference and slower than 1 cm/s (at_rest), with the paper's weights some 15 s after the
    last touchdown; 1.5 s after it the CoM still moves at 2-3 cm/s, 15 cm away."""
    plan = walking_plan(10, turn=turn)
    controller, log = walk(params, plan, settle=25.0, until_rest=True)
    arrays = assert_walked(controller, log, plan)
    assert np.linalg.norm(arrays['com'][-1]) > 1.5  # it really walked
    t, com = arrays['t'], arrays['com']
    ref = controller.schedule.final.reference
    assert t[-1] < plan.last_touchdown + 25.0, 'not at rest 25 s after the last touchdown'
    speed = np.linalg.norm(np.diff(com[-2:], axis=0)) / 1e-3
    assert np.linalg.norm(com[-1] - ref) < REST_DISTANCE and speed < REST_SPEED
    early = np.searchsorted(t, plan.last_touchdown + 1.5)
    assert np.linalg.norm(com[early] - ref) > 0.1  # the old end: still far and moving


def test_off_grid_touchdowns(params):
    """Touchdown times 13 ms off the 20 ms sampling grid (a planner with its own clock)."""
    plan = walking_plan(10, turn=0.1, start_time=0.013)
    assert all(abs(s.time / 0.02 - round(s.time / 0.02)) > 0.1 for s in plan.footsteps)
    controller, log = walk(params, plan)
    assert_walked(controller, log, plan)


def test_off_grid_fails_without_the_both_polygon_rule(params, monkeypatch):
    """The rule in constraints.py is what keeps the off-grid walk inside: with the polygon at
    the sample time only, the ZMP leaves the foot between two samples."""
    import lmpc_walking_ros.core.controller as controller_module

    plain = functools.partial(controller_module.window_constraints, neighbourhood=False)
    monkeypatch.setattr(controller_module, 'window_constraints', plain)
    plan = walking_plan(10, start_time=0.013)
    controller, log = walk(params, plan)
    assert log.worst_margin < -5 * TOL


@pytest.mark.parametrize('turn, push', [
    (0.0, Push(4.7, (0.0, -0.1))),  # late in single support on the left foot, to the right
    (0.15, Push(4.7, (0.03, -0.1))),
])
def test_walk_absorbs_a_lateral_push(params, turn, push):
    plan = walking_plan(10, turn=turn)
    controller, log = walk(params, plan, pushes=[push])
    arrays = assert_walked(controller, log, plan)
    # the push mattered: the ZMP moved away from the nominal walk's, and the ZMP reached the
    # polygon's edges over much of the preview (the triangles of Fig. 1)
    _, nominal = walk(params, plan)
    assert np.max(np.abs(arrays['zmp'] - nominal.arrays()['zmp'])) > 0.02
    pushed = max(len(s.solution.active) for s in log.steps)
    assert pushed > 2 * max(len(s.solution.active) for s in nominal.steps)


def test_walk_with_state_noise(params):
    plan = walking_plan(10)
    noise = StateNoise(position=1e-4, velocity=1e-3, acceleration=1e-2, seed=3)
    controller, log = walk(params, plan, noise=noise)
    assert_walked(controller, log, plan)
