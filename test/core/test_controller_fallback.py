"""When a solve is unusable, the controller says so in ``ControlStep.mode``: the recovery QP
(which gives back the hard solution when there is one), else the previous plan shifted and
made feasible, else the feasible point of eq. 14; the next tick tries the hard QP again.
Never NaN."""

import numpy as np

from lmpc_walking_ros.core.controller import ControlMode, RecedingHorizonController
from lmpc_walking_ros.core.errors import SolverError
from lmpc_walking_ros.core.plans import default_plan
from lmpc_walking_ros.core.simulation import simulate
from lmpc_walking_ros.core.solvers import QPSolution, SolverStatus, make_solver


class Flaky:
    """The active-set solver, failing (NaN, numerical error) on the calls in ``fail`` and
    raising on those in ``raise_on``."""

    name = 'flaky'

    def __init__(self, fail: set[int], raise_on: frozenset = frozenset()) -> None:
        self.inner = make_solver('active-set')
        self.fail, self.raise_on = fail, raise_on
        self.calls = 0

    def solve(self, qp, warm=None):
        k = self.calls
        self.calls += 1
        sol = self.inner.solve(qp, warm)
        if k in self.raise_on:
            raise SolverError('the backend broke')
        if k in self.fail:
            return QPSolution(U=np.full(qp.n, np.nan), multipliers=np.zeros(qp.m),
                              active=np.zeros(0, dtype=np.intp),
                              status=SolverStatus.NUMERICAL_ERROR, iterations=0,
                              solve_time=0.0, solver=self.name)
        return sol


class Broken:
    name = 'broken-recovery'

    def solve(self, qp):
        raise SolverError('no luck either')


FAIL = set(range(200, 205)) | {300}


def variable(params):
    return params.with_values(sampling_scheme='variable', sub_intervals=4)


def test_failed_solves_are_recovered_with_the_hard_solution(params):
    c = RecedingHorizonController(variable(params), default_plan(),
                                  Flaky(FAIL, raise_on=frozenset({400})))
    oracle = make_solver('quadprog')
    log = simulate(c, 3.0)
    modes = [s.mode for s in log.steps]
    failed = FAIL | {400}
    assert all(modes[k] is ControlMode.RECOVERY for k in failed)  # five in a row too
    assert all(m is ControlMode.HARD for k, m in enumerate(modes) if k not in failed)
    for k in failed:  # the hard QP is feasible: the exact penalty gives its solution back
        step = log.steps[k]
        assert 'recovery QP (hard solution)' in step.fallback
        assert np.max(np.abs(step.U - oracle.solve(step.qp).U)) < 1e-6
    assert 'the backend broke' in log.steps[400].solution.solver
    assert all(np.all(np.isfinite(s.U)) for s in log.steps)
    assert log.worst_margin > -1e-3


def test_without_recovery_failed_solves_follow_the_shifted_previous_plan(params):
    for recovery in (None, Broken()):
        c = RecedingHorizonController(variable(params), default_plan(), Flaky(FAIL),
                                      recovery=recovery)
        log = simulate(c, 3.0)
        reasons = [s.fallback for s in log.steps]
        assert all('shifted previous plan' in reasons[k] for k in FAIL)
        assert all(log.steps[k].mode is ControlMode.FALLBACK for k in FAIL)
        assert all(not r for k, r in enumerate(reasons) if k not in FAIL)
        if recovery is not None:
            assert 'recovery QP failed (no luck either)' in reasons[200]
        assert all(np.all(np.isfinite(s.U)) for s in log.steps)
        assert log.worst_margin > -1e-3


def test_the_fallback_keeps_the_previous_jerks_not_only_the_zmp(params):
    """Feasible is not safe (issue 7, item 4): the old fallback re-reached the previous ZMP
    path from the state, which lets the CoM diverge; the shifted jerks keep its course."""
    c = RecedingHorizonController(variable(params), default_plan(), Flaky(FAIL),
                                  recovery=None)
    log = simulate(c, 3.0)
    for k in FAIL:
        step, prev = log.steps[k], log.steps[k - 1]
        # the plan used is the previous one: the same jerks at the same absolute times
        t = step.t + 0.0025 + np.linspace(0.0, 0.5, 11)  # inside intervals
        np.testing.assert_allclose(step.state_at(t)[1], prev.state_at(t)[1], atol=1e-9)


def test_without_a_previous_plan_the_feasible_point_is_used(params):
    c = RecedingHorizonController(params, default_plan(), Flaky({0}), recovery=None)
    log = simulate(c, 0.1)
    assert 'feasible point' in log.steps[0].fallback
    assert log.steps[0].mode is ControlMode.FALLBACK
    assert np.all(np.isfinite(log.steps[0].U)) and log.worst_margin > -1e-3
