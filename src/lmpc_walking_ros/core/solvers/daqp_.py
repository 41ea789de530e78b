"""DAQP (dual active set, C): an outside reference for the benchmark, cold-started."""

from __future__ import annotations

import time

import daqp
import numpy as np

from ..qp import WindowQP
from .base import QPSolution, SolverOptions, SolverStatus, WarmStart

_EQUALITY = 5  # daqp's sense flag of an equality row


class DaqpSolver:
    name = 'daqp'

    def __init__(self, active_tol: float = 1e-10, tol: float = 1e-9,
                 options: SolverOptions | None = None) -> None:
        self.active_tol = active_tol
        self.tol = tol  # primal and dual tolerance; daqp's default 1e-6 m leaves 2e-5 in U
        self.iter_limit = 1000
        if options is not None:  # (no time limit in daqp)
            self.tol = options.tolerance if options.tolerance is not None else self.tol
            if options.max_iterations is not None:
                self.iter_limit = options.max_iterations

    def solve(self, qp: WindowQP, warm: WarmStart | None = None) -> QPSolution:
        p = qp.n_eq
        # daqp: blower <= A U <= bupper; ours: E_bar U >= -e_bar
        A = np.vstack((qp.A_eq, qp.E_bar)) if p else qp.E_bar
        upper = np.concatenate((qp.b_eq, np.full(qp.m, 1e30)))
        lower = np.concatenate((qp.b_eq, -qp.e_bar))
        sense = np.zeros(p + qp.m, dtype=np.int32)
        sense[:p] = _EQUALITY
        H = np.array(qp.seq.H)
        g = np.array(qp.g)
        A = np.ascontiguousarray(A)
        t = time.perf_counter()
        U, _, flag, info = daqp.solve(H, g, A, upper, lower, sense, primal_tol=self.tol,
                                      dual_tol=self.tol, iter_limit=self.iter_limit)
        elapsed = time.perf_counter() - t
        lam_all = -np.asarray(info['lam'])  # daqp's sign: negative on an active lower bound
        lam = lam_all[p:]
        status = SolverStatus.OPTIMAL if flag == 1 else (
            SolverStatus.INFEASIBLE if flag == -1 else SolverStatus.NUMERICAL_ERROR)
        return QPSolution(U=np.asarray(U), multipliers=lam,
                          active=np.flatnonzero(lam > self.active_tol), status=status,
                          iterations=int(info['iterations']), solve_time=elapsed,
                          solver=self.name, eq_multipliers=lam_all[:p])
