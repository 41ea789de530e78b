"""How much of a measured CoM state to trust: a steady-state Kalman filter of the CoM
position and velocity on the paper's model (eq. 3), one per loop, the same gains for both
axes.

The model predicts the state at the control instant exactly for a robot that follows the
references: x_pred = A_k x + B_k u over the control period, with the jerk u applied (eq. 3).
Its acceleration is the one the robot was told to realise (the ZMP it was sent, c_ddot =
(c - z) / zeta): the filter keeps it. A state estimator reports position and velocity with
white noise of standard deviations R = diag(sigma_p, sigma_v)^2. The robot departs from the
model by what its stabiliser, its multibody dynamics and small pushes do: a white
acceleration of standard deviation ``disturbance`` over each period, Q = sigma_w^2 G G^T,
G = [T^2 / 2, T]. The filter's estimate

    x = x_pred + K (z - x_pred),   K = P (P + R)^-1

with P the stationary a-priori covariance (the discrete algebraic Riccati equation, solved
once per setting), is what the QP starts from: the noise is smoothed over the filter's time
constants (tens of milliseconds) while a lasting departure is followed without bias.

A departure the disturbance cannot explain is not noise: when the innovation z - x_pred of
either axis lies beyond ``gate`` standard deviations (its Mahalanobis distance under S = P +
R), or its running mean over the last few periods does (an exponential mean with time
constant ``persistence``, judged against the mean's own spread under noise: a departure
that lasts, a push below the gate), the filter takes the measured position and velocity as
they are: a push is seen at once, or within a few periods.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property

import numpy as np
import scipy.linalg

from .lip import Array

_FLOOR = 1e-9  # the smallest noise a sigma stands for (a singular R has no filter)


@dataclass(frozen=True)
class StateNoise:
    """What the state estimator and the model are trusted to (standard deviations)."""

    position: float = 0.003  # [m] of the measured CoM position
    velocity: float = 0.02  # [m/s] of its velocity
    disturbance: float = 0.05  # [m/s^2] the robot's departure from the model's acceleration
    gate: float = 5.0  # innovations beyond this many sigmas are taken as they are
    persistence: float = 0.02  # [s] the running mean's time constant (a lasting departure)


@dataclass(frozen=True)
class _Gains:
    K: Array  # (2, 2) the Kalman gain of (position, velocity)
    S_inv: Array  # (2, 2) the inverse innovation covariance
    P: Array  # (2, 2) the a-posteriori covariance


class StateFilter:
    """The filter of one control period (see the module); ``update`` for each new measured
    state, the prediction given by the caller (the loop's model at that instant)."""

    def __init__(self, period: float, noise: StateNoise) -> None:
        if not (period > 0.0 and noise.gate > 0.0):
            raise ValueError(f'a filter needs a period > 0 and a gate > 0, got {period}, '
                             f'{noise.gate}')
        self.period = float(period)
        self.noise = noise
        self._gate2 = noise.gate * noise.gate
        a = min(1.0, period / noise.persistence) if noise.persistence > 0 else 1.0
        self._alpha = a  # the running mean's weight, and its variance's factor under noise
        self._mean_gate2 = self._gate2 * a / (2.0 - a)
        self._mean = np.zeros((2, 2))  # running mean of the innovations (rows p, v; axes)

    @cached_property
    def gains(self) -> _Gains:
        T, n = self.period, self.noise
        A = np.array([[1.0, T], [0.0, 1.0]])  # eq. 3 on (c, c_dot), c_ddot a known input
        G = np.array([T * T / 2.0, T])
        sigma = np.maximum([n.position, n.velocity], _FLOOR)
        R = np.diag(sigma * sigma)
        Q = max(n.disturbance, _FLOOR) ** 2 * np.outer(G, G) + _FLOOR ** 2 * np.eye(2)
        P = scipy.linalg.solve_discrete_are(A.T, np.eye(2), Q, R)  # a priori, stationary
        S_inv = np.linalg.inv(P + R)
        K = P @ S_inv
        return _Gains(K=K, S_inv=S_inv, P=(np.eye(2) - K) @ P)

    def update(self, predicted: Array, measured: Array) -> tuple[Array, float]:
        """(the estimate (3, 2), the larger axis's innovation in sigmas): the predicted
        position and velocity corrected by the measured ones, or the measured ones when the
        innovation lies beyond the gate; the acceleration row is the prediction's."""
        g = self.gains
        y = measured[:2] - predicted[:2]  # (2, 2) innovations, one column per axis
        d2 = y * (g.S_inv @ y)  # (the Mahalanobis distances: summed over the rows)
        worst = float(max(d2[0, 0] + d2[1, 0], d2[0, 1] + d2[1, 1]))
        mean = self._mean
        mean *= 1.0 - self._alpha
        mean += self._alpha * y
        m2 = mean * (g.S_inv @ mean)
        lasting = float(max(m2[0, 0] + m2[1, 0], m2[0, 1] + m2[1, 1])) > self._mean_gate2
        out = predicted.copy()
        if worst > self._gate2 or lasting:
            out[:2] = measured[:2]
            mean[:] = 0.0
        else:
            out[:2] += g.K @ y
        return out, math.sqrt(max(worst, 0.0))

    def capture_point_sigma(self, omega: float) -> float:
        """[m] the standard deviation of the estimate's capture point c + c_dot / omega, per
        axis, with noise alone (what a viability tolerance must exceed)."""
        w = np.array([1.0, 1.0 / omega])
        return float(math.sqrt(w @ self.gains.P @ w))

    def time_constants(self) -> tuple[float, float]:
        """[s] how fast the estimate follows a departure (the error's modes)."""
        A = np.array([[1.0, self.period], [0.0, 1.0]])
        ev = np.abs(np.linalg.eigvals((np.eye(2) - self.gains.K) @ A))
        tau = sorted(-self.period / math.log(e) for e in ev)
        return tau[0], tau[1]
