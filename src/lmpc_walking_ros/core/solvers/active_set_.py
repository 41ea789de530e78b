"""The paper's primal active-set solver with hot start (Sec. IV; Nocedal & Wright, Alg. 16.3).

Range-space method on the walking QP's structure (``range_space.py``: the Schur complement
S = A_W H^-1 A_W^T of a working set W, its Cholesky factor extended by one row per added
constraint, the minimiser on W as one product with W's rows of a per-sequence matrix). The
fixed cost per solve is that of its few dozen numpy and LAPACK calls: the hot start's
S lam = -c is one ``dposv``, and nothing of the anytime-safety path below is computed when the
hot start is optimal.

The iterations (``ActiveSetSolver._iterate``, N&W Alg. 16.3) keep what they share in an
``_Iterations`` (the working set, the rows in it or found dependent, the anchored start made
on demand); one iteration is the minimiser on W, the ratio test of the step towards it
(``_ratio_test``, N&W eq. 16.41) and then a blocking row joining W, the optimum, or the most
negative multiplier leaving W.

Made ahead. The hot start depends on the state only through U_unc and Z_unc, which are affine
in it (g = Gs x_hat + state-free terms, eq. 12): ``hot_start`` does the range-space solve on
the guessed W for the state's six unit vectors and its state-free part at once (S factorised
there), off the tick (the controller's ``prepare_next``), and gives the multipliers, jerks and
row values of the minimiser as x.ravel() @ K + k0. A solve handed it (``WarmStart.hot``, for
this QP's very rows, pins and g's state-free terms) evaluates that product and the optimality
check; when the guess is not optimal at once it goes on from the same guess exactly as
without it.

Anytime safety. The first iteration is the hot start: the minimiser U_W on the guessed W.
When it is feasible with no negative multiplier it is the optimum (a right guess). Otherwise
the iterates start from the better, in objective, of the hot start's first step (to U_W if
it is feasible, else from U_0 of eq. 14 with the guess active towards it) and the shifted
previous plan made feasible for this window (``feasible.shifted_feasible``, from ``warm.U``),
the latter with the rows tight at it as W. Every later step descends on its own W, so a
solve stopped at an iteration or time cap returns a feasible U, its working set (rows tight
at U), and an objective no worse than the shifted previous plan's. A time cap is read after
each step, and at least one is made. Without ``warm.U`` (a cold solve) there is no shifted
plan: the hot start's path is taken.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, replace

import numpy as np
from scipy.linalg import lapack as _lapack

from ..constraints import WindowConstraints
from ..feasible import feasible_point, select_rows, shifted_feasible
from ..lip import Array
from ..qp import SequenceQP, WindowQP
from .base import QPSolution, SolverOptions, SolverStatus, WarmStart
from .range_space import EMPTY, EMPTY2, Basis, WorkingSet, row_values


@dataclass(frozen=True)
class ActiveSetSettings:
    max_iter: int = 500  # iterations (each one a step, an addition or a removal)
    time_budget: float = float('inf')  # [s] per solve, read after each step (at least one)
    clock: Callable[[], float] = time.perf_counter  # [s] read against time_budget
    # start from the shifted previous plan (warm.U) when the hot start is not optimal at once
    anchored: bool = True
    primal_tol: float = 1e-10  # [m] a row is violated below -primal_tol
    dual_tol: float = 1e-9  # relative: lam >= -dual_tol * max(1, |lam|_inf) is optimal
    dependent_tol: float = 1e-12  # relative pivot below which an added row is dependent


_minimum = np.minimum.reduce  # (x.min() goes through numpy's Python layer first)
_potrf = _lapack.dpotrf
_potrs = _lapack.dpotrs
_MAX_BASES = 256  # sequences whose Basis a solver keeps (40 in the shipped scheme)


class ActiveSetSolver:
    """Primal active-set QP solver, hot-started from a guessed working set (Sec. III-C, IV).

    ``solve(qp, warm)`` hot-starts from the rows of ``warm.active_keys`` (those that exist
    in ``qp``) or ``warm.active_rows``, and from ``warm.U`` (the shifted previous plan) when
    that guess is not optimal at once (see the module's docstring); with no warm start it
    starts from the polygons' centres with an empty working set ("cold"). ``settings.clock``
    is what ``time_budget`` is read against (injectable, for deterministic tests).
    """

    name = 'active-set'

    def __init__(self, settings: ActiveSetSettings | None = None,
                 options: SolverOptions | None = None) -> None:
        settings = settings or ActiveSetSettings()
        if options is not None:
            changes = {}
            if options.tolerance is not None:
                changes.update(primal_tol=options.tolerance, dual_tol=options.tolerance)
            if options.max_iterations is not None:
                changes['max_iter'] = options.max_iterations
            if options.time_budget is not None:
                changes['time_budget'] = options.time_budget
            settings = replace(settings, **changes)
        self.settings = settings
        # per sampling sequence (a plain dict, read every solve; emptied when a rebuild's new
        # sequences have pushed it past _MAX_BASES, so that old ones are not kept)
        self._bases: dict[SequenceQP, Basis] = {}
        # (g's state-free terms, basis, their U_unc and Z_unc in v) of the last hot start
        self._unc: tuple | None = None

    def prepare(self, scheme) -> None:
        """Make what a solve reads of each sequence of ``scheme`` ahead of the first tick."""
        for seq in scheme.sequences:
            self._basis(seq)

    def _basis(self, seq: SequenceQP) -> Basis:
        basis = self._bases.get(seq)
        if basis is None:
            if len(self._bases) >= _MAX_BASES:
                self._bases.clear()
            basis = self._bases[seq] = Basis(seq)
        return basis

    def solve(self, qp: WindowQP, warm: WarmStart | None = None) -> QPSolution:
        cfg = self.settings
        t_start = cfg.clock()
        rows = qp.rows
        guess: list[int] = []
        shifted = None
        if warm is not None:
            hot = warm.hot
            if type(hot) is _HotStart and hot.fits(qp):
                # the hot start made ahead (``hot_start``): optimal at once, or the same
                # solve as without it from the same guess
                sol = self._hot(qp, hot, t_start)
                if sol is not None:
                    return sol
                guess = hot.active.tolist()
            else:
                guess = _guess_rows(rows, warm)
            if cfg.anchored:
                shifted = warm.U
        seq = qp.seq
        basis = self._bases.get(seq) or self._basis(seq)
        N = basis.N
        # the unconstrained minimiser and its ZMP: U_unc = -H^-1 g, Z_unc = Zs + Pu U_unc
        UZ_unc = np.dot(qp.g.reshape(2, N), basis.A_neg)
        UZ_unc[:, N:] += qp.Zs2.T
        ws = WorkingSet(qp, basis, UZ_unc)
        lam = ws.start(guess, cfg.dependent_tol) if guess else None
        # the hot start: the minimiser on the guessed W, U_W = U_unc + H^-1 A_W^T lam
        lam, UZ_w = ws.minimum(lam)
        c_w = row_values(UZ_w, N, rows)
        if (cfg.max_iter > 0 and float(_minimum(c_w)) >= -cfg.primal_tol
                and self._optimal(lam, ws.p)):
            # feasible with no negative multiplier: the optimum at once (a right guess);
            # the iterations below would stop there, with nothing of the anytime path made
            return self._solution(qp, ws, UZ_w, lam, SolverStatus.OPTIMAL, 1, 0, t_start)
        return self._iterate(qp, ws, shifted, (lam, UZ_w, c_w), t_start)

    def hot_start(self, seq: SequenceQP, rows: WindowConstraints, pins: Array,
                  parts: tuple[Array, Array | None], warm: WarmStart) -> _HotStart | None:
        """The hot start of a solve of the window (seq, rows, pins; g's state-free terms
        ``parts``, ``WindowQP.g_parts``) from ``warm``, made ahead of it.

        On the guessed W, the multipliers of the minimiser, its jerks and every row's value
        at it are affine in the window's state (3, 2): the range-space solve of ``solve``
        (S lam = -(A_W U_unc + c_W), U_W = U_unc + H^-1 A_W^T lam, eq. 9) done here on the
        state's six unit vectors and on its state-free part, with S factorised here. The
        solve of a QP with these rows, pins and g_parts (whose g is ``seq.gradient`` of its
        state and those parts) then costs one small product; if the result is not optimal
        at once it goes on as without it. None when there is nothing to make ahead (no
        iterations, or a guessed row dependent on the others: ``solve`` then adds them one
        by one).
        """
        if self.settings.max_iter <= 0:
            return None
        r = np.array(_guess_rows(rows, warm), dtype=np.intp)
        basis = self._bases.get(seq) or self._basis(seq)
        N, P = basis.N, len(pins)
        p, m, n_w = 2 * P, rows.m, len(r)
        w = p + n_w
        # XM, rows in the layout v of Basis: U_unc and Z_unc per unit of each state entry,
        # then of g's state-free terms (7 rows); then the change of U and Z per unit
        # multiplier of each member of W (pins, then ZMP rows: the rows of A_W H^-1 ...)
        XM = np.zeros((7 + w, 4 * N))
        XM[:6] = basis.X_state
        made = self._unc
        if made is not None and made[0] is parts and made[1] is basis:
            XM[6] = made[2]  # the window's ticks share g's state-free terms
        else:
            g0 = parts[0] if parts[1] is None else parts[0] + parts[1]  # (N, 2)
            XM[6].reshape(2, 2, N)[...] = np.dot(g0.T, basis.A_neg).reshape(
                2, 2, N).transpose(1, 0, 2)
            self._unc = (parts, basis, XM[6].copy())
        if w:
            pin_rows = seq.pinned_index(P)  # U^x_0.., U^y_0..: the same indices in v
            Gt = np.empty((7 + w, w))  # (E_W XM^T)^T: W's rows at each row of XM
            if P:  # a pin's multiplier moves U and Z of its axis by its row of A
                pin = XM[7:7 + p].reshape(2, P, 2, 2, N)  # [axis, pin, U/Z, axis, sample]
                A_P = basis.A[:P].reshape(P, 2, N)
                pin[0, :, :, 0] = A_P
                pin[1, :, :, 1] = A_P
            if n_w:
                k, n = rows.sample.take(r), rows.normals.take(r, 0)
                # a ZMP row's multiplier moves U and Z by n_a B[k] on axis a
                np.multiply(basis.B.take(k, 0).reshape(n_w, 2, 1, N),
                            n.reshape(n_w, 1, 2, 1), out=XM[7 + p:].reshape(n_w, 2, 2, N))
                z = XM.reshape(7 + w, 2, 2, N)[:, 1].take(k, 2)  # (7 + w, 2, |r|): Z at k
                np.multiply(z[:, 0], n[:, 0], out=Gt[:, p:])
                z[:, 1] *= n[:, 1]
                Gt[:, p:] += z[:, 1]
            if P:
                np.take(XM, pin_rows, 1, out=Gt[:, :p])
            S = Gt[7:]  # A_W H^-1 A_W^T
            L, info = _potrf(S, lower=1, clean=1)
            tol = self.settings.dependent_tol
            if info != 0 or (n_w and min(L.diagonal().tolist()) ** 2
                             <= tol * max(S.diagonal().tolist())):
                return None
            rhs = Gt[:7]  # (A_W U_unc + c_W)^T per input: S lam = -rhs
            if P:
                rhs[6, :p] -= pins.T.ravel()
            if n_w:
                rhs[6, p:] += rows.e.take(r)
            Y, info = _potrs(L, rhs.T, lower=1)  # -lam (w, 7)
            if info != 0:
                return None
            lam = np.negative(Y.T)  # (7, w)
            VT = np.dot(lam, XM[7:])  # U_W, Z_W = U_unc, Z_unc + H^-1 A_W^T lam
            VT += XM[:7]
        else:
            lam, VT = EMPTY2, XM[:7]
        a = p + m
        outT = np.zeros((7, a + m + 2 * N))  # [eq. multipliers, lam, U, E Z + e] per input
        if w:
            outT[:, :p] = lam[:, :p]
            outT[:, p + r] = lam[:, p:]
        outT[:, a:a + 2 * N] = VT[:, :2 * N]
        z = VT.reshape(7, 2, 2, N)[:, 1].take(rows.sample, 2)  # (7, 2, m): Z at the rows
        c = outT[:, a + 2 * N:]
        np.multiply(z[:, 0], rows.normals[:, 0], out=c)
        z[:, 1] *= rows.normals[:, 1]
        c += z[:, 1]
        c[6] += rows.e
        K, k0 = outT[:6], outT[6]
        for arr in (r, K, k0):
            arr.setflags(write=False)
        return _HotStart(seq, rows, pins, parts, r, K, k0, p, m, N)

    def _hot(self, qp: WindowQP, hot: _HotStart, t_start: float) -> QPSolution | None:
        """The solution from the hot start made ahead, if it is optimal at once."""
        res = np.dot(qp.state.reshape(6), hot.K)
        res += hot.k0
        p, m, cfg = hot.p, hot.m, self.settings
        a = p + m
        b = a + 2 * hot.N
        if float(res[b:].min()) < -cfg.primal_tol:
            return None
        lam = res[p:a]  # zero outside W: its extremes are W's or zero (see _optimal)
        low = float(lam.min())
        if low < 0.0 and low < -cfg.dual_tol * max(1.0, float(lam.max()), -low):
            return None
        return QPSolution(U=res[a:b], multipliers=lam, active=hot.active,
                          status=SolverStatus.OPTIMAL, iterations=1,
                          solve_time=cfg.clock() - t_start, solver=self.name,
                          active_set_changes=0, eq_multipliers=res[:p])

    def _iterate(self, qp: WindowQP, ws: WorkingSet, shifted: Array | None,
                 first: tuple[Array, Array, Array] | None, t_start: float) -> QPSolution:
        """The primal active-set iterations (Sec. IV; N&W Alg. 16.3) from the hot start,
        whose multipliers, minimiser and row values on the guessed W are ``first``.

        Each iteration takes the minimiser U_W on W and steps towards it from the iterate,
        as far as the first row it would violate (the ratio test): that row joins W. At U_W
        (no row blocks), W's most negative multiplier leaves W, or there is none and U_W is
        the optimum. The first step, from the hot start, may instead restart from the
        anchored point (the shifted previous plan made feasible) when that is better.
        """
        cfg = self.settings
        clock, budget, tol = cfg.clock, cfg.time_budget, cfg.primal_tol
        it = _Iterations(qp, ws, shifted, cfg.dependent_tol)
        p = ws.p
        UZ: Array | None = None  # the iterate
        c = EMPTY  # its row values
        changes = iterations = 0
        status = SolverStatus.MAX_ITER
        lam = EMPTY
        while iterations < cfg.max_iter:
            # at least one step, whatever the time: else a budget below the cost of one
            # iteration would freeze the plan at the shifted previous one, tick after tick
            if iterations and clock() - t_start > budget:
                status = SolverStatus.TIME_LIMIT
                break
            iterations += 1
            if first is not None:  # the hot start, made by solve
                (lam, UZ_w, c_w), first = first, None
            else:  # the minimiser on W: U_W = U_unc + H^-1 A_W^T lam, and E Z_W + e
                lam, UZ_w = it.ws.minimum()
                c_w = it.values(UZ_w)
            violated = it.violated(c_w, tol)  # None: the step towards U_W is not blocked
            start = UZ is None  # the first step, from the hot start
            UZ_from, r, alpha = UZ, -1, 1.0
            if violated is not None:
                if UZ_from is None:  # U_0 of eq. 14 with the guess active
                    UZ_from = it.feasible_point()
                    c = it.values(UZ_from)
                r, alpha = _ratio_test(c, c_w, violated)
            UZ_new, c_new = _step(UZ_from, c, UZ_w, c_w, alpha)
            optimal = self._optimal(lam, p)
            if start and shifted is not None and (violated is not None or not optimal):
                # Anytime safety: the hot start did not end at the optimum. Iterate from
                # the better of its first step and the shifted previous plan made feasible,
                # with the rows tight there as W: every later step descends on its own W,
                # so an early stop never does worse than the previous plan (suboptimal
                # MPC's "feasibility + cost decrease", Scokaert, Mayne & Rawlings, IEEE TAC
                # 44(3), 1999). From a point off W's affine set the step towards U_W need
                # not descend, hence the restart with a new W rather than a step.
                a = it.anchored()
                if it.objective(UZ_new) > a.q:
                    it.restart(a)
                    UZ, c = a.UZ.copy(), it.values(a.UZ)
                    lam = EMPTY
                    iterations -= 1  # the hot start made no step
                    continue
            UZ, c = UZ_new, c_new
            if r >= 0:  # a blocking row joins W (or is dependent on it and cannot block)
                changes += it.add(r)
                continue
            if optimal:
                status = SolverStatus.OPTIMAL
                break
            it.drop_most_negative(lam)
            changes += 1
        if UZ is None:  # stopped before the first step
            if shifted is not None:  # the shifted plan, made feasible, with its tight rows
                a = it.anchored()
                it.restart(a)
                UZ = a.UZ
            else:  # U_0 of eq. 14 with the guess active
                UZ = it.feasible_point()
            lam = EMPTY
        return self._solution(qp, it.ws, UZ, lam, status, iterations, changes, t_start)

    def _solution(self, qp: WindowQP, ws: WorkingSet, UZ: Array, lam: Array,
                  status: SolverStatus, iterations: int, changes: int,
                  t_start: float) -> QPSolution:
        """The result at the iterate UZ on W, with the multipliers ``lam`` of the last
        minimiser if they are W's."""
        multipliers = np.zeros(len(qp.rows.e))
        eq = EMPTY
        members, p = ws.members, ws.p
        if len(lam) == p + len(members):  # the last minimiser's multipliers, for the final W
            if members:
                multipliers.put(ws.r, lam[p:] if p else lam)
            eq = lam[:p]
        return QPSolution(U=UZ[:, :ws.basis.N].ravel(), multipliers=multipliers,
                          active=np.array(sorted(members), dtype=np.intp), status=status,
                          iterations=iterations, solve_time=self.settings.clock() - t_start,
                          solver=self.name, active_set_changes=changes, eq_multipliers=eq)

    def _optimal(self, lam: Array, p: int) -> bool:
        """The minimiser on W is optimal: no multiplier of a ZMP row is negative."""
        if len(lam) <= p:
            return True
        lam_in = lam[p:].tolist()
        low, high = min(lam_in), max(lam_in)
        return low >= -self.settings.dual_tol * max(1.0, high, -low)


class _Iterations:
    """What the iterations of one solve share: the window's rows and objective, the working
    set W (``ws``, replaced by a restart), the rows in W or found dependent on it
    (``excluded``, made when first needed), and the anchored point (``anchored``, made once,
    on demand)."""

    __slots__ = ('H', 'N', 'Pu', 'UZ_unc', 'Zs2', 'anchor', 'excluded', 'g2', 'qp', 'rows',
                 'shifted', 'tol', 'ws')

    def __init__(self, qp: WindowQP, ws: WorkingSet, shifted: Array | None,
                 tol: float) -> None:
        self.qp, self.rows, self.ws, self.shifted = qp, qp.rows, ws, shifted
        self.tol = tol  # dependent_tol
        self.N = N = ws.basis.N
        self.UZ_unc = ws.UZ_unc
        self.H, self.Pu = qp.seq.H_axis, qp.seq.prediction.Pu
        self.g2, self.Zs2 = qp.g.reshape(2, N), qp.Zs2
        self.anchor: _Anchor | None = None
        self.excluded: Array | None = None

    def values(self, UZ: Array) -> Array:
        """E Z + e (eq. 9) of every row at the ZMP of UZ."""
        return row_values(UZ, self.N, self.rows)

    def objective(self, UZ: Array) -> float:
        """1/2 U^T H U + g^T U (eq. 12) of the jerks of UZ."""
        U2 = UZ[:, :self.N].T
        return float(0.5 * np.vdot(U2, self.H @ U2) + np.vdot(self.g2.T, U2))

    def at(self, U: Array) -> Array:
        """(2, 2N): jerks U (2N,) and their ZMP Z = Zs + Pu U (eq. 7)."""
        N = self.N
        U2 = U.reshape(2, N).T
        UZ = np.empty((2, 2 * N))
        UZ[:, :N] = U2.T
        UZ[:, N:] = (self.Zs2 + self.Pu @ U2).T
        return UZ

    def feasible_point(self) -> Array:
        """U_0 of eq. 14 with W's rows active, as an iterate."""
        return self.at(feasible_point(self.qp, self.ws.members)[0])

    def anchored(self) -> _Anchor:
        """The shifted previous plan made feasible (made once)."""
        if self.anchor is None:
            U0, tight = shifted_feasible(self.qp, self.shifted)
            UZ = self.at(U0)
            self.anchor = _Anchor(UZ, self.objective(UZ), tight)
        return self.anchor

    def _exclude(self) -> Array:
        excluded = self.excluded = np.zeros(self.qp.m, dtype=bool)
        excluded.put(self.ws.members, True)
        return excluded

    def restart(self, a: _Anchor) -> None:
        """W := the rows tight at the anchored point (a valid primal start)."""
        self.ws = WorkingSet(self.qp, self.ws.basis, self.UZ_unc)
        self.ws.start(a.tight.tolist(), self.tol)
        self._exclude()

    def violated(self, c_w: Array, tol: float) -> Array | None:
        """The rows outside W that U_W violates (c_w: its row values), or None when there
        are none: rows in W sit at zero, so one minimum tells whether the step is blocked."""
        if float(c_w.min()) < -tol:
            excluded = self._exclude() if self.excluded is None else self.excluded
            violated = (c_w < -tol) & ~excluded
            if violated.any():
                return violated
        return None

    def add(self, r: int) -> bool:
        """Row r joins W; False if it is dependent on W (and then cannot block)."""
        added = self.ws.add(r, self.tol)
        self.excluded[r] = True  # type: ignore[index]  (made when a row was violated)
        return added

    def drop_most_negative(self, lam: Array) -> None:
        """The ZMP row of W with the most negative multiplier leaves W."""
        ws = self.ws
        lam_in = lam[ws.p:].tolist()
        worst = lam_in.index(min(lam_in))
        excluded = self._exclude() if self.excluded is None else self.excluded
        excluded[ws.members[worst]] = False
        ws.remove(worst)


def _ratio_test(c: Array, c_w: Array, violated: Array) -> tuple[int, float]:
    """(r, alpha): the first row r that the step from the iterate (row values c) towards
    U_W (c_w) violates and the step length alpha in [0, 1] to it (N&W eq. 16.41); (-1, 1)
    when no violated row decreases along the step."""
    decrease = c - c_w
    idx = np.flatnonzero(violated & (decrease > 0.0))
    if not len(idx):
        return -1, 1.0
    ratios = c[idx] / decrease[idx]
    j = int(ratios.argmin())
    return int(idx[j]), min(1.0, max(0.0, float(ratios[j])))


def _step(UZ: Array | None, c: Array, UZ_w: Array, c_w: Array,
          alpha: float) -> tuple[Array, Array]:
    """The iterate alpha of the way from UZ (row values c) to U_W (c_w), and its values."""
    if alpha == 1.0:
        return UZ_w, c_w
    if alpha > 0.0:
        return UZ + alpha * (UZ_w - UZ), c + alpha * (c_w - c)  # type: ignore[operator]
    return UZ, c  # type: ignore[return-value]


def _guess_rows(rows: WindowConstraints, warm: WarmStart) -> list[int]:
    """The guessed W of ``warm`` in these rows: its rows as they are, or its keys found in
    them (``select_rows``)."""
    if warm.active_rows is not None:
        return warm.active_rows.tolist()  # a working set of this window, as it is
    if warm.active_keys:
        get = rows.index.get
        return select_rows(rows, [r for r in map(get, warm.active_keys) if r is not None])
    return []


class _HotStart:
    """A hot start made ahead (``ActiveSetSolver.hot_start``): for the window's state x
    (3, 2), x.ravel() @ K + k0 is [eq. multipliers (p), lam (m, zero outside W), U (2N),
    E Z + e (m)] of the minimiser on W = the pins and the rows ``active``."""

    __slots__ = ('K', 'N', 'P', 'active', 'k0', 'm', 'p', 'parts', 'pins', 'rows', 'seq')

    def __init__(self, seq: SequenceQP, rows: WindowConstraints, pins: Array,
                 parts: tuple, active: Array, K: Array, k0: Array, p: int, m: int,
                 N: int) -> None:
        self.seq, self.rows, self.pins, self.parts = seq, rows, pins, parts
        self.active, self.K, self.k0 = active, K, k0  # active: the members of W, sorted
        self.p, self.P, self.m, self.N = p, p // 2, m, N

    def fits(self, qp: WindowQP) -> bool:
        """Made for this QP's rows, pins, g's state-free terms and sequence (by identity)."""
        return (qp.rows is self.rows and qp.g_parts is self.parts and qp.seq is self.seq
                and (qp.pins is self.pins or not (self.P or len(qp.pins))))


@dataclass(frozen=True, eq=False)
class _Anchor:
    """The shifted previous plan made feasible (``feasible.shifted_feasible``)."""

    UZ: Array  # (2, 2N): its jerks and ZMP
    q: float  # its objective (eq. 12)
    tight: Array  # rows tight at it
