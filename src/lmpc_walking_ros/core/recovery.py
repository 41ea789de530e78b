"""The recovery QP: the window's QP with its ZMP rows softened by an exact (L1) penalty.

    min_{U, s}  1/2 U^T H U + g^T U + rho sum_k s_k
    s.t.        E_bar U + e_bar + S s >= 0,   s >= 0,   A_eq U = b_eq      (eq. 10-12, 16c)

with one slack s_k >= 0 [m] per sample, shared by that sample's rows (S[r, k] = 1 for the rows
of sample k): s_k is how far the ZMP of sample k may leave its polygon. The penalty is exact:
when the hard QP is feasible with multipliers lam, s = 0 and the hard solution solve this
problem as soon as rho >= max_k sum_{r in k} lam_r (the KKT conditions of s_k read
rho - sum_{r in k} lam_r = mu_k >= 0), so the hard solution comes back whenever one exists;
when none does, the ZMP leaves the polygons by the least L1 distance the cost allows.

``PENALTY`` = 1e6 is set by measurement: the largest multiplier at the optimum on the
benchmark walks is about 1.4e4 (0.1 m/s push, ``lmpc-walking-bench``), and about 7e4 on walks
pushed at 95% of the largest push the footsteps can absorb (``lmpc-walking-bench --pushes``);
a sample has at most two active rows (a vertex). 1e6 leaves a factor of 7 over twice the
latter; much larger values only worsen the conditioning of the solve.

A small curvature mu s_k^2 / 2 on the slacks (``slack_curvature``) makes the Hessian positive
definite and keeps the penalty exact (the condition at s = 0 is the same). The problem is
solved by quadprog (Goldfarb-Idnani, dual active set), a code path independent of the hard
solvers (the primal active set, proxsuite), with the Hessian's inverse Cholesky factor built
once per sampling sequence from H's (``SequenceQP.L``). About 1 ms on the 5 ms loop's
windows (105 variables, 200 rows; proxsuite takes 7-15 ms on the same problem): it runs only
when the hard solve failed.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
import quadprog
import scipy.linalg

from .errors import SolverError
from .lip import Array
from .qp import SequenceQP, WindowQP
from .solvers.base import QPSolution, SolverStatus

PENALTY = 1e6  # rho [cost / m], see the module's docstring


@dataclass(frozen=True)
class RecoverySettings:
    penalty: float = PENALTY  # rho [cost / m]
    slack_curvature: float = 1.0  # mu [cost / m^2]
    active_tol: float = 1e-9  # a row is active when its multiplier exceeds this


@dataclass(frozen=True)
class Recovery:
    """A recovery solve: the solution (multipliers of the ZMP rows) and the slacks."""

    solution: QPSolution
    slack: Array  # (N,) s_k [m]; zero where the ZMP stays inside

    @property
    def violation(self) -> float:
        """The largest slack [m]: 0 when the hard solution came back."""
        return float(self.slack.max(initial=0.0))


class RecoveryQP:
    """The soft QP of a window (see the module's docstring)."""

    name = 'recovery'

    def __init__(self, settings: RecoverySettings | None = None) -> None:
        self.settings = settings or RecoverySettings()
        self._factors: dict[SequenceQP, Array] = {}

    def _inverse_factor(self, seq: SequenceQP) -> Array:
        """R^-1 with R^T R = blockdiag(H, mu I): quadprog's ``factorized`` input."""
        Rinv = self._factors.get(seq)
        if Rinv is None:
            N, n = seq.N, seq.n
            Linv_T = scipy.linalg.solve_triangular(seq.L, np.eye(N), lower=True).T
            Rinv = np.zeros((n + N, n + N))
            Rinv[:N, :N] = Rinv[N:n, N:n] = Linv_T  # H_axis = L L^T: R = L^T, R^-1 = L^-T
            Rinv[n:, n:] = np.eye(N) / np.sqrt(self.settings.slack_curvature)
            self._factors[seq] = Rinv
        return Rinv

    def solve(self, window: WindowQP) -> Recovery:
        """Solve the soft QP of ``window``; SolverError if quadprog fails."""
        N, n, m, p = window.seq.N, window.n, window.m, window.n_eq
        rows = window.rows
        E = window.E_bar
        scale = 1.0 / np.linalg.norm(E, axis=1)  # unit rows (the first samples' are ~1e-3)
        # constraints C^T x >= b, the p equalities first (quadprog's layout)
        C = np.zeros((n + N, p + m + N))
        if p:
            C[:n, :p] = window.A_eq.T
        C[:n, p:p + m] = (E * scale[:, None]).T
        C[n + rows.sample, p + np.arange(m)] = scale
        C[n + np.arange(N), p + m + np.arange(N)] = 1.0  # s >= 0
        b = np.concatenate((window.b_eq, -window.e_bar * scale, np.zeros(N)))
        a = -np.concatenate((window.g, np.full(N, self.settings.penalty)))
        t = time.perf_counter()
        try:
            x, _, _, iters, lam_all, _ = quadprog.solve_qp(
                self._inverse_factor(window.seq), a, C, b, p, True)
        except ValueError as exc:
            raise SolverError(f'quadprog failed on the recovery QP: {exc}') from exc
        elapsed = time.perf_counter() - t
        lam = lam_all[p:p + m] * scale
        ok = bool(np.all(np.isfinite(x)))
        sol = QPSolution(U=x[:n], multipliers=lam,
                         active=np.flatnonzero(lam > self.settings.active_tol),
                         status=SolverStatus.OPTIMAL if ok else SolverStatus.NUMERICAL_ERROR,
                         iterations=int(iters[0]), solve_time=elapsed, solver=self.name,
                         eq_multipliers=lam_all[:p])
        return Recovery(solution=sol, slack=np.maximum(x[n:], 0.0))
