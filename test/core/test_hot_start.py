"""The active-set solver's hot start made ahead (``ActiveSetSolver.hot_start``, made by the
controller's ``prepare_next``): what the tick uses equals what it would have computed itself."""

import numpy as np
import pytest

from lmpc_walking_ros.core.controller import RecedingHorizonController
from lmpc_walking_ros.core.plans import default_plan
from lmpc_walking_ros.core.simulation import Push, simulate
from lmpc_walking_ros.core.solvers import make_solver
from lmpc_walking_ros.core.solvers.base import SolverStatus


def _walk(params, hot: bool, scheme: str, pushes=()):
    p = params.with_values(sampling_scheme=scheme, sub_intervals=4)
    c = RecedingHorizonController(p, default_plan(), make_solver('active-set'))
    if not hot:
        c.hot_start = None
    used = []
    if hot:  # count the solves the prepared hot start ended
        solver = c.solver
        inner = solver._hot

        def spy(qp, h, t_start):
            sol = inner(qp, h, t_start)
            used.append(sol is not None)
            return sol
        solver._hot = spy
    log = simulate(c, 4.0, pushes=pushes)
    return log, c, used


@pytest.mark.parametrize('scheme', ['constant', 'variable'])
def test_the_prepared_hot_start_gives_the_ticks_the_same_iterates(params, scheme):
    """The same walk (a push in it: misses and fallbacks to the full solve) with and without
    the hot start made ahead: the same jerks to 1e-12 at every tick, the same active sets
    and multipliers, the same guess statistics; most ticks end on the prepared path."""
    pushes = [Push(1.3, (0.0, 0.08)), Push(2.6, (0.08, 0.0))]  # absorbed by the walk
    a, ca, used = _walk(params, True, scheme, pushes)
    b, cb, _ = _walk(params, False, scheme, pushes)
    assert len(a.steps) == len(b.steps) >= 790
    for sa, sb in zip(a.steps, b.steps, strict=True):
        assert sa.mode == sb.mode and sa.solution.status == sb.solution.status
        np.testing.assert_allclose(sa.U, sb.U, rtol=0.0, atol=1e-12)
        np.testing.assert_array_equal(np.sort(sa.solution.active), np.sort(sb.solution.active))
        lam_a, lam_b = sa.solution.multipliers, sb.solution.multipliers
        assert np.abs(lam_a - lam_b).max() <= 1e-12 * max(1.0, np.abs(lam_b).max())
    assert ca.guess_stats == cb.guess_stats and ca.guess_stats.windows > 150
    # the prepared path ends most solves; a miss goes on from the same guess as without it
    assert len(used) >= 0.95 * len(a.steps) and sum(used) >= 0.9 * len(used)
    assert not all(used)


def test_a_hot_start_is_only_used_for_the_qp_it_was_made_for(params):
    """The hot start prepare_next made fits the next tick's QP and no other (other pins,
    other rows, other g terms); the tick after a skipped one solves in full, with the same
    result as without any hot start."""
    p = params.with_values(sampling_scheme='variable', sub_intervals=4)
    c = RecedingHorizonController(p, default_plan(), make_solver('active-set'))
    log = simulate(c, 0.99)
    last = log.steps[-1]
    assert last.tick < 3  # the next tick is in the same window
    hot = c.warm_starter._prepared[2].hot
    qp = last.qp
    ahead = c._pins_ahead  # made for the next tick of this window, after these jerks
    assert ahead.fits(qp.t0, last.tick + 1, c._applied) and not ahead.fits(qp.t0, last.tick,
                                                                             c._applied)
    assert c._rows.fits(qp.t0, qp.seq, c.schedule) and c._rows.rows.after(
        last.tick) is qp.rows  # the window's data, shared by its ticks
    nxt = c.window(qp.t0, last.window_state, c._pins_ahead.pins)
    assert hot is not None and hot.fits(nxt)
    assert not hot.fits(c.window(qp.t0, last.window_state, c._pins_ahead.pins.copy()))
    assert not hot.fits(qp)  # this tick's rows and pins
    ref = RecedingHorizonController(p, default_plan(), make_solver('active-set'))
    ref.hot_start = None
    simulate(ref, 0.99)
    t = last.t + 2 * c.control_period  # a tick skipped: the prepared one is not this QP's
    step = c.step(t, last.next_state)
    assert step.solution.status is SolverStatus.OPTIMAL and not hot.fits(step.qp)
    np.testing.assert_allclose(step.U, ref.step(t, last.next_state).U, rtol=0.0, atol=1e-12)


def test_states_at_are_the_previews_at_those_samples(params):
    """``states_at`` (rows of the three prediction blocks stacked, kept per samples) gives
    the previewed position, velocity and acceleration at the samples, twice the same."""
    p = params.with_values(sampling_scheme='variable', sub_intervals=4)
    c = RecedingHorizonController(p, default_plan(), make_solver('active-set'))
    step = simulate(c, 0.5).steps[-1]
    samples = np.array([0, 2, 5, step.qp.seq.N - 1])
    for _ in range(2):
        out = step.states_at(samples)
        assert out.shape == (4, 3, 2)
        for i, preview in enumerate((step.com, step.com_velocity, step.com_acceleration)):
            np.testing.assert_allclose(out[:, i], preview[samples], rtol=0.0, atol=1e-12)
