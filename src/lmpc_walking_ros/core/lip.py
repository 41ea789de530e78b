"""The jerk-controlled linear inverted pendulum, eq. 1-4 of Dimitrov et al. (2008).

One axis: state x_hat = [x, x_dot, x_ddot], input the piecewise-constant jerk over T_k.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np
from numpy.typing import NDArray

from .params import LipParams

Array = NDArray[np.float64]


def A_k(T: float) -> Array:
    """State transition over an interval of length T (eq. 3)."""
    return np.array([[1.0, T, T * T / 2.0],
                     [0.0, 1.0, T],
                     [0.0, 0.0, 1.0]])


def B_k(T: float) -> Array:
    """Jerk input over an interval of length T (eq. 3)."""
    return np.array([T ** 3 / 6.0, T * T / 2.0, T])


@lru_cache(maxsize=64)
def _AB(T: float) -> tuple[Array, Array]:
    """(A_k, B_k) of one interval length, read-only (the loop uses a handful of lengths)."""
    A, B = A_k(T), B_k(T)
    A.setflags(write=False)
    B.setflags(write=False)
    return A, B


def C_zmp(lip: LipParams) -> Array:
    """ZMP output row z = C x_hat (eq. 1, 4)."""
    return np.array([1.0, 0.0, -lip.zeta])


def integrate(state: Array, jerk: Array | float, T: float) -> Array:
    """State after applying a constant jerk for T seconds (eq. 3).

    ``state`` is (3,) or (3, k) for k axes at once, ``jerk`` a scalar or (k,).
    """
    A, B = _AB(float(T))
    return A @ state + np.multiply.outer(B, jerk)


def zmp(state: Array, lip: LipParams) -> Array:
    """ZMP of a state (3,) or states (3, k) (eq. 1)."""
    return state[0] - lip.zeta * state[2]
