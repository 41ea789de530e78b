"""proxsuite ProxQP (dense) backend.

Build once, update in place: one ``proxqp.dense.QP`` object per sampling sequence and pin
count (eq. 16c), initialised once with that sequence's H (``prepare(scheme)`` does it for
every sequence of a scheme ahead of time; otherwise on first use), then updated each tick
with g, the pins b and the rows only. The pins' A depends only on their count: it is given
at initialisation and never again. Inequality rows are padded to a fixed capacity with free
rows (a few more than the windows need: padding costs time; a window with more rows grows
its object once).

Rows are scaled to unit norm: a row of E_bar is [n_x Pu[k], n_y Pu[k]] with a unit normal,
so its norm is |Pu[k]|, precomputed per sequence with Pu / |Pu[k]| (the first samples'
rows are about 1e-3). Ruiz equilibration is computed once, at initialisation, on rows of the
windows' structure (``_typical_rows``), and kept by every update: without it the default
walk's warm solves need 3 iterations instead of 2 and the cold ones lose a digit
(``preconditioner=False`` to compare).

Termination checks the duality gap as well as the residuals: with residuals alone this QP
reports SOLVED with jerk errors of 1e-4 to 1e-3, because the multipliers reach about 3000.

``warm_start=True`` starts from the warm start's primal point and multipliers (the shifted
previous solution; zero multipliers outside the guessed active set) with a small proximal
parameter ``mu_in``: with proxsuite's default the warm start saves little. After a push, a
warm start far from the solution can end in a false PRIMAL_INFEASIBLE (seen in the
benchmark); any warm solve that does not end SOLVED is then redone cold, and the result
counts both solves' iterations and time.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, replace

import numpy as np
import proxsuite

from ..errors import SolverError
from ..qp import SequenceQP, WindowQP
from .base import QPSolution, SolverOptions, SolverStatus, WarmStart

_INF = 1e20
_STATUS = {
    proxsuite.proxqp.PROXQP_SOLVED: SolverStatus.OPTIMAL,
    proxsuite.proxqp.PROXQP_MAX_ITER_REACHED: SolverStatus.MAX_ITER,
    proxsuite.proxqp.PROXQP_PRIMAL_INFEASIBLE: SolverStatus.INFEASIBLE,
    proxsuite.proxqp.PROXQP_SOLVED_CLOSEST_PRIMAL_FEASIBLE: SolverStatus.INFEASIBLE,
    proxsuite.proxqp.PROXQP_DUAL_INFEASIBLE: SolverStatus.NUMERICAL_ERROR,
}
_WARM = proxsuite.proxqp.InitialGuess.WARM_START
_COLD = proxsuite.proxqp.InitialGuess.NO_INITIAL_GUESS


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
    preconditioner: bool = True  # Ruiz equilibration at initialisation (see above)


def _capacity_hint(seq: SequenceQP) -> int:
    """Rows a window of ``seq`` needs on the nominal gait: 4 per single-support sample, 6 per
    double-support one (about a quarter of them, with the neighbourhood rule)."""
    return math.ceil(4.5 * seq.N)


def _typical_rows(Pu_unit: np.ndarray, capacity: int) -> np.ndarray:
    """Unit rows with the structure of a window's, for equilibration before any window: at
    every sample the four edges of an axis-aligned sole, n = +-x, +-y (the squared normals of
    any rectangle's four edges sum to 2 per axis whatever its yaw, so the column norms are
    those of the real rows), then free rows."""
    N = Pu_unit.shape[0]
    C = np.zeros((capacity, 2 * N))
    rows = min(capacity // 4, N)
    for j, (sx, sy) in enumerate(((1, 0), (-1, 0), (0, 1), (0, -1))):
        C[j:4 * rows:4, :N] = sx * Pu_unit[:rows]
        C[j:4 * rows:4, N:] = sy * Pu_unit[:rows]
    return C


class _Slot:
    """A proxsuite QP for one sequence and pin count, and the padded buffers it is updated
    from."""

    def __init__(self, seq: SequenceQP, n_eq: int, capacity: int,
                 settings: ProxsuiteSettings) -> None:
        n, N = seq.n, seq.N
        self.seq = seq
        self.capacity = capacity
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
        # |E_bar row| = |Pu[k]| (unit normals): unit rows are n . (Pu[k] / |Pu[k]|)
        Pu = seq.prediction.Pu
        self.norm = np.linalg.norm(Pu, axis=1)
        self.Pu_unit = Pu / self.norm[:, None]
        self.C = np.zeros((capacity, n))
        self._C3 = self.C.reshape(capacity, 2, N)  # row r: [C^x_r, C^y_r]
        self.l = np.full(capacity, -_INF)
        self.u = np.full(capacity, _INF)
        self.z = np.zeros(capacity)
        self.m = 0  # rows written in C by the last update
        A = b = None
        if n_eq:  # U^x_i and U^y_i pinned, i < P (eq. 16c): A depends only on P
            P = n_eq // 2
            A = np.zeros((n_eq, n))
            A[np.arange(n_eq), np.concatenate((np.arange(P), N + np.arange(P)))] = 1.0
            b = np.zeros(n_eq)
        C0 = self.C
        if settings.preconditioner:  # equilibrate on rows of the windows' structure
            C0 = _typical_rows(self.Pu_unit, capacity)
        self.qp.init(seq.H, np.zeros(n), A, b, C0, self.l, self.u,
                     compute_preconditioner=settings.preconditioner,
                     mu_in=settings.cold_mu_in)

    def load(self, qp: WindowQP) -> np.ndarray:
        """Write the window's unit rows into the buffers; returns the rows' 1 / |E_bar row|."""
        rows, m = qp.rows, qp.m
        k = rows.sample
        scale = 1.0 / self.norm[k]
        # C U <= u is -E_bar U <= e_bar: row r = -[n_x, n_y] (x) Pu[k] / |Pu[k]|
        np.multiply(self.Pu_unit.take(k, 0)[:, None, :], -rows.normals[:, :, None],
                    out=self._C3[:m])
        Zs = qp.Zs2
        self.u[:m] = rows.values(Zs[:, 0], Zs[:, 1]) * scale
        if self.m > m:  # rows of a larger window before: free again
            self.C[m:self.m] = 0.0
            self.u[m:self.m] = _INF
        self.m = m
        return scale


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
        self._slots: dict[tuple[SequenceQP, int], _Slot] = {}
        self._prepared: object = None

    def prepare(self, scheme) -> None:
        """Initialise one QP object per sequence of ``scheme`` (a ``SamplingScheme``) and pin
        count 0 .. sub_intervals - 1, so that no tick pays an initialisation. Idempotent."""
        if self._prepared is scheme:
            return
        for seq in scheme.sequences:
            for P in range(scheme.sub_intervals):
                key = (seq, 2 * P)
                if key not in self._slots:
                    self._slots[key] = _Slot(seq, 2 * P, _capacity_hint(seq)
                                             + self.settings.headroom, self.settings)
        self._prepared = scheme

    def _slot(self, qp: WindowQP) -> _Slot:
        key = (qp.seq, qp.n_eq)
        slot = self._slots.get(key)
        if slot is None or slot.capacity < qp.m:
            capacity = max(qp.m, slot.capacity if slot else 0) + self.settings.headroom
            slot = _Slot(qp.seq, qp.n_eq, capacity, self.settings)
            self._slots[key] = slot
        return slot

    def solve(self, qp: WindowQP, warm: WarmStart | None = None) -> QPSolution:
        t = time.perf_counter()
        slot = self._slot(qp)
        m = qp.m
        scale = slot.load(qp)
        b = qp.b_eq if qp.n_eq else None
        use_warm = self.warm_start and warm is not None and warm.U is not None
        if use_warm:
            slot.z[:] = 0.0
            if warm.multipliers is not None:
                slot.z[:m] = warm.multipliers / scale
        iterations = 0
        solver = slot.qp
        try:
            for warm_now in ((True, False) if use_warm else (False,)):
                mu_in = self.settings.warm_mu_in if warm_now else self.settings.cold_mu_in
                if iterations == 0:
                    solver.update(g=qp.g, b=b, C=slot.C, u=slot.u, mu_in=mu_in)
                else:  # the cold redo: the same data, another mu_in
                    solver.update(mu_in=mu_in)
                if warm_now:
                    solver.settings.initial_guess = _WARM
                    solver.solve(warm.U, None, slot.z)
                else:
                    solver.settings.initial_guess = _COLD
                    solver.solve()
                iterations += int(solver.results.info.iter)
                if solver.results.info.status == proxsuite.proxqp.PROXQP_SOLVED:
                    break
        except (RuntimeError, ValueError) as exc:
            raise SolverError(f'proxsuite failed: {exc}') from exc
        res = solver.results
        lam = res.z[:m] * scale
        status = _STATUS.get(res.info.status, SolverStatus.NUMERICAL_ERROR)
        out = QPSolution(
            U=np.array(res.x), multipliers=lam,
            active=np.flatnonzero(lam > self.settings.active_tol), status=status,
            iterations=iterations, solve_time=0.0, solver=self.name,
            eq_multipliers=-np.array(res.y) if qp.n_eq else np.zeros(0))
        out.solve_time = time.perf_counter() - t
        return out
