"""The 5 ms loop with the first interval split in four and the applied jerks pinned
(Sec. III-E-1, eq. 15-16)."""

import numpy as np
import pytest

from lmpc_walking_ros.core.controller import RecedingHorizonController
from lmpc_walking_ros.core.lip import integrate
from lmpc_walking_ros.core.plans import default_plan
from lmpc_walking_ros.core.simulation import Push, initial_state, simulate
from lmpc_walking_ros.core.solvers import make_solver


def controller(params, scheme='constant', sub=4, solver='quadprog'):
    p = params.with_values(sampling_scheme=scheme, sub_intervals=sub)
    return RecedingHorizonController(p, default_plan(), make_solver(solver))


@pytest.mark.parametrize('scheme', ['constant', 'variable'])
def test_four_ticks_reproduce_one_20ms_solve_without_noise(params, scheme):
    c = controller(params, scheme)
    assert c.control_period == pytest.approx(0.005)
    log = simulate(c, 3.0)
    windows = 0
    for k in range(0, len(log.steps) - 4, 4):
        first = log.steps[k]
        assert first.tick == 0 and first.qp.n_pins == 0
        N = first.qp.seq.N
        for j in range(1, 4):
            later = log.steps[k + j]
            assert later.tick == j and later.qp.n_pins == j and later.t0 == first.t0
            # the same problem: the same plan, and the jerk of sub-interval j
            np.testing.assert_allclose(later.U, first.U, atol=1e-7)
            np.testing.assert_allclose(later.jerk, [first.U[j], first.U[N + j]], atol=1e-7)
            # S~0, back-estimated from the measured state with the applied jerks
            np.testing.assert_allclose(later.window_state, first.state, atol=1e-12)
        windows += 1
    assert windows >= 140


def test_pinned_scheme_is_the_20ms_problem(params):
    """Time-weighted, the split window solves nearly the 20 ms problem: its four jerks
    average to the 20 ms jerk and the previews agree."""
    c20 = controller(params, sub=1)
    log = simulate(c20, 2.0)
    c5 = controller(params)
    for step in log.steps[40::10]:
        s5 = c5.step(step.t0, step.state)
        N5 = s5.qp.seq.N
        assert np.mean(s5.U[:4]) == pytest.approx(step.jerk[0], rel=0.05, abs=0.05)
        assert np.mean(s5.U[N5:N5 + 4]) == pytest.approx(step.jerk[1], rel=0.05, abs=0.05)
        np.testing.assert_allclose(s5.zmp[3:], step.zmp, atol=1e-3)


def test_pinned_scheme_reacts_to_a_push_within_5ms(params):
    """A push 7 ms into a window: the 5 ms loop changes the jerk at the next tick (10 ms);
    the plain 20 ms scheme keeps its jerk until the next window (20 ms)."""
    t_push = 3.007
    dv = (0.0, -0.1)
    results = {}
    for sub in (4, 1):
        for pushed in (False, True):
            c = controller(params, sub=sub, solver='active-set')
            pushes = [Push(t_push, dv)] if pushed else []
            log = simulate(c, 3.03, pushes=pushes)
            jerk_at = {round(s.t * 1000): s.jerk for s in log.steps}
            # the jerk in force over [3.010, 3.015]
            in_force = jerk_at.get(3010, jerk_at.get(3000))
            results[sub, pushed] = in_force
    assert np.abs(results[4, True] - results[4, False]).max() > 1.0  # reacts at 10 ms
    np.testing.assert_allclose(results[1, True], results[1, False])  # still blind


def test_a_push_between_ticks_never_makes_the_pinned_qp_infeasible(params):
    c = controller(params, solver='active-set')
    state = initial_state(c.schedule)
    for j in range(4):
        s = c.step(2.0 + 0.005 * j, state)
        assert s.solution.ok and not s.fallback
        state = s.next_state.copy()
        state[1] += [0.0, 0.4]  # a hard shove before every tick
    # the pinned rows (past and present samples) were left out of the QP
    assert s.qp.rows.sample.min() == 3


def test_skipped_ticks_pin_the_jerks_of_the_last_plan(params):
    c = controller(params)
    log = simulate(c, 2.0)
    state = log.steps[-1].next_state
    first = c.step(2.0, state)
    N = first.qp.seq.N
    # tick 1 never comes; tick 2 pins the jerks of sub-intervals 0 and 1 from tick 0's plan
    s1 = integrate(state, first.jerk, 0.005)
    s2 = integrate(s1, [first.U[1], first.U[N + 1]], 0.005)
    second = c.step(2.01, s2)
    assert second.tick == 2 and second.qp.n_pins == 2
    np.testing.assert_allclose(second.qp.pins, [[first.U[0], first.U[N]],
                                                [first.U[1], first.U[N + 1]]])
    np.testing.assert_allclose(second.U, first.U, atol=1e-7)
