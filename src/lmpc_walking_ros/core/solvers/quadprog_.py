"""quadprog (Goldfarb-Idnani dual active set): the independent oracle of the tests and an
outside reference of the benchmark. It refactorises H on every call."""

from __future__ import annotations

import time

import numpy as np
import quadprog

from ..errors import SolverError
from ..qp import WindowQP
from .base import QPSolution, SolverOptions, SolverStatus, WarmStart


class QuadprogSolver:
    name = 'quadprog'

    def __init__(self, active_tol: float = 1e-10, options: SolverOptions | None = None) -> None:
        self.active_tol = active_tol  # (quadprog has no tolerance, cap or time limit to set)

    def solve(self, qp: WindowQP, warm: WarmStart | None = None) -> QPSolution:
        p = qp.n_eq
        C = np.vstack((qp.A_eq, qp.E_bar)).T if p else qp.E_bar.T
        b = np.concatenate((qp.b_eq, -qp.e_bar)) if p else -qp.e_bar
        H = np.array(qp.seq.H)
        t = time.perf_counter()
        try:
            U, _, _, iters, lam_all, _ = quadprog.solve_qp(H, -qp.g, np.ascontiguousarray(C),
                                                           b, p)
        except ValueError as exc:
            if 'constraints are inconsistent' in str(exc):
                return QPSolution(U=np.zeros(qp.n), multipliers=np.zeros(qp.m),
                                  active=np.zeros(0, dtype=np.intp),
                                  status=SolverStatus.INFEASIBLE, iterations=0,
                                  solve_time=time.perf_counter() - t, solver=self.name)
            raise SolverError(f'quadprog failed: {exc}') from exc
        elapsed = time.perf_counter() - t
        lam = lam_all[p:]
        return QPSolution(U=U, multipliers=lam, active=np.flatnonzero(lam > self.active_tol),
                          status=SolverStatus.OPTIMAL, iterations=int(iters[0]),
                          solve_time=elapsed, solver=self.name, eq_multipliers=lam_all[:p])
