"""proxsuite ProxQP (dense) backend.

Build once, update in place: one ``proxqp.dense.QP`` object per size (variables, pin count of
eq. 16c), shared by the sequences of that size (the 40 of the default variable scheme have
the same 2N), initialised once (``prepare(scheme)`` does it for every size of a scheme ahead
of time; otherwise on first use), then updated each tick with g, the pins b and the rows,
and H when the window's sequence is not the one the object holds. One object rather than one
per sequence keeps its buffers in the cache from one tick to the next (about a sixth of a
warm solve on the benchmark's variable scheme). The pins' A depends only on their count: it
is given at initialisation and never again. Inequality rows are padded to a fixed capacity
with free rows (a few more than the windows need: padding costs time; a window with more
rows grows its object once).

Rows are scaled to unit norm: a row of E_bar is [n_x Pu[k], n_y Pu[k]] with a unit normal,
so its norm is |Pu[k]|, precomputed per sequence with Pu / |Pu[k]| (the first samples'
rows are about 1e-3). Ruiz equilibration is computed once, at initialisation, on rows of the
windows' structure (``_typical_rows``) and the first sequence's H, and kept by every update
(for every sequence of the size: their H differ little): without it the cold solves lose a
digit (``preconditioner=False`` to compare).

Termination checks the duality gap as well as the residuals: with residuals alone this QP
reports SOLVED with jerk errors of 1e-4 to 1e-3, because the multipliers reach about 3000.

``warm_start=True`` starts from the warm start's primal point and multipliers (the shifted
previous solution; zero multipliers outside the guessed active set). Near the solution the
proximal parameters can be tiny (``warm_rho``, ``warm_mu_in``, ``warm_mu_eq``: the proximal
terms' pull towards the start is what a cold solve needs and a warm one does not), and the
first Newton step on the guessed active set then lands on the optimum: one iteration in
about 85% of the default walk's windows, two with proxsuite's proximal defaults (rho 1e-6,
mu_in 1e-6). The fixed part of a call (the update's copies and scaling of H and the rows,
the KKT factorisation) costs two to three iterations, so the second iteration was a third of
a warm solve. With such small parameters a wrong guess can end in SOLVED at a point whose
multipliers of rows the guess had wrongly active are negative (|dU| up to 3e-2 with every
residual below 1e-11): a warm solve is accepted only when SOLVED within ``warm_max_iter``
iterations and with no multiplier below ``-dual_tol``. Otherwise (a wrong guess, a push:
about 2-5% of the default walk's windows) it is redone from the same start with proxsuite's
proximal parameters and a small mu_in (``redo_*``: the warm start of before, 2 to 22
iterations), and cold if that fails too (after a push, a warm start far from the solution
can end in a false PRIMAL_INFEASIBLE); the result counts every solve's iterations and time.
The cap of 3 keeps the redone windows' cost (the p99) down: with a cap of 5 a wrong guess
spent 5 iterations before its redo.

Screening (``screen_margin``, ``screen_rows``): a warm solve is first made on the rows within
1 cm of their bound at the warm start's U (ZMP distance to the edge, eq. 10) and the guessed
ones, about 8 of the variable scheme's 132 rows and 15 of the constant one's 316, in an
object of 12, 24 or 48 rows (the smallest they fit in; equilibrated at initialisation on
rows spread over the horizon). Its solution is the whole QP's when it breaks none of the
rows left out (their multipliers zero, the KKT conditions hold on every row); the rows it
breaks (by more than ``eps_abs``) are added and it is solved again, once (about 2% of the
default walk's windows). With a warm start already at the optimum (standing) the tiny
proximal parameters can stall just above the tolerance on so few rows: that solve is redone
on the same rows with the ``redo_*`` parameters (about 6% of windows). Anything else (rows
that do not fit, a rejected redo, rows still broken) falls back on the whole QP, as above
(``screen_outcomes`` counts each). The copies and scaling of C, the KKT factorisation's
rows and each iteration's products then cost in proportion to a few rows rather than all:
``lmpc-walking-bench``'s proxsuite-shifted median drops by about a third on the constant
scheme (n = 150) and a sixth on the variable one (n = 64), where the fixed part of a call
(the dense factorisation of H + rho I, the Python around it) dominates. The Python around
proxsuite is kept to few numpy calls: the rows' values by one product for both axes
(``WindowQP.constraint_values``), the results read through views taken once per object, and
the rows left out checked one by one only when a row could have reached its bound (in the
first round, none can when max|Pu[k]| |U - U0| <= screen_margin: about half the variable
scheme's windows). On the variable scheme, in the benchmark's rotation of modes (caches
cold; an ad-hoc profile timing the objects' calls, not a repo command), a screened call is
then about 95 us of proxsuite (update 18, solve 77, as before) and 65 us of numpy and
bindings around it (90 before; the rows' values about 10 each time they are made, the rows'
copy 12); callgrind counts 0.93 M instructions a call, 0.71 M of them in proxsuite (1.04 M
and 0.72 M before). proxsuite's dense solver factorises H + rho I again on every solve after
an update with ``initial_guess=WARM_START`` (its source: only
WARM_START_WITH_PREVIOUS_RESULT keeps the factorisation, and only with no matrix updated,
while the rows change every window), so that part is fixed, as are the variables (2N) and so
the factorisation's size. Tried and not kept (no gain beyond noise, or slower): PrimalLDLT
for the small objects (3 iterations instead of 1), nb_iterative_refinement 1 to 3, no
infeasibility checks, no duality-gap check, other equilibrations of the small objects, C in
column-major order (the bindings take row-major: a copy), margins of 5 mm and 2 cm, one
screened object per sequence (no H to copy, but each object's buffers out of the cache: 176
us against 156-160), a diagonal Hessian (after a change of variables; proxsuite factorises
it densely all the same: 40 us against 42 on a synthetic QP of this size). The cold solves
(``warm_start=False``) never screen.
"""

from __future__ import annotations

import math
import time
from collections import Counter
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
_SOLVED = proxsuite.proxqp.PROXQP_SOLVED
_MU_MIN_IN = 1e-8  # proxsuite's defaults for a cold solve: the floor of mu_in, and the cap
_MAX_ITER_IN = 1500  # of the inner (Newton) iterations of one outer one
_WARM = proxsuite.proxqp.InitialGuess.WARM_START
_COLD = proxsuite.proxqp.InitialGuess.NO_INITIAL_GUESS
_MIN = np.minimum.reduce  # (ndarray.min goes through numpy's Python layer)
_NO_PINS = np.zeros(0)
_NO_PINS.setflags(write=False)


def _accepted(status, z: np.ndarray, dual_tol: float) -> bool:
    """A warm solve is accepted: SOLVED with no multiplier z below -dual_tol."""
    return status == _SOLVED and _MIN(z, initial=0.0) >= -dual_tol


@dataclass(frozen=True)
class ProxsuiteSettings:
    eps_abs: float = 1e-9  # residual tolerance (absolute; eps_rel = 0)
    eps_duality_gap: float = 1e-9  # duality-gap tolerance (absolute)
    check_duality_gap: bool = True  # False: residuals only (inaccurate here, see above)
    max_iter: int = 1000
    active_tol: float = 1e-9  # a row is active when its multiplier exceeds this
    cold_mu_in: float = 1e-1  # proxsuite's default proximal parameter of the inequalities
    cold_rho: float = 1e-6  # proxsuite's default primal proximal parameter
    cold_mu_eq: float = 1e-3  # proxsuite's default proximal parameter of the pins
    warm_mu_in: float = 1e-11  # the same three for a warm start (see above)
    warm_rho: float = 1e-9
    warm_mu_eq: float = 1e-9
    warm_max_iter: int = 3  # a warm solve needing more is redone
    dual_tol: float = 1e-9  # a warm solve with a multiplier below -dual_tol is redone
    redo_mu_in: float = 1e-6  # the redo of a rejected warm solve: warm, proxsuite's rho and
    redo_rho: float = 1e-6  # mu_eq, a small mu_in (then cold if that fails too)
    redo_mu_eq: float = 1e-3
    headroom: int = 8  # spare rows in a new solver object
    preconditioner: bool = True  # Ruiz equilibration at initialisation (see above)
    # a warm solve first on the rows within screen_margin [m] of their bound at the warm
    # start (and the guessed ones), in an object of screen_rows rows (see above); 0: off
    screen_margin: float = 0.01
    screen_rows: tuple[int, ...] = (12, 24, 48)


def _capacity_hint(seq: SequenceQP) -> int:
    """Rows a window of ``seq`` needs on the nominal gait: 4 per single-support sample, 6 per
    double-support one (about a quarter of them, with the neighbourhood rule)."""
    return math.ceil(4.5 * seq.N)


def _spread_rows(Pu_unit: np.ndarray, capacity: int) -> np.ndarray:
    """``_typical_rows`` for an object of few rows (the screened one): the four edges at
    samples spread over the whole horizon rather than at its first ones."""
    N = Pu_unit.shape[0]
    samples = np.linspace(0, N - 1, min(N, max(1, capacity // 4))).round().astype(int)
    C = np.zeros((capacity, 2 * N))
    rows = len(samples)
    for j, (sx, sy) in enumerate(((1, 0), (-1, 0), (0, 1), (0, -1))):
        C[j:4 * rows:4, :N] = sx * Pu_unit[samples]
        C[j:4 * rows:4, N:] = sy * Pu_unit[samples]
    return C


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


class _Rows:
    """A sequence's unit rows: |E_bar row| = |Pu[k]| (unit normals), so a unit row is
    n . (Pu[k] / |Pu[k]|)."""

    def __init__(self, seq: SequenceQP) -> None:
        Pu = seq.prediction.Pu
        norm = np.linalg.norm(Pu, axis=1)
        self.inv_norm = 1.0 / norm
        self.Pu_unit = Pu / norm[:, None]
        self.neg_Pu_unit = -self.Pu_unit  # C U <= u is -E_bar U <= e_bar
        # max_k |Pu[k]|^2: |n . Pu[k] dU2| <= |Pu[k]| |dU| for a unit normal n, so no row's
        # value E_bar U + e_bar moves by more than sqrt(max_norm_sq |dU|^2)
        self.max_norm_sq = float((norm * norm).max())


class _Slot:
    """A proxsuite QP for one size (variables, pins, row capacity), shared by the sequences
    of that size, and the padded buffers it is updated from."""

    def __init__(self, seq: SequenceQP, rows: _Rows, n_eq: int, capacity: int,
                 settings: ProxsuiteSettings, spread: bool = False) -> None:
        n, N = seq.n, seq.N
        self.seq = seq  # whose H the object holds
        self.origin = seq  # whose H (and rows' structure) its equilibration was computed on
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
            C0 = (_spread_rows if spread else _typical_rows)(rows.Pu_unit, capacity)
        self.qp.init(seq.H, np.zeros(n), A, b, C0, self.l, self.u,
                     compute_preconditioner=settings.preconditioner,
                     mu_in=settings.cold_mu_in)
        # the results' info and arrays, read once: views of buffers the object allocated at
        # construction and every solve overwrites (test_solvers checks they stay live)
        res = self.qp.results
        self.res_info, self.res_x, self.res_y, self.res_z = res.info, res.x, res.y, res.z

    def load(self, qp: WindowQP, unit: _Rows) -> np.ndarray:
        """Write the window's unit rows into the buffers; returns the rows' 1 / |E_bar row|."""
        rows, m = qp.rows, qp.m
        k = rows.sample
        scale = unit.inv_norm.take(k)
        # row r = -[n_x, n_y] (x) Pu[k] / |Pu[k]|
        np.multiply(unit.neg_Pu_unit.take(k, 0)[:, None, :], rows.normals[:, :, None],
                    out=self._C3[:m])
        Zs = qp.Zs2
        np.multiply(rows.values(Zs[:, 0], Zs[:, 1]), scale, out=self.u[:m])
        if self.m > m:  # rows of a larger window before: free again (and their z: a
            self.C[m:self.m] = 0.0  # free row's nonzero start is a false certificate of
            self.u[m:self.m] = _INF  # primal infeasibility)
            self.z[m:self.m] = 0.0
        self.m = m
        return scale

    def load_rows(self, qp: WindowQP, unit: _Rows, idx: np.ndarray) -> np.ndarray:
        """Write the window's unit rows ``idx`` (at most the capacity) into the buffers, as
        ``load`` does all of them; returns their 1 / |E_bar row|."""
        rows, m = qp.rows, len(idx)
        k = rows.sample.take(idx)
        scale = unit.inv_norm.take(k)
        np.multiply(unit.neg_Pu_unit.take(k, 0)[:, None, :], rows.normals.take(idx, 0)[:, :, None],
                    out=self._C3[:m])
        np.multiply(qp.e_bar.take(idx), scale, out=self.u[:m])
        if self.m > m:
            self.C[m:self.m] = 0.0
            self.u[m:self.m] = _INF
            self.z[m:self.m] = 0.0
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
        self._slots: dict[tuple[int, int], _Slot] = {}
        # the warm solves' first attempt: (variables, pins, rows) -> object
        self._screened: dict[tuple[int, int, int], _Slot] = {}
        # how the warm solves ended: 'first round', 'second round' (screened) or 'whole QP'
        self.screen_outcomes: Counter[str] = Counter()
        self._rows: dict[SequenceQP, _Rows] = {}
        self._prepared: object = None

    def prepare(self, scheme) -> None:
        """Initialise one QP object per size of the sequences of ``scheme`` (a
        ``SamplingScheme``) and pin count 0 .. sub_intervals - 1, and every sequence's unit
        rows, so that no tick pays an initialisation. Idempotent."""
        if self._prepared is scheme:
            return
        # the unit rows of this scheme's sequences only (a rebuilt scheme drops the old ones)
        self._rows = {seq: self._unit(seq) for seq in scheme.sequences}
        first: dict[int, SequenceQP] = {}
        capacity: dict[int, int] = {}
        for seq in scheme.sequences:
            first.setdefault(seq.n, seq)
            capacity[seq.n] = max(capacity.get(seq.n, 0),
                                  _capacity_hint(seq) + self.settings.headroom)
        for n, seq in first.items():
            for P in range(scheme.sub_intervals):
                slot = self._slots.get((n, 2 * P))
                # a new scheme (other weights: another H) gets objects equilibrated on its own
                if slot is None or slot.capacity < capacity[n] or slot.origin not in self._rows:
                    self._slots[n, 2 * P] = _Slot(seq, self._rows[seq], 2 * P, capacity[n],
                                                  self.settings)
                for rows in self.settings.screen_rows if self._screening else ():
                    small = self._screened.get((n, 2 * P, rows))
                    if small is None or small.origin not in self._rows:
                        self._screened[n, 2 * P, rows] = self._small(seq, 2 * P, rows)
        self._prepared = scheme

    @property
    def _screening(self) -> bool:
        return self.warm_start and self.settings.screen_margin > 0

    def _small(self, seq: SequenceQP, n_eq: int, rows: int) -> _Slot:
        st = self.settings
        slot = _Slot(seq, self._unit(seq), n_eq, rows, st, spread=True)
        ps = slot.qp.settings  # only warm solves, always with these (as _solve_warm sets)
        ps.initial_guess = _WARM
        ps.max_iter = st.warm_max_iter
        ps.max_iter_in = min(st.warm_max_iter, _MAX_ITER_IN)
        ps.mu_min_in = min(st.warm_mu_in, _MU_MIN_IN)
        return slot

    def _unit(self, seq: SequenceQP) -> _Rows:
        rows = self._rows.get(seq)
        if rows is None:
            rows = self._rows[seq] = _Rows(seq)
        return rows

    def _slot(self, qp: WindowQP) -> _Slot:
        key = (qp.n, qp.n_eq)
        slot = self._slots.get(key)
        if slot is None or slot.capacity < qp.m:
            capacity = max(qp.m, slot.capacity if slot else 0) + self.settings.headroom
            slot = _Slot(qp.seq, self._unit(qp.seq), qp.n_eq, capacity, self.settings)
            self._slots[key] = slot
        return slot

    def solve(self, qp: WindowQP, warm: WarmStart | None = None) -> QPSolution:
        t = time.perf_counter()
        iterations = 0  # of rejected warm solves
        warm_ok = self.warm_start and warm is not None and warm.U is not None
        if warm_ok and self._screening:
            try:
                out, iterations = self._solve_screened(qp, warm)
            except (RuntimeError, ValueError) as exc:
                raise SolverError(f'proxsuite failed: {exc}') from exc
            if out is None:
                self.screen_outcomes['whole QP'] += 1
            if out is not None:
                out.solve_time = time.perf_counter() - t
                return out
        slot = self._slot(qp)
        m = qp.m
        scale = slot.load(qp, self._unit(qp.seq))
        b = qp.b_eq if qp.n_eq else None
        H = None
        if slot.seq is not qp.seq:  # another sequence of this size: its H
            H = qp.seq.H
            slot.seq = qp.seq
        st = self.settings
        solver = slot.qp
        try:
            if warm_ok:
                z = slot.z
                if warm.multipliers is not None:
                    np.divide(warm.multipliers, scale, out=z[:m])
                else:
                    z[:m] = 0.0
                solver.update(H=H, g=qp.g, b=b, C=slot.C, u=slot.u, rho=st.warm_rho,
                              mu_eq=st.warm_mu_eq, mu_in=st.warm_mu_in)
                if not self._solve_warm(solver, warm.U, z, st.warm_max_iter,
                                        min(st.warm_mu_in, _MU_MIN_IN)):
                    # the redo: the same data and start, proxsuite's proximal parameters
                    iterations += int(solver.results.info.iter)
                    solver.update(rho=st.redo_rho, mu_eq=st.redo_mu_eq, mu_in=st.redo_mu_in)
                    if not self._solve_warm(solver, warm.U, z, st.max_iter, _MU_MIN_IN):
                        iterations += int(solver.results.info.iter)  # then cold
                        solver.update(rho=st.cold_rho, mu_eq=st.cold_mu_eq,
                                      mu_in=st.cold_mu_in)
                        self._solve_cold(solver)
            else:
                solver.update(H=H, g=qp.g, b=b, C=slot.C, u=slot.u, rho=st.cold_rho,
                              mu_eq=st.cold_mu_eq, mu_in=st.cold_mu_in)
                self._solve_cold(solver)
        except (RuntimeError, ValueError) as exc:
            raise SolverError(f'proxsuite failed: {exc}') from exc
        res = solver.results
        iterations += int(res.info.iter)
        lam = res.z[:m] * scale
        status = _STATUS.get(res.info.status, SolverStatus.NUMERICAL_ERROR)
        out = QPSolution(
            U=np.array(res.x), multipliers=lam,
            active=np.flatnonzero(lam > st.active_tol), status=status,
            iterations=iterations, solve_time=0.0, solver=self.name,
            eq_multipliers=-np.array(res.y) if qp.n_eq else np.zeros(0))
        out.solve_time = time.perf_counter() - t
        return out

    def _solve_screened(self, qp: WindowQP, warm: WarmStart) -> tuple[QPSolution | None, int]:
        """The warm solve on the rows near their bound only: those within ``screen_margin``
        of it at the warm start's U and the guessed ones; then the rows the solution breaks
        (by more than ``eps_abs`` [m]) are added and it is solved again from there, once.
        The solution, with zero multipliers on the rows left out, is the whole QP's when it
        breaks none of them (the KKT conditions hold on every row). Returns it, or None when
        it still breaks rows after the second round, when a solve is rejected as a warm one
        would be, or when the rows do not fit (the whole QP is then solved as without
        screening); and the iterations spent."""
        st = self.settings
        seq = qp.seq
        unit = self._unit(seq)
        lam = warm.multipliers
        U0 = U = warm.U
        margin = st.screen_margin
        keep = qp.constraint_values(U) < margin
        if lam is not None:
            keep |= lam > 0.0
        b = qp.b_eq if qp.n_eq else None
        n, n_eq, m = qp.n, qp.n_eq, qp.m
        iterations = 0
        for round_ in ('first round', 'second round'):
            idx = keep.nonzero()[0]
            k = len(idx)
            for rows in st.screen_rows:  # the smallest object the rows fit in
                if rows >= k:
                    break
            else:
                return None, iterations
            slot = self._screened.get((n, n_eq, rows))
            if slot is None:
                slot = self._screened[n, n_eq, rows] = self._small(seq, n_eq, rows)
            solver = slot.qp
            scale = slot.load_rows(qp, unit, idx)
            z = slot.z
            if lam is not None:
                np.divide(lam.take(idx), scale, out=z[:k])
            else:
                z[:k] = 0.0
            H = None
            if slot.seq is not seq:
                H = seq.H
                slot.seq = seq
            # (positional: H, g, A, b, C, l, u, update_preconditioner, rho, mu_eq, mu_in)
            solver.update(H, qp.g, None, b, slot.C, None, slot.u, False, st.warm_rho,
                          st.warm_mu_eq, st.warm_mu_in)
            for redo in (False, True):
                if redo:  # proxsuite's proximal parameters, as the whole QP's redo
                    solver.update(rho=st.redo_rho, mu_eq=st.redo_mu_eq, mu_in=st.redo_mu_in)
                solver.solve(U, None, z)
                info = slot.res_info
                iterations += info.iter
                zk = slot.res_z[:k]
                if _accepted(info.status, zk, st.dual_tol):
                    break
            else:
                return None, iterations  # rejected twice
            U = slot.res_x.copy()  # (a view of the object's buffer)
            lam = np.zeros(m)
            lam.put(idx, zk * scale)
            # the rows left out were at least margin from their bound at U0: none is broken
            # when no row moved that far (the first round: _Rows.max_norm_sq); else they are
            # checked one by one
            held = False
            if round_ == 'first round':
                d = U - U0
                held = unit.max_norm_sq * (d @ d) <= margin * margin
            if not held:
                values = qp.constraint_values(U)
                np.putmask(values, keep, 0.0)  # only the rows left out can be broken
                held = _MIN(values, initial=0.0) >= -st.eps_abs
            if held:
                self.screen_outcomes[round_] += 1
                return QPSolution(
                    U=U, multipliers=lam, active=(lam > st.active_tol).nonzero()[0],
                    status=SolverStatus.OPTIMAL, iterations=iterations, solve_time=0.0,
                    solver=self.name,
                    eq_multipliers=-slot.res_y if n_eq else _NO_PINS), iterations
            keep |= values < -st.eps_abs
        return None, iterations

    def _solve_warm(self, solver, U: np.ndarray, z: np.ndarray, max_iter: int,
                    mu_min_in: float) -> bool:
        """A warm solve from (U, z); whether it is accepted: SOLVED within ``max_iter``
        (inner) iterations with no multiplier below -dual_tol."""
        ps = solver.settings
        ps.initial_guess = _WARM
        ps.max_iter = max_iter
        ps.max_iter_in = min(max_iter, _MAX_ITER_IN)
        ps.mu_min_in = mu_min_in
        solver.solve(U, None, z)
        res = solver.results
        return _accepted(res.info.status, res.z, self.settings.dual_tol)

    def _solve_cold(self, solver) -> None:
        ps = solver.settings
        ps.initial_guess = _COLD
        ps.max_iter = self.settings.max_iter
        ps.max_iter_in = _MAX_ITER_IN
        ps.mu_min_in = _MU_MIN_IN
        solver.solve()
