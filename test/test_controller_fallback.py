"""When a solve is unusable, the controller keeps a feasible plan: the previous one shifted,
else the feasible point of eq. 14. Never NaN."""

import numpy as np

from lmpc_walking_ros.core.controller import RecedingHorizonController
from lmpc_walking_ros.core.plans import default_plan
from lmpc_walking_ros.core.simulation import simulate
from lmpc_walking_ros.core.solvers import QPSolution, SolverStatus, make_solver


class Flaky:
    """The active-set solver, failing (NaN, numerical error) on the ticks in ``fail``."""

    name = 'flaky'

    def __init__(self, fail: set[int]) -> None:
        self.inner = make_solver('active-set')
        self.fail = fail
        self.calls = 0

    def solve(self, qp, warm=None):
        k = self.calls
        self.calls += 1
        sol = self.inner.solve(qp, warm)
        if k in self.fail:
            return QPSolution(U=np.full(qp.n, np.nan), multipliers=np.zeros(qp.m),
                              active=np.zeros(0, dtype=np.intp),
                              status=SolverStatus.NUMERICAL_ERROR, iterations=0,
                              solve_time=0.0, solver=self.name)
        return sol


def test_failed_solves_follow_the_shifted_previous_plan(params):
    fail = set(range(200, 205)) | {300}
    p = params.with_values(sampling_scheme='variable', sub_intervals=4)
    c = RecedingHorizonController(p, default_plan(), Flaky(fail))
    log = simulate(c, 3.0)
    reasons = [s.fallback for s in log.steps]
    assert all('shifted previous plan' in reasons[k] for k in fail)  # five in a row too
    assert all(not r for k, r in enumerate(reasons) if k not in fail)
    assert all(np.all(np.isfinite(s.U)) for s in log.steps)
    assert log.worst_margin > -1e-3


def test_without_a_previous_plan_the_feasible_point_is_used(params):
    c = RecedingHorizonController(params, default_plan(), Flaky({0}))
    log = simulate(c, 0.1)
    assert 'feasible point' in log.steps[0].fallback
    assert np.all(np.isfinite(log.steps[0].U)) and log.worst_margin > -1e-3
