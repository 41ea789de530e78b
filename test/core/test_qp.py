"""The QP of eq. 10-12 against its definition (eq. 11) computed directly."""

import numpy as np
import pytest

from core.problems import schedule_of
from lmpc_walking_ros.core.controller import RecedingHorizonController
from lmpc_walking_ros.core.errors import InputError
from lmpc_walking_ros.core.qp import SequenceQP
from lmpc_walking_ros.core.sampling import make_scheme
from lmpc_walking_ros.core.solvers import make_solver


@pytest.fixture(scope='module')
def window(params, turning_plan):
    c = RecedingHorizonController(params, turning_plan, make_solver('quadprog'))
    state = np.array([[0.3, 0.1], [0.2, -0.1], [0.5, 0.3]])
    return c.window(3.0, state)


def test_hessian_symmetric_positive_definite(window):
    H = window.seq.H
    np.testing.assert_allclose(H, H.T, atol=1e-12)
    assert np.linalg.eigvalsh(H).min() > 0.9  # jerk weight 1 bounds it from below
    np.testing.assert_allclose(window.seq.L @ window.seq.L.T, window.seq.H_axis, atol=1e-9)


def test_objective_is_eq11(params, window):
    w, p = params.weights, window.seq.prediction
    N = window.seq.N
    U = np.random.default_rng(3).normal(scale=10.0, size=2 * N)
    x, y = window.x_hat, window.y_hat

    def both(Ps, Pu, Ux, Uy):
        return np.concatenate((Ps @ x + Pu @ Ux, Ps @ y + Pu @ Uy))

    S_ref = np.concatenate((window.s_ref[:, 0], window.s_ref[:, 1]))

    def eq11(U):
        S = both(p.Pps, p.Ppu, U[:N], U[N:])
        V = both(p.Pvs, p.Pvu, U[:N], U[N:])
        return 0.5 * (w.jerk_weight * U @ U + w.alpha * V @ V
                      + w.beta * (S - S_ref) @ (S - S_ref))

    const = eq11(np.zeros(2 * N))  # eq. 12 drops the terms without U
    assert window.objective(U) + const == pytest.approx(eq11(U), rel=1e-10)


def test_constraint_rows_are_the_zmp_inside_the_polygons(window):
    U = np.random.default_rng(4).normal(scale=10.0, size=window.n)
    Zx, Zy = window.zmp(U)
    dense = window.E_bar @ U + window.e_bar
    np.testing.assert_allclose(dense, window.constraint_values(U), atol=1e-12)
    for k in range(window.seq.N):
        poly = window.rows.phases[k].polygon
        mine = dense[window.rows.sample == k]
        np.testing.assert_allclose(mine, poly.normals @ [Zx[k], Zy[k]] + poly.offsets,
                                   atol=1e-12)


def test_reference_is_support_centre(params, turning_plan, window):
    sch = schedule_of(turning_plan, params)
    times = window.t0 + window.seq.prediction.times
    bounds = np.array([p.start for p in sch.phases[1:]])
    inside = [j for j, t in enumerate(times) if np.min(np.abs(bounds - t)) > 0.025]
    assert len(inside) > 50
    for j in inside:
        np.testing.assert_allclose(window.s_ref[j], sch.phase_at(times[j]).reference)


def test_the_papers_qp_has_no_terminal_term(params, window):
    """capture_weight = 0 (the dataclass default, config/hrp2_plain.yaml): eq. 11-12 as
    printed, checked above."""
    assert params.weights.capture_weight == 0.0 and window.seq.capture_gain == 0.0


@pytest.fixture(scope='module')
def capture_window(params, turning_plan):
    """A pinned window of the 5 ms loop on variable sampling, with the terminal cost."""
    p = params.with_values(sampling_scheme='variable', sub_intervals=4, capture_weight=2.0)
    c = RecedingHorizonController(p, turning_plan, make_solver('quadprog'))
    state = np.array([[0.3, 0.1], [0.2, -0.1], [0.5, 0.3]])
    return p, c.window(3.0, state, pins=np.array([[1.0, -2.0], [0.5, 0.5]]))


def test_objective_is_eq11_plus_the_terminal_capture_cost(capture_window):
    """Time-weighted eq. 11 plus gamma / 2 |xi_N - xi_ref|^2 per axis, gamma =
    capture_weight / T_1, xi_N = c_N + c_dot_N / omega of the last previewed state."""
    p, window = capture_window
    w, pr, seq = p.weights, window.seq.prediction, window.seq
    N, T1, omega = seq.N, p.preview.sampling_period, p.lip.omega
    k = np.asarray(pr.intervals) / T1  # T_k / T_1
    U = np.random.default_rng(5).normal(scale=10.0, size=2 * N)
    target = window.capture_target

    def eq11(U):
        total = 0.0
        for axis in range(2):
            u = U[axis * N:(axis + 1) * N]
            x = window.state[:, axis]
            S, V = pr.Pps @ x + pr.Ppu @ u, pr.Pvs @ x + pr.Pvu @ u
            xi = S[-1] + V[-1] / omega
            total += (w.jerk_weight * k @ u ** 2 + w.alpha * k @ V ** 2
                      + w.beta * k @ (S - window.s_ref[:, axis]) ** 2
                      + w.capture_weight / T1 * (xi - target[axis]) ** 2)
        return 0.5 * total

    assert seq.capture_gain == pytest.approx(2.0 / 0.02)
    const = eq11(np.zeros(2 * N))
    assert window.objective(U) + const == pytest.approx(eq11(U), rel=1e-10)


def test_the_terminal_weight_is_the_same_in_every_sequence(params):
    """A terminal term, counted once: not weighted by T_N / T_1 (the last interval is 20, 40
    or 60 ms in the variable pattern), nor by N or T_p: H gains gamma Pxu Pxu^T with gamma =
    capture_weight / T_1 in every sequence of both schemes."""
    for scheme in ('constant', 'variable'):
        base = params.with_values(sampling_scheme=scheme)
        plain = make_scheme(base).sequences
        terminal = make_scheme(base.with_values(capture_weight=0.6)).sequences
        for a, b in zip(plain, terminal, strict=True):
            pr = a.prediction
            Pxu = pr.Ppu[-1] + pr.Pvu[-1] / params.lip.omega
            np.testing.assert_allclose(b.H_axis - a.H_axis, 30.0 * np.outer(Pxu, Pxu),
                                       rtol=1e-9, atol=1e-9)
            assert b.capture_gain == pytest.approx(30.0)


def test_a_terminal_cost_needs_its_target_and_the_lips_omega(params):
    seq = make_scheme(params.with_values(capture_weight=1.0)).sequences[0]
    state, s_ref = np.zeros((3, 2)), np.zeros((seq.N, 2))
    with pytest.raises(InputError, match='target'):
        seq.gradient(state, s_ref)
    with pytest.raises(InputError, match='omega'):
        SequenceQP(seq.prediction, seq.weights)


def test_a_plan_prepared_off_the_tick_gives_the_window_of_one_set_directly(params,
                                                                          turning_plan):
    """prepare_plan builds the rows (and the terminal target) of the window the plan is taken
    in, against the new plan's own capture region, not the plan in use's."""
    from lmpc_walking_ros.core.plans import walking_plan

    p = params.with_values(sampling_scheme='variable', sub_intervals=4, capture_weight=2.0)
    state = np.array([[0.3, 0.1], [0.2, -0.1], [0.5, 0.3]])
    direct = RecedingHorizonController(p, turning_plan, make_solver('quadprog'))
    prepared = RecedingHorizonController(p, walking_plan(6), make_solver('quadprog'),
                                         scheme=direct.scheme)
    prepared.set_plan(prepared.prepare_plan(turning_plan, 3.0))
    a, b = direct.window(3.0, state), prepared.window(3.0, state)
    np.testing.assert_array_equal(a.capture_target, b.capture_target)
    np.testing.assert_array_equal(a.g, b.g)
    assert a.rows.keys == b.rows.keys
