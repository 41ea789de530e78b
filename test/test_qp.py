"""The QP of eq. 10-12 against its definition (eq. 11) computed directly."""

import numpy as np
import pytest

from conftest import schedule_of
from lmpc_walking_ros.core.controller import RecedingHorizonController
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
