"""The guess of the active set (Sec. III-C) on real walks."""

import numpy as np
import pytest

from lmpc_walking_ros.core.config import load_walking_params
from lmpc_walking_ros.core.constraints import RowKey
from lmpc_walking_ros.core.controller import RecedingHorizonController
from lmpc_walking_ros.core.guess import ActiveSetGuess
from lmpc_walking_ros.core.plans import default_plan
from lmpc_walking_ros.core.simulation import Push, simulate
from lmpc_walking_ros.core.solvers import make_solver
from lmpc_walking_ros.core.solvers.active_set_ import ActiveSetSettings, ActiveSetSolver

SHIPPED_CAPTURE = load_walking_params().weights.capture_weight


def walk(params, scheme, pushes=(), solver=None):
    p = params.with_values(sampling_scheme=scheme)
    plan = default_plan()
    c = RecedingHorizonController(p, plan, solver or make_solver('active-set'))
    return c, simulate(c, plan.last_touchdown + 1.0, pushes=pushes)


@pytest.mark.parametrize('capture', [0.0, SHIPPED_CAPTURE], ids=['paper', 'terminal-cost'])
@pytest.mark.parametrize('scheme', ['constant', 'variable'])
def test_guess_is_exact_in_97_percent_of_unperturbed_windows(params, scheme, capture):
    """The paper's QP, and with the shipped terminal capture-point cost (config/hrp2.yaml)."""
    c, log = walk(params.with_values(capture_weight=capture), scheme)
    stats = c.guess_stats
    assert stats.windows == len(log.steps) > 600
    assert stats.exact_share >= 0.97
    # and the solver then needs at most one change in 99% of the windows (Sec. IV)
    changes = np.array([s.solution.active_set_changes for s in log.steps[1:]])
    assert np.mean(changes <= 1) >= 0.99


def test_sliding_keeps_the_absolute_time(params):
    c, log = walk(params, 'constant')
    g = ActiveSetGuess(extrapolate=False)
    slid = 0
    for a, b in zip(log.steps[200:260], log.steps[201:261], strict=True):
        g.update(a.qp, a.solution)
        guess = g.guess(b.qp.rows, b.qp.t0)
        last = a.qp.rows.keys[-1][0]
        for key in a.solution.active_keys(a.qp):
            if key[0] > round(b.t0 * 1e6) and key[0] != last:
                assert key in guess  # o1: active at t, guessed active at t
                slid += 1
    assert slid > 100


def test_a_new_single_support_brings_its_entry_corner(params):
    c, log = walk(params, 'constant')
    g = ActiveSetGuess(extrapolate=False)
    entries = 0
    for a, b in zip(log.steps, log.steps[1:], strict=False):
        g.update(a.qp, a.solution)
        last_new = b.qp.rows.phases[-1]
        if last_new.kind == 'single' and last_new not in a.qp.rows.phases:
            guess = g.guess(b.qp.rows, b.qp.t0)
            first = min(i for i, p in enumerate(b.qp.rows.phases) if p is last_new)
            t = b.qp.rows.keys[int(np.searchsorted(b.qp.rows.sample, first))][0]
            at_entry = {k for k in guess if k[0] == t and k[1][0][0] == last_new.step}
            assert len(at_entry) == 2  # o3: two edges meeting at a corner
            (e1, e2) = sorted(at_entry)
            assert {e1[1][1], e1[1][0]} & {e2[1][0], e2[1][1]}  # they share a vertex
            assert at_entry <= b.solution.active_keys(b.qp)  # and the optimum agrees
            entries += 1
    assert entries >= 10


def test_a_time_capped_solve_carries_its_working_set_into_the_next_guess(params):
    """After a push, a solve stopped at a cap returns its working set, and the next window
    starts from it (the last paragraph of Sec. III-C)."""
    push_time = 4.71
    capped = ActiveSetSolver(ActiveSetSettings(max_iter=6))
    c, log = walk(params, 'constant', pushes=[Push(push_time, (0.0, -0.1))], solver=capped)
    k = next(i for i, s in enumerate(log.steps) if s.t0 > push_time)
    stopped = [i for i in range(k, k + 20) if log.steps[i].solution.status.stopped_early]
    assert stopped, 'the push should need more than 6 iterations'
    i = stopped[0]
    a, b = log.steps[i], log.steps[i + 1]
    # rows at the window's last sample are held by the end of the horizon: the guess moves
    # them to the new last sample (guess.py); the others keep their absolute time
    t_last, t_new = a.qp.rows.keys[-1][0], b.qp.rows.keys[-1][0]
    working = {(t_new, key[1]) if key[0] == t_last else key
               for key in a.solution.active_keys(a.qp)}
    working = {key for key in working if key in b.qp.rows.index}
    g = ActiveSetGuess()
    g.update(a.qp, a.solution)
    assert working and working <= g.guess(b.qp.rows, b.qp.t0)
    # and the walk still never leaves the polygon: capped iterates are feasible
    assert log.worst_margin > -1e-3


def test_keys_are_compared_not_indices(params):
    key = RowKey(1_000_000, ((3, 0), (3, 1)))
    assert key == RowKey(1_000_000, ((3, 0), (3, 1)))
    assert key != RowKey(1_020_000, ((3, 0), (3, 1)))


def _row_values_as_before(qp, solution, near):
    """``guess._row_values`` as first written (every row's value, then the followed ones)."""
    from bisect import bisect_left

    rows = qp.rows
    c = qp.constraint_values(solution.U)  # (test_solvers: the dense E_bar U + e_bar to 1e-12)
    active = solution.active
    followed = c < near
    followed[active] = True
    followed = np.flatnonzero(followed)
    if not len(followed):
        return c, {}
    v = -np.maximum(c, 1e-12)
    on = active[solution.multipliers.take(active) > 0]
    v[on] = solution.multipliers.take(on)
    index = followed.tolist()
    keys = [rows.keys[i] for i in index]
    out = dict(zip(keys, v.take(followed).tolist(), strict=True))
    first = bisect_left(index, int(rows.sample.searchsorted(len(rows.phases) - 1)))
    for key, value in zip(keys[first:], v.take(followed).tolist()[first:], strict=True):
        out[('tail', key[1])] = value
    return c, out


def test_row_values_are_those_first_computed_bit_for_bit(params):
    """The row values the guess follows equal, bit for bit, those of the plain formulas
    from the rows' values, over a walk with a push."""
    from lmpc_walking_ros.core.guess import _row_values

    p = params.with_values(sampling_scheme='variable', sub_intervals=4)
    c = RecedingHorizonController(p, default_plan(), make_solver('active-set'))
    log = simulate(c, 2.0, pushes=[Push(1.0, (0.0, 0.1))])
    for s in log.steps[::3]:
        values, expected = _row_values(s.qp, s.solution, 0.02), _row_values_as_before(
            s.qp, s.solution, 0.02)
        assert values == expected[1] and list(values) == list(expected[1])


def test_a_plan_replanned_at_every_tick_keeps_the_solve_warm():
    """A planner in a loop sends a changed plan at every tick (footsteps a second or more
    ahead moved by up to 2 mm): the warm start carries the last solve by row key, so the
    solves stay at about one iteration (a reset made each one cold: 12 a tick on average,
    solve p50 9 -> 688 us on the node's loop), and every one is the optimum (quadprog's)."""
    from lmpc_walking_ros.core.footsteps import Footstep, FootstepPlan
    from lmpc_walking_ros.core.sampling import make_scheme
    from lmpc_walking_ros.core.simulation import initial_state
    from lmpc_walking_ros.core.solvers import SolverOptions

    params = load_walking_params()  # the shipped 5 ms loop, variable sampling
    plan = default_plan()
    c = RecedingHorizonController(params, plan, make_solver('active-set'), make_scheme(params))
    oracle = make_solver('quadprog', SolverOptions(tolerance=1e-9))
    rng = np.random.default_rng(0)
    state, iterations = initial_state(c.schedule), []
    for k in range(400):  # 2 s: a walk's start, double and single supports
        t = k * c.control_period
        step = c.step(t, state)
        c.prepare_next()
        iterations.append(step.solution.iterations)
        assert np.abs(step.U - oracle.solve(step.qp, None).U).max() < 1e-6
        state = step.next_state
        c.set_plan(FootstepPlan([Footstep(
            f.x + (rng.uniform(-0.002, 0.002) if f.time > t + 1.0 else 0.0), f.y, f.yaw,
            f.time) for f in plan.footsteps]))
    assert np.mean(iterations) < 1.5 and max(iterations) <= 4
