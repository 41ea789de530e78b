"""Anytime safety (issue 11): a solve stopped at an iteration or time cap never does worse
than the previous plan shifted to the new window and made feasible, and the walk it drives
ends at rest over the final stance. On the shipped parameters (config/hrp2.yaml: variable
sampling, the 5 ms loop, the active-set solver), ROS-free and deterministic."""

import numpy as np
import pytest

from core.problems import TickingClock
from lmpc_walking_ros.bench.push_trials import push_trial
from lmpc_walking_ros.core.config import load_walking_params
from lmpc_walking_ros.core.controller import ControlMode, RecedingHorizonController
from lmpc_walking_ros.core.feasible import shifted_feasible
from lmpc_walking_ros.core.lip import integrate
from lmpc_walking_ros.core.plans import walking_plan
from lmpc_walking_ros.core.sampling import make_scheme
from lmpc_walking_ros.core.simulation import Push, initial_state
from lmpc_walking_ros.core.solvers import SolverOptions, SolverStatus, WarmStart, make_solver
from lmpc_walking_ros.core.solvers.active_set_ import ActiveSetSettings
from lmpc_walking_ros.core.warm import shift_jerks

PARAMS = load_walking_params()
SCHEME = make_scheme(PARAMS)  # shared by every controller here (built once)
CAPS = {  # name: (max_iterations, time_budget, clock)
    '1 iteration': (1, None, None),
    '2 iterations': (2, None, None),
    '3 iterations': (3, None, None),
    'time cap': (None, 2.5e-4, TickingClock),  # 1e-4 s a reading: about two passes
}


def shipped(cap: str | None = None, **kw) -> RecedingHorizonController:
    """The shipped configuration (config/hrp2.yaml) on the issue's walk, optionally capped."""
    iters, budget, clock = CAPS[cap] if cap else (None, None, None)
    settings = ActiveSetSettings(clock=clock()) if clock else None
    solver = make_solver('active-set', SolverOptions(tolerance=1e-9, max_iterations=iters,
                                                     time_budget=budget), settings=settings)
    return RecedingHorizonController(PARAMS, walking_plan(12), solver, scheme=SCHEME, **kw)


ISSUE_PUSH = Push(4.0, (0.0, 0.1))  # the issue's repro: +0.1 m/s sideways at tick 800


def test_the_shipped_parameters_are_the_issues():
    c = shipped()
    assert c.control_period == pytest.approx(0.005) and c.scheme.sub_intervals == 4
    assert type(c.scheme).__name__ == 'VariableSampling'


def repro(c: RecedingHorizonController, ticks: int, on_tick=None) -> None:
    """The issue's loop: the 5 ms model integrated exactly, +0.1 m/s sideways at tick 800."""
    x = initial_state(c.schedule)
    for k in range(ticks):
        if k == 800:
            x[1, 1] += 0.1
        step = c.step(k * 0.005, x)
        if on_tick is not None:
            on_tick(step)
        x = integrate(x, step.jerk, 0.005)


@pytest.mark.parametrize('cap', list(CAPS))
def test_every_capped_iterate_is_no_worse_than_the_shifted_plan(cap):
    c = shipped(cap)
    seen = {'stopped': 0, 'worse': [], 'infeasible': 0, 'loose': 0, 'modes': set()}
    previous = []

    def check(step):
        seen['modes'].add(step.mode)
        prev, qp, sol = (previous or [None])[0], step.qp, step.solution
        if prev is not None and sol.status.stopped_early:
            seen['stopped'] += 1
            U_s = shift_jerks(prev.U, prev.qp.t0, prev.qp.seq.intervals, qp.t0, qp.seq)
            X, _ = shifted_feasible(qp, U_s)
            q, q_X = qp.objective(sol.U), qp.objective(X)
            if q > q_X + 1e-9 * max(1.0, abs(q_X)):
                seen['worse'].append((step.t, q, q_X))
            values = qp.constraint_values(sol.U)
            seen['infeasible'] += bool(values.min() < -1e-9)
            seen['loose'] += bool(np.any(np.abs(values[sol.active]) > 1e-9))
        previous[:] = [step]

    repro(c, 1300, check)  # 2.5 s after the push, where the caps bind
    # the cap binds on 40-200 ticks after the push (3 iterations: 40; 42 on the paper's QP)
    assert seen['stopped'] >= 30, 'the cap should bind after the push'
    assert not seen['worse'], seen['worse'][:5]
    assert seen['infeasible'] == 0 and seen['loose'] == 0  # feasible, W tight at U
    assert seen['modes'] == {ControlMode.HARD}  # used as they are: no fallback needed


def test_the_issues_repro_ends_at_rest_over_the_final_stance():
    """Issue 11: solver_max_iterations = 2, a 0.1 m/s push at tick 800. It printed a CoM at
    (-52.1, 59.4) m; the uncapped solver (1.555, -0.031) at tick 1500 (1.545, -0.022 before
    the shipped zmp_margin of 1 cm)."""
    c = shipped('2 iterations')
    positions = {}

    def at(step):
        if abs(step.t - 1500 * 0.005) < 1e-9:
            positions['1500'] = step.state[0].copy()

    out = push_trial(c, ISSUE_PUSH, on_tick=at)
    assert not out.lost, out.reason  # viable throughout, at rest over the final stance
    assert out.stopped_early > 40
    np.testing.assert_allclose(positions['1500'], [1.555, -0.031], atol=2e-3)


def test_the_time_cap_is_deterministic_and_reported():
    runs = []
    for _ in range(2):
        c = shipped('time cap')
        steps = []
        repro(c, 1000, steps.append)
        runs.append(([s.solution.status for s in steps], steps[-1].next_state.tobytes()))
    assert runs[0] == runs[1]  # the same bits, whatever the machine's load
    assert runs[0][0].count(SolverStatus.TIME_LIMIT) >= 30  # 40 stopped solves


def test_a_zero_time_budget_still_makes_one_step_from_the_better_start():
    """With no time at all, one step: from the better of the hot start and the shifted
    previous plan made feasible, so no worse than that plan (with less than one step a
    plan would freeze at the shifted one, tick after tick)."""
    starved = make_solver('active-set', SolverOptions(time_budget=0.0))
    previous = []
    stopped = []

    def check(step):
        if len(previous) and 790 < round(step.t / 0.005) < 830:
            prev, qp = previous[0], step.qp
            U_s = shift_jerks(prev.U, prev.qp.t0, prev.qp.seq.intervals, qp.t0, qp.seq)
            X, _ = shifted_feasible(qp, U_s)
            sol = starved.solve(qp, WarmStart(U=U_s))  # no guess: W from the start point
            assert sol.iterations == 1
            assert qp.objective(sol.U) <= qp.objective(X) + 1e-9 * abs(qp.objective(X))
            assert qp.constraint_values(sol.U).min() > -1e-9
            stopped.append(sol.status is SolverStatus.TIME_LIMIT)
        previous[:] = [step]

    repro(shipped(), 830, check)
    assert len(stopped) == 39 and sum(stopped) > 5
