"""The state filter (core/estimation.py): it smooths an estimator's noise, follows a lasting
departure of the robot from the model without bias, and takes a push as it is."""

from __future__ import annotations

import math

import numpy as np
import pytest

from lmpc_walking_ros.core.estimation import StateFilter, StateNoise
from lmpc_walking_ros.core.lip import integrate

T = 0.005
SIGMA = np.array([0.003, 0.02, 0.3])[:, None]
OMEGA = math.sqrt(9.81 / 0.814)


def _run(filt: StateFilter, truth_jerk, ticks: int, offset=None, seed: int = 0):
    """A robot on the model's jerk (or ``truth_jerk`` of its own), measured with the issue's
    noise; the filter predicts with the model's jerk from its own estimate. Returns the
    errors of the estimate (ticks, 3, 2) and of the measurement."""
    rng = np.random.default_rng(seed)
    truth = np.zeros((3, 2)) if offset is None else offset.copy()
    est = np.zeros((3, 2))
    errs, raw = [], []
    for k in range(ticks):
        jerk = np.array([np.sin(k * T * 3.0), np.cos(k * T * 2.0)])
        truth = integrate(truth, jerk + truth_jerk, T)
        predicted = integrate(est, jerk, T)
        z = truth + rng.standard_normal((3, 2)) * SIGMA
        est, _ = filt.update(predicted, z)
        errs.append(est - truth)
        raw.append(z - truth)
    return np.array(errs), np.array(raw)


def test_the_noise_is_smoothed():
    filt = StateFilter(T, StateNoise())
    errs, raw = _run(filt, 0.0, 4000)
    e = errs[500:]  # (past the first settling)
    assert e[:, 0].std() < raw[500:, 0].std() / 3  # position: 3 mm -> under 1 mm
    assert e[:, 1].std() < raw[500:, 1].std() / 2  # velocity: 20 mm/s -> under 10
    assert not e[:, 2].any()  # the model's acceleration, exactly the robot's here
    xi = e[:, 0] + e[:, 1] / OMEGA
    predicted = filt.capture_point_sigma(OMEGA)
    # (the filter's figure counts the disturbance too: this robot has none, so less)
    assert 0.5 * predicted < xi.std() < 1.33 * predicted
    assert abs(e[:, :2].mean()) < 0.2 * e[:, :2].std()  # no bias


def test_a_lasting_departure_is_followed_without_bias():
    """The robot 0.05 m/s faster than the model (below the gate: not taken at once): after
    a few time constants (0.32 s on the shipped values) the estimate has it, within the
    noise."""
    offset = np.zeros((3, 2))
    offset[1] = 0.05
    filt = StateFilter(T, StateNoise())
    assert max(filt.time_constants()) < 0.4
    errs, _ = _run(filt, 0.0, 2000, offset)
    late = errs[1000:]
    assert abs(late[:, 1].mean()) < 0.003  # [m/s] the velocity offset learned
    assert abs(late[:, 0].mean()) < 0.001


def test_a_push_is_taken_at_once_and_noise_never_is():
    filt = StateFilter(T, StateNoise())
    predicted = np.zeros((3, 2))
    pushed = predicted.copy()
    pushed[1, 1] = 0.5
    pushed[2] = 3.0  # (an estimator's acceleration: not used)
    est, sigmas = filt.update(predicted, pushed)
    assert sigmas > 5 and np.array_equal(est[:2], pushed[:2]) and not est[2].any()
    # 20 000 noisy measurements of a robot exactly on the model: none beyond the gate
    rng = np.random.default_rng(1)
    worst = max(filt.update(predicted, rng.standard_normal((3, 2)) * SIGMA)[1]
                for _ in range(20000))
    assert worst < 5


def test_a_push_below_the_gate_is_taken_within_a_few_periods():
    """0.07 m/s (3.5 of the innovation's sigmas, below the gate of 5): not noise, since it
    lasts; the running mean of the innovations sees it within a few periods and the measured
    state is taken. Noise alone never trips it (the test above draws 20 000)."""
    filt = StateFilter(T, StateNoise())
    predicted = np.zeros((3, 2))
    pushed = predicted.copy()
    pushed[1, 1] = 0.07
    taken = None
    for k in range(20):
        est, _ = filt.update(predicted, pushed)
        if np.array_equal(est[:2], pushed[:2]):
            taken = k
            break
    assert taken is not None and 0 < taken <= 5


def test_a_bad_setting_is_refused():
    with pytest.raises(ValueError, match='period > 0'):
        StateFilter(0.0, StateNoise())
    with pytest.raises(ValueError, match='gate > 0'):
        StateFilter(T, StateNoise(gate=0.0))
