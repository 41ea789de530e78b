"""proxsuite against the independent oracle (quadprog) on every window of a real walk."""

import numpy as np
import pytest

from lmpc_walking_ros.core.solvers import SOLVERS, SolverStatus, make_solver


def test_registry_lists_the_installed_backends():
    assert {'proxsuite', 'quadprog', 'daqp'} <= set(SOLVERS)
    with pytest.raises(KeyError, match='available'):
        make_solver('nope')


def test_oracle_solutions_satisfy_kkt(oracle_walk):
    for step in oracle_walk.steps[::5]:
        assert step.solution.kkt_residuals(step.qp).max < 1e-8


@pytest.mark.parametrize('name', ['proxsuite', 'daqp'])
def test_backend_matches_oracle_on_every_window(name, oracle_walk):
    solver = make_solver(name)
    worst_u = worst_kkt = 0.0
    active_mismatch = 0
    for step in oracle_walk.steps:
        sol = solver.solve(step.qp)
        assert sol.status is SolverStatus.OPTIMAL
        worst_u = max(worst_u, float(np.max(np.abs(sol.U - step.solution.U))))
        worst_kkt = max(worst_kkt, sol.kkt_residuals(step.qp).max)
        active_mismatch += set(sol.active) != set(step.solution.active)
    assert len(oracle_walk.steps) > 300
    assert worst_u < 1e-6
    assert worst_kkt < 1e-8
    assert active_mismatch == 0


def test_proxsuite_keeps_one_solver_object_per_size(oracle_walk):
    solver = make_solver('proxsuite')
    for step in oracle_walk.steps[:50]:
        solver.solve(step.qp)
    assert len(solver._slots) == 1


def test_walk_is_active_somewhere_and_pushed(oracle_walk):
    counts = [len(s.solution.active) for s in oracle_walk.steps]
    assert max(counts) > min(counts) >= 0
    assert max(counts) >= 5


@pytest.mark.parametrize('walk', ['oracle_walk', 'variable_oracle_walk'])
def test_proxsuite_warm_started_from_the_shifted_solution(walk, request):
    """Warm start: shifted primal solution and multipliers, zero outside the guess, small
    mu_in. Accurate on every window (1e-6 in U) and fewer iterations than cold."""
    from lmpc_walking_ros.core.warm import WarmStarter

    log = request.getfixturevalue(walk)
    cold, warm = make_solver('proxsuite'), make_solver('proxsuite', warm_start=True)
    starter = WarmStarter()
    iters = {'cold': [], 'warm': []}
    for step in log.steps:
        ws = starter.warm(step.qp)
        for name, solver, w in (('cold', cold, None), ('warm', warm, ws)):
            sol = solver.solve(step.qp, w)
            assert sol.ok
            assert np.max(np.abs(sol.U - step.solution.U)) < 1e-6
            iters[name].append(sol.iterations)
        starter.update(step.qp, step.solution)
    assert np.median(iters['warm']) <= np.median(iters['cold']) / 3


def test_proxsuite_recovers_from_a_bad_warm_start(oracle_walk):
    """A warm start far from the solution (as after a push) may end in a false
    infeasibility; the backend then solves cold, and the answer is still exact."""
    from lmpc_walking_ros.core.solvers import WarmStart

    step = oracle_walk.steps[120]
    rng = np.random.default_rng(0)
    bad = WarmStart(U=rng.normal(scale=1e3, size=step.qp.n),
                    multipliers=np.abs(rng.normal(scale=1e4, size=step.qp.m)))
    sol = make_solver('proxsuite', warm_start=True).solve(step.qp, bad)
    assert sol.ok and np.max(np.abs(sol.U - step.solution.U)) < 1e-6


def test_proxsuite_shares_one_solver_object_between_sequences_of_a_size(variable_oracle_walk):
    """Variable sampling: every window's sequence differs from the last, all have the same
    2N: one QP object per pin count serves them all (its H swapped in), and stays exact."""
    from lmpc_walking_ros.core.warm import WarmStarter

    solver, starter = make_solver('proxsuite', warm_start=True), WarmStarter()
    steps = variable_oracle_walk.steps[:120]
    for step in steps:
        sol = solver.solve(step.qp, starter.warm(step.qp))
        starter.update(step.qp, step.solution)
        assert sol.ok and np.max(np.abs(sol.U - step.solution.U)) < 1e-6
    assert len({id(s.qp.seq) for s in steps}) > 10
    sizes = {(s.qp.n, s.qp.n_eq) for s in steps}
    assert set(solver._slots) <= sizes  # (made when a warm solve falls back on it)
    assert {key[:2] for key in solver._screened} == sizes  # per size and row count


def test_proxsuite_redoes_a_rejected_warm_solve(oracle_walk):
    """A warm solve is accepted only with no multiplier below -dual_tol; one rejected (here
    every one, dual_tol = -1) is redone (warm with proxsuite's proximal parameters, then
    cold: the redo is rejected too): exact, and counting every solve's iterations."""
    from lmpc_walking_ros.core.solvers.proxsuite_ import ProxsuiteSettings, ProxsuiteSolver
    from lmpc_walking_ros.core.warm import WarmStarter

    cold = ProxsuiteSolver()
    strict = ProxsuiteSolver(ProxsuiteSettings(dual_tol=-1.0), warm_start=True)
    starter = WarmStarter()
    for step in oracle_walk.steps[:40]:
        ws = starter.warm(step.qp)
        starter.update(step.qp, step.solution)
        if ws.U is None:
            continue
        a, b = cold.solve(step.qp), strict.solve(step.qp, ws)
        assert b.ok and np.max(np.abs(b.U - step.solution.U)) < 1e-6
        assert b.iterations > a.iterations


def test_proxsuite_equilibrates_again_for_a_new_scheme(params):
    """The objects are shared by the sequences of a size; a new scheme (other weights, so
    another H) gets objects equilibrated on its own sequences, not the old scheme's."""
    from lmpc_walking_ros.core.sampling import make_scheme

    solver = make_solver('proxsuite', warm_start=True)
    a = make_scheme(params.with_values(sampling_scheme='variable', sub_intervals=2))
    b = make_scheme(params.with_values(sampling_scheme='variable', sub_intervals=2,
                                       jerk_weight=10.0))
    solver.prepare(a)
    assert {s.origin for s in solver._slots.values()} <= set(a.sequences)
    solver.prepare(b)
    assert len(solver._slots) == 2  # one size, pin counts 0 and 1
    assert {s.origin for s in solver._slots.values()} <= set(b.sequences)


@pytest.mark.parametrize('walk', ['oracle_walk', 'variable_oracle_walk'])
def test_proxsuite_screened_warm_solve_is_the_whole_qps(walk, request):
    """A warm solve first on the rows near their bound (screen_margin): on every window of
    a pushed walk its U is the oracle's (1e-6) and the unscreened solve's, its active set
    the unscreened one's, and every row holds with the multipliers given (the whole QP's
    KKT conditions, the rows left out at zero); few windows fall back on the whole QP."""
    from lmpc_walking_ros.core.solvers.proxsuite_ import ProxsuiteSettings, ProxsuiteSolver
    from lmpc_walking_ros.core.warm import WarmStarter

    log = request.getfixturevalue(walk)
    screened = ProxsuiteSolver(warm_start=True)
    whole = ProxsuiteSolver(ProxsuiteSettings(screen_margin=0.0), warm_start=True)
    starter = WarmStarter()
    for step in log.steps:
        ws = starter.warm(step.qp)
        a, b = screened.solve(step.qp, ws), whole.solve(step.qp, ws)
        starter.update(step.qp, step.solution)
        assert a.ok and b.ok
        assert np.max(np.abs(a.U - step.solution.U)) < 1e-6
        assert np.max(np.abs(a.U - b.U)) < 1e-6
        assert set(a.active) == set(b.active)
        assert a.kkt_residuals(step.qp).max < 1e-6
    outcomes = screened.screen_outcomes
    assert sum(outcomes.values()) == len(log.steps) - 1  # (the first window: no U)
    assert outcomes['whole QP'] <= 0.05 * len(log.steps)
    assert not whole._screened and not whole.screen_outcomes
    for slot in [*screened._screened.values(), *screened._slots.values()]:
        assert not slot.z[slot.m:].any()  # free rows start at zero (else a false certificate)


def test_proxsuite_screening_adds_the_rows_its_solution_breaks(oracle_walk):
    """With no margin only the guessed rows are kept: the first round's solution breaks
    rows left out, which the second round adds; past two rounds, or with rows beyond the
    largest object, the whole QP is solved. Every answer is the oracle's."""
    from lmpc_walking_ros.core.solvers.proxsuite_ import ProxsuiteSettings, ProxsuiteSolver
    from lmpc_walking_ros.core.warm import WarmStarter

    tight = ProxsuiteSolver(ProxsuiteSettings(screen_margin=1e-12), warm_start=True)
    small = ProxsuiteSolver(ProxsuiteSettings(screen_rows=(1,)), warm_start=True)
    starter = WarmStarter()
    for step in oracle_walk.steps[:200]:
        ws = starter.warm(step.qp)
        starter.update(step.qp, step.solution)
        for solver in (tight, small):
            sol = solver.solve(step.qp, ws)
            assert sol.ok and np.max(np.abs(sol.U - step.solution.U)) < 1e-6
    assert tight.screen_outcomes['second round'] > 0
    assert tight.screen_outcomes['whole QP'] > 0
    assert small.screen_outcomes['whole QP'] > 0 and small._slots


@pytest.mark.parametrize('walk', ['oracle_walk', 'variable_oracle_walk'])
def test_row_values_are_the_dense_products(walk, request):
    """WindowQP.constraint_values (one product for both axes, through e_bar) is E_bar U +
    e_bar of eq. 10 as the dense product, at the solutions and at random jerks, to 1e-12."""
    rng = np.random.default_rng(1)
    for step in request.getfixturevalue(walk).steps[::3]:
        qp = step.qp
        for U in (step.solution.U, rng.normal(scale=0.5, size=qp.n)):
            dense = qp.E_bar @ U + qp.e_bar
            assert np.max(np.abs(qp.constraint_values(U) - dense)) < 1e-12


@pytest.mark.parametrize('walk', ['oracle_walk', 'variable_oracle_walk'])
def test_proxsuite_rows_move_no_more_than_the_bound(walk, request):
    """The screened solve skips the check of the rows left out when no row can have moved
    as far as the margin: |E_bar dU| <= sqrt(max_norm_sq) |dU| row by row (unit normals).
    Checked on every third window with steps of that length in random directions."""
    from lmpc_walking_ros.core.solvers.proxsuite_ import _Rows

    rng = np.random.default_rng(2)
    for step in request.getfixturevalue(walk).steps[::3]:
        qp = step.qp
        bound = np.sqrt(_Rows(qp.seq).max_norm_sq)
        U0 = step.solution.U
        for _ in range(3):
            d = rng.normal(size=qp.n)
            d *= 0.01 / (bound * np.linalg.norm(d))  # moves no row by more than 1 cm
            moved = np.abs(qp.constraint_values(U0 + d) - qp.constraint_values(U0))
            assert moved.max() <= 0.01 * (1 + 1e-9)


def test_proxsuite_result_views_stay_live(variable_oracle_walk):
    """The screened solve reads each object's results through views taken once (info, x,
    y, z): after every window's solve they are the object's current results."""
    from lmpc_walking_ros.core.warm import WarmStarter

    solver, starter = make_solver('proxsuite', warm_start=True), WarmStarter()
    for step in variable_oracle_walk.steps[:60]:
        solver.solve(step.qp, starter.warm(step.qp))
        starter.update(step.qp, step.solution)
        for slot in solver._screened.values():
            res = slot.qp.results
            assert slot.res_info.iter == res.info.iter
            assert slot.res_info.status == res.info.status
            for view, now in ((slot.res_x, res.x), (slot.res_y, res.y), (slot.res_z, res.z)):
                assert np.array_equal(view, now)
                if view.size:  # (an empty one's address means nothing)
                    assert view.__array_interface__['data'] == now.__array_interface__['data']
