"""eq. 1-4 and the condensed prediction matrices (eq. 6-8) against step-by-step integration."""

import numpy as np
import pytest

from lmpc_walking_ros.core.errors import InputError
from lmpc_walking_ros.core.lip import A_k, B_k, C_zmp, integrate, zmp
from lmpc_walking_ros.core.params import LipParams
from lmpc_walking_ros.core.prediction import Prediction


def test_constant_jerk_integration_is_exact_polynomial():
    x0, v0, a0, j, T = 0.1, 0.3, -0.5, 2.0, 0.04
    x = integrate(np.array([x0, v0, a0]), j, T)
    assert x[0] == pytest.approx(x0 + v0 * T + a0 * T**2 / 2 + j * T**3 / 6, abs=1e-15)
    assert x[1] == pytest.approx(v0 + a0 * T + j * T**2 / 2, abs=1e-15)
    assert x[2] == pytest.approx(a0 + j * T, abs=1e-15)
    # splitting an interval changes nothing (piecewise-constant jerk)
    half = integrate(integrate(np.array([x0, v0, a0]), j, T / 2), j, T / 2)
    np.testing.assert_allclose(half, x, atol=1e-15)
    np.testing.assert_allclose(A_k(T) @ [x0, v0, a0] + B_k(T) * j, x, atol=1e-15)


def test_zmp_is_com_minus_h_over_g_acceleration():
    lip = LipParams()
    s = np.array([0.2, 1.0, 3.0])
    assert zmp(s, lip) == pytest.approx(0.2 - 0.814 / 9.81 * 3.0)
    assert C_zmp(lip) @ s == pytest.approx(zmp(s, lip))


@pytest.mark.parametrize('intervals', [
    [0.02] * 75,
    [0.005] * 4 + [0.02] * 74,
    [0.02, 0.04, 0.06, 0.06, 0.02, 0.04, 0.06, 0.02, 0.02, 0.06],
])
def test_prediction_matches_step_by_step_integration(intervals):
    lip = LipParams()
    p = Prediction.build(intervals, lip)
    rng = np.random.default_rng(1)
    x0 = rng.normal(size=3)
    U = rng.normal(scale=5.0, size=len(intervals))
    s = x0.copy()
    for j, (T, u) in enumerate(zip(intervals, U, strict=True)):
        s = integrate(s, u, T)
        assert p.Pps[j] @ x0 + p.Ppu[j] @ U == pytest.approx(s[0], abs=1e-12)
        assert p.Pvs[j] @ x0 + p.Pvu[j] @ U == pytest.approx(s[1], abs=1e-12)
        assert p.Pas[j] @ x0 + p.Pau[j] @ U == pytest.approx(s[2], abs=1e-12)
        assert p.Ps[j] @ x0 + p.Pu[j] @ U == pytest.approx(zmp(s, lip), abs=1e-12)
    np.testing.assert_allclose(p.times, np.cumsum(intervals))
    assert np.allclose(np.triu(p.Pu, 1), 0.0)  # causal: z_j depends on u_0..u_{j-1}
    assert np.all(np.abs(np.diag(p.Pu)) > 0)  # invertible (Sec. III-D)


def test_prediction_is_read_only():
    p = Prediction.build([0.02] * 5, LipParams())
    with pytest.raises(ValueError):
        p.Pu[0, 0] = 1.0


@pytest.mark.parametrize('bad', [[], [0.02, 0.0], [0.02, -0.01], [0.02, float('nan')]])
def test_prediction_refuses_bad_intervals(bad):
    with pytest.raises(InputError):
        Prediction.build(bad, LipParams())
