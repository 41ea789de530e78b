"""proxsuite ProxQP (dense) backend.

One ``proxqp.dense.QP`` object per problem size is kept across ticks and updated in place;
inequality rows are padded to a fixed capacity with free rows (a few more than the window
needs: padding costs time). Rows are scaled to unit norm (the first samples' rows of E_bar
are about 1e-3), and termination checks the duality gap as well as the residuals: with
residuals alone this QP reports SOLVED with jerk errors of 1e-4 to 1e-3, because the
multipliers reach about 3000.

``warm_start=True`` starts from the warm start's primal point and multipliers (the shifted
previous solution; zero multipliers outside the guessed active set) with a small proximal
parameter ``mu_in``: with proxsuite's default the warm start saves little. After a push, a
warm start far from the solution can end in a false PRIMAL_INFEASIBLE (seen in the
benchmark); any warm solve that does not end SOLVED is then redone cold, and the result
counts both solves' iterations and time.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, replace

import numpy as np
import proxsuite

from ..errors import SolverError
from ..qp import WindowQP
from .base import QPSolution, SolverOptions, SolverStatus, WarmStart

_INF = 1e20
_STATUS = {
    proxsuite.proxqp.PROXQP_SOLVED: SolverStatus.OPTIMAL,
    proxsuite.proxqp.PROXQP_MAX_ITER_REACHED: SolverStatus.MAX_ITER,
    proxsuite.proxqp.PROXQP_PRIMAL_INFEASIBLE: SolverStatus.INFEASIBLE,
    proxsuite.proxqp.PROXQP_SOLVED_CLOSEST_PRIMAL_FEASIBLE: SolverStatus.INFEASIBLE,
    proxsuite.proxqp.PROXQP_DUAL_INFEASIBLE: SolverStatus.NUMERICAL_ERROR,
}


@dataclass(frozen=True)
class ProxsuiteSettings:
    eps_abs: float = 1e-9  # residual tolerance (absolute; eps_rel = 0)
    eps_duality_gap: float = 1e-9  # duality-gap tolerance (absolute)
    check_duality_gap: bool = True  # False: residuals only (inaccurate here, see above)
    max_iter: int = 1000
    active_tol: float = 1e-9  # a row is active when its multiplier exceeds this
    cold_mu_in: float = 1e-1  # proxsuite's default proximal parameter of the inequalities
    warm_mu_in: float = 1e-6  # the same for a warm start
    headroom: int = 8  # spare rows in a new solver object


class _Slot:
    """A proxsuite QP of fixed dimensions and the padded buffers it is updated from."""

    def __init__(self, n: int, n_eq: int, capacity: int, settings: ProxsuiteSettings) -> None:
        self.qp = proxsuite.proxqp.dense.QP(n, n_eq, capacity)
        s = self.qp.settings
        s.eps_abs = settings.eps_abs
        s.eps_rel = 0.0
        s.check_duality_gap = settings.check_duality_gap
        s.eps_duality_gap_abs = settings.eps_duality_gap
        s.eps_duality_gap_rel = 0.0
        s.max_iter = settings.max_iter
        s.verbose = False
        s.compute_timings = False
        self.capacity = capacity
        self.C = np.zeros((capacity, n))
        self.l = np.full(capacity, -_INF)
        self.u = np.full(capacity, _INF)
        self.z = np.zeros(capacity)
        self.H_owner: object = None


class ProxsuiteSolver:
    """ProxQP dense; cold-started, or warm-started from the shifted previous solution."""

    def __init__(self, settings: ProxsuiteSettings | None = None, warm_start: bool = False,
                 options: SolverOptions | None = None) -> None:
        settings = settings or ProxsuiteSettings()
        if options is not None:  # (no time limit in proxsuite)
            changes = {}
            if options.tolerance is not None:
                changes.update(eps_abs=options.tolerance, eps_duality_gap=options.tolerance)
            if options.max_iterations is not None:
                changes['max_iter'] = options.max_iterations
            settings = replace(settings, **changes)
        self.settings = settings
        self.warm_start = warm_start
        self.name = 'proxsuite-shifted' if warm_start else 'proxsuite'
        self._slots: dict[tuple[int, int], _Slot] = {}

    def _slot(self, qp: WindowQP) -> _Slot:
        key = (qp.n, qp.n_eq)
        slot = self._slots.get(key)
        if slot is None or slot.capacity < qp.m:
            capacity = max(qp.m, slot.capacity if slot else 0) + self.settings.headroom
            slot = _Slot(qp.n, qp.n_eq, capacity, self.settings)
            self._slots[key] = slot
        return slot

    def solve(self, qp: WindowQP, warm: WarmStart | None = None) -> QPSolution:
        slot = self._slot(qp)
        m = qp.m
        E = qp.E_bar
        scale = 1.0 / np.linalg.norm(E, axis=1)
        slot.C[:m] = E * -scale[:, None]
        slot.C[m:] = 0.0
        slot.u[:m] = qp.e_bar * scale
        slot.u[m:] = _INF
        A, b = (qp.A_eq, qp.b_eq) if qp.n_eq else (None, None)
        use_warm = self.warm_start and warm is not None and warm.U is not None
        if use_warm:
            slot.z[:] = 0.0
            if warm.multipliers is not None:
                slot.z[:m] = warm.multipliers / scale
        t = time.perf_counter()
        iterations = 0
        try:
            for warm_now in ((True, False) if use_warm else (False,)):
                mu_in = self.settings.warm_mu_in if warm_now else self.settings.cold_mu_in
                if slot.H_owner is not qp.seq:
                    slot.qp.init(qp.seq.H, qp.g, A, b, slot.C, slot.l, slot.u, mu_in=mu_in)
                    slot.H_owner = qp.seq
                else:
                    slot.qp.update(g=qp.g, A=A, b=b, C=slot.C, l=slot.l, u=slot.u,
                                   mu_in=mu_in)
                if warm_now:
                    slot.qp.settings.initial_guess = proxsuite.proxqp.InitialGuess.WARM_START
                    slot.qp.solve(warm.U, None, slot.z)
                else:
                    slot.qp.settings.initial_guess = (
                        proxsuite.proxqp.InitialGuess.NO_INITIAL_GUESS)
                    slot.qp.solve()
                iterations += int(slot.qp.results.info.iter)
                if slot.qp.results.info.status == proxsuite.proxqp.PROXQP_SOLVED:
                    break
        except (RuntimeError, ValueError) as exc:
            raise SolverError(f'proxsuite failed: {exc}') from exc
        elapsed = time.perf_counter() - t
        res = slot.qp.results
        lam = res.z[:m] * scale
        status = _STATUS.get(res.info.status, SolverStatus.NUMERICAL_ERROR)
        return QPSolution(
            U=np.array(res.x), multipliers=lam,
            active=np.flatnonzero(lam > self.settings.active_tol), status=status,
            iterations=iterations, solve_time=elapsed, solver=self.name,
            eq_multipliers=-np.array(res.y) if qp.n_eq else np.zeros(0))
