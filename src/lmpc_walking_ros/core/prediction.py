"""Condensed prediction matrices for a sequence of sampling intervals (eq. 6-8).

For one axis and window start state x_hat_k, with U = [u_0 .. u_{N-1}] the jerks over
T_1 .. T_N and samples at t_j = T_1 + .. + T_j (j = 1..N):

    Z = Ps x_hat_k + Pu U            ZMP at the samples            (eq. 7)
    X = Pps x_hat_k + Ppu U          CoM position
    V = Pvs x_hat_k + Pvu U          CoM velocity
    Acc = Pas x_hat_k + Pau U        CoM acceleration

Built once per sampling sequence; both axes share them (eq. 8).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .errors import InputError
from .lip import A_k, Array, B_k, C_zmp
from .params import LipParams


@dataclass(frozen=True, eq=False)
class Prediction:
    """Prediction matrices of one sampling sequence (every array is read-only)."""

    intervals: tuple[float, ...]
    times: Array  # t_j relative to the window start, (N,)
    Ps: Array
    Pu: Array
    Pps: Array
    Ppu: Array
    Pvs: Array
    Pvu: Array
    Pas: Array
    Pau: Array

    @property
    def N(self) -> int:
        return len(self.intervals)

    @classmethod
    def build(cls, intervals: tuple[float, ...] | list[float], lip: LipParams) -> Prediction:
        """Iterate eq. 3 N times and stack eq. 4 (eq. 6)."""
        T = tuple(float(t) for t in intervals)
        if not T or any(not np.isfinite(t) or t <= 0.0 for t in T):
            raise InputError(f'sampling intervals must be positive and finite, got {T}')
        N = len(T)
        state_s = np.zeros((N, 3, 3))  # d x_hat_j / d x_hat_k
        state_u = np.zeros((N, 3, N))  # d x_hat_j / d U
        Phi = np.eye(3)
        Gam = np.zeros((3, N))
        for j, Tj in enumerate(T):
            A = A_k(Tj)
            Phi = A @ Phi
            Gam = A @ Gam
            Gam[:, j] = B_k(Tj)
            state_s[j] = Phi
            state_u[j] = Gam
        C = C_zmp(lip)
        mats = {
            'Ps': np.einsum('i,nij->nj', C, state_s), 'Pu': np.einsum('i,nij->nj', C, state_u),
            'Pps': state_s[:, 0, :], 'Ppu': state_u[:, 0, :],
            'Pvs': state_s[:, 1, :], 'Pvu': state_u[:, 1, :],
            'Pas': state_s[:, 2, :], 'Pau': state_u[:, 2, :],
        }
        mats = {k: np.ascontiguousarray(v) for k, v in mats.items()}
        mats['times'] = np.cumsum(T)
        for m in mats.values():
            m.setflags(write=False)
        return cls(intervals=T, **mats)
