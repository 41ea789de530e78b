"""The primal active-set solver (Sec. IV) and the feasible start (Sec. III-D, eq. 14)."""

import numpy as np
import pytest

from lmpc_walking_ros.core.feasible import feasible_point
from lmpc_walking_ros.core.solvers import SolverStatus, WarmStart, make_solver
from lmpc_walking_ros.core.solvers.active_set_ import ActiveSetSettings, ActiveSetSolver

WALKS = ['oracle_walk', 'variable_oracle_walk']


@pytest.mark.parametrize('walk', WALKS)
def test_feasible_point_is_feasible_with_the_guess_active(walk, request):
    log = request.getfixturevalue(walk)
    for step in log.steps[::3]:
        qp = step.qp
        guess = list(step.solution.active)
        U0, kept = feasible_point(qp, guess)
        c = qp.constraint_values(U0)
        assert c.min() > -1e-9
        assert set(kept) == set(guess)  # the optimal active sets are all usable guesses
        np.testing.assert_allclose(c[kept], 0.0, atol=1e-9)
        if qp.n_eq:
            np.testing.assert_allclose(U0[qp.pinned_vars], qp.b_eq, atol=1e-12)
        # with no guess the ZMP goes to the polygons' centres
        U_c, _ = feasible_point(qp)
        Zx, Zy = qp.zmp(U_c)
        k = np.arange(qp.n_pins, qp.seq.N)
        np.testing.assert_allclose(np.stack((Zx, Zy), 1)[k], qp.rows.centres[k], atol=1e-9)


def test_feasible_point_keeps_at_most_a_vertex_per_sample(oracle_walk):
    qp = oracle_walk.steps[100].qp
    rows = np.flatnonzero(qp.rows.sample == 10)  # all edges of one sample
    U0, kept = feasible_point(qp, rows)
    assert len(kept) == 2
    c = qp.constraint_values(U0)
    assert c.min() > -1e-9 and np.allclose(c[kept], 0.0, atol=1e-9)


@pytest.mark.parametrize('walk', WALKS)
def test_matches_the_oracle_cold_and_hot(walk, request):
    log = request.getfixturevalue(walk)
    solver = ActiveSetSolver()
    worst_cold = worst_hot = worst_kkt = 0.0
    for step in log.steps:
        qp, ref = step.qp, step.solution
        cold = solver.solve(qp)
        hot = solver.solve(qp, WarmStart(active_keys=ref.active_keys(qp)))
        for sol in (cold, hot):
            assert sol.status is SolverStatus.OPTIMAL
            worst_kkt = max(worst_kkt, sol.kkt_residuals(qp).max)
        assert hot.active_set_changes == 0 and hot.iterations == 1
        assert set(cold.active) == set(ref.active)
        worst_cold = max(worst_cold, float(np.max(np.abs(cold.U - ref.U))))
        worst_hot = max(worst_hot, float(np.max(np.abs(hot.U - ref.U))))
    assert worst_cold < 1e-8 and worst_hot < 1e-8
    assert worst_kkt < 1e-8


def test_matches_proxsuite(oracle_walk):
    a, p = make_solver('active-set'), make_solver('proxsuite')
    for step in oracle_walk.steps[::4]:
        assert np.max(np.abs(a.solve(step.qp).U - p.solve(step.qp).U)) < 1e-6


def test_cold_start_changes_at_least_once_per_active_row(oracle_walk):
    solver = ActiveSetSolver()
    for step in oracle_walk.steps[::10]:
        sol = solver.solve(step.qp)
        assert sol.active_set_changes >= len(step.solution.active)


def test_stopped_early_returns_a_feasible_iterate_and_its_working_set(oracle_walk):
    # the window with the most active rows (after the push)
    step = max(oracle_walk.steps, key=lambda s: len(s.solution.active))
    assert len(step.solution.active) > 10
    for settings, status in ((ActiveSetSettings(max_iter=4), SolverStatus.MAX_ITER),
                             (ActiveSetSettings(time_budget=0.0), SolverStatus.TIME_LIMIT)):
        sol = ActiveSetSolver(settings).solve(step.qp)
        assert sol.status is status and not sol.ok and sol.status.stopped_early
        assert step.qp.constraint_values(sol.U).min() > -1e-9  # primal: always feasible
        # its working set is a subset of rows held as equalities at the iterate
        np.testing.assert_allclose(step.qp.constraint_values(sol.U)[sol.active], 0.0,
                                   atol=1e-9)
    # resuming from that working set finishes the job
    part = ActiveSetSolver(ActiveSetSettings(max_iter=4)).solve(step.qp)
    full = ActiveSetSolver().solve(step.qp, WarmStart(active_keys=part.active_keys(step.qp)))
    assert full.ok and np.max(np.abs(full.U - step.solution.U)) < 1e-8


def test_a_wrong_guess_is_corrected(oracle_walk):
    step = oracle_walk.steps[150]
    qp = step.qp
    wrong = frozenset(qp.rows.keys[r] for r in range(5, qp.m, 37))  # arbitrary rows
    sol = ActiveSetSolver().solve(qp, WarmStart(active_keys=wrong))
    assert sol.ok and np.max(np.abs(sol.U - step.solution.U)) < 1e-8
    assert sol.active_set_changes > 0


def test_products_per_sequence_are_kept_bounded_and_rebuilt_the_same(variable_oracle_walk,
                                                                      monkeypatch):
    from lmpc_walking_ros.core.solvers import active_set_
    steps = variable_oracle_walk.steps[::7][:40]
    assert len({id(s.qp.seq) for s in steps}) > 2
    kept = ActiveSetSolver()
    kept.prepare(type('Scheme', (), {'sequences': [s.qp.seq for s in steps]}))
    monkeypatch.setattr(active_set_, '_MAX_BASES', 2)
    bounded = ActiveSetSolver()
    for step in steps:
        warm = WarmStart(active_keys=step.solution.active_keys(step.qp))
        a, b = kept.solve(step.qp, warm), bounded.solve(step.qp, warm)
        assert len(bounded._bases) <= 2
        assert np.array_equal(a.U, b.U) and a.iterations == b.iterations == 1


@pytest.mark.parametrize('walk', WALKS)
def test_the_guessed_rows_are_select_rows_of_the_keys_found(walk, request):
    """``_guess_rows`` reads one row per sample off the keys' times and leaves the rest to
    ``select_rows``: the same rows on the optimal active sets (vertices among them), their
    shifted neighbours and arbitrary sets (keys of other windows too)."""
    from lmpc_walking_ros.core.feasible import select_rows
    from lmpc_walking_ros.core.solvers.active_set_ import _guess_rows
    steps = request.getfixturevalue(walk).steps
    vertices = 0
    for i, step in enumerate(steps[::5]):
        rows = step.qp.rows
        active = step.solution.active
        other = steps[min(len(steps) - 1, 5 * i + 7)].qp.rows  # keys of a later window
        for guess in (active, np.clip(active + 1, 0, rows.m - 1), np.arange(3, rows.m, 41),
                      np.flatnonzero(rows.sample == rows.sample[-1])):
            keys = frozenset(rows.keys[r] for r in guess) | frozenset(other.keys[::29])
            found = [rows.index[k] for k in keys if k in rows.index]
            assert _guess_rows(rows, WarmStart(active_keys=keys)) == select_rows(rows, found)
        vertices += len(set(rows.sample[active].tolist())) < len(active)
    assert vertices > 5


def test_the_gathered_products_are_c_ordered(oracle_walk):
    """A solve gathers rows of B and A (W's members, the pins): C-ordered, a row is read at
    once."""
    from lmpc_walking_ros.core.solvers.range_space import Basis
    basis = Basis(oracle_walk.steps[0].qp.seq)
    assert basis.A.flags.c_contiguous and basis.B.flags.c_contiguous
