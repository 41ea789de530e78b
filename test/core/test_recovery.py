"""The recovery QP (issue 7): slack on the ZMP rows with an exact L1 penalty gives the hard
solution back whenever there is one, and the least violation when there is none."""

import dataclasses

import numpy as np
import pytest

from lmpc_walking_ros.core.recovery import PENALTY, RecoveryQP, RecoverySettings
from lmpc_walking_ros.core.solvers import SolverStatus, make_solver

WALKS = ['oracle_walk', 'variable_oracle_walk']


@pytest.mark.parametrize('walk', WALKS)
def test_the_hard_solution_comes_back_on_every_window(walk, request):
    log = request.getfixturevalue(walk)
    rec = RecoveryQP()
    worst = 0.0
    for step in log.steps[::7]:
        r = rec.solve(step.qp)
        assert r.solution.ok and r.violation < 1e-9
        worst = max(worst, float(np.max(np.abs(r.solution.U - step.solution.U))))
        assert r.solution.kkt_residuals(step.qp).max < 1e-7
    assert worst < 1e-6


@pytest.mark.parametrize('walk', WALKS)
def test_the_penalty_is_above_every_multiplier_sum_of_a_sample(walk, request):
    """Exactness needs rho >= sum of the multipliers of a sample's rows (pushed walks)."""
    log = request.getfixturevalue(walk)
    worst = max(float(np.bincount(s.qp.rows.sample, weights=s.solution.multipliers).max())
                for s in log.steps)
    assert 1e3 < worst < PENALTY / 10


def test_a_penalty_below_the_multipliers_is_not_exact(oracle_walk):
    step = max(oracle_walk.steps, key=lambda s: s.solution.multipliers.max())
    low = RecoveryQP(RecoverySettings(penalty=0.1 * step.solution.multipliers.max()))
    r = low.solve(step.qp)
    assert r.violation > 1e-4 and np.max(np.abs(r.solution.U - step.solution.U)) > 1e-3


def test_an_infeasible_window_gets_the_least_violation(oracle_walk):
    """Pins that throw the ZMP out at the pinned samples, with those samples' rows kept:
    the hard QP has no solution; the soft one keeps the pins and violates only there."""
    step = oracle_walk.steps[150]
    qp = step.qp
    N = qp.seq.N
    pins = np.full((2, 2), 400.0)  # U_0, U_1 of both axes [m/s^3]
    bad = dataclasses.replace(qp, pins=pins)  # rows of every sample, the pinned ones too
    assert make_solver('quadprog').solve(bad).status is SolverStatus.INFEASIBLE
    r = RecoveryQP().solve(bad)
    assert r.solution.ok
    np.testing.assert_allclose(r.solution.U[[0, 1, N, N + 1]], 400.0, atol=1e-9)
    assert r.slack[0] > 1e-4 and r.slack[1] > 1e-4  # out at the pinned samples
    assert r.slack[3:].max() < 1e-9  # inside everywhere the jerks are free
    c = bad.constraint_values(r.solution.U)
    assert np.all(c + r.slack[bad.rows.sample] >= -1e-9)
