"""The paper's primal active-set solver with hot start (Sec. IV; Nocedal & Wright, Alg. 16.3).

Range-space method on the walking QP's structure. With H factorised once per sampling sequence
and G = Pu H^-1 Pu^T precomputed, the equality-constrained QP on a working set W

    min 1/2 U^T H U + g^T U   s.t.  a_w^T U + c_w = 0  (w in W)

is solved through its Schur complement S = A_W H^-1 A_W^T, whose entries are read off G
(S_rs = (n_r . n_s) G[k_r, k_s] for two ZMP rows with unit normals n at samples k) and off
H^-1 Pu^T for the pinned jerks (eq. 16c). The Cholesky factor of S is extended by one row per
added constraint (O(|W|^2)) and rebuilt only when a constraint is dropped: no factorisation of
H or of the full KKT system during a solve. Everything is tracked through the ZMP, as (N, 2)
arrays (columns x, y), so that one step evaluates all m rows with one gather.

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

from ..feasible import feasible_point, select_guess, shifted_feasible
from ..lip import Array
from ..qp import WindowQP
from .base import QPSolution, SolverOptions, SolverStatus, WarmStart


@dataclass(frozen=True)
class ActiveSetSettings:
    max_iter: int = 500  # iterations (each one a step, an addition or a removal)
    time_limit: float = float('inf')  # [s] per solve, read after each step (at least one)
    clock: Callable[[], float] = time.perf_counter  # [s] read against time_limit
    # start from the shifted previous plan (warm.U) when the hot start is not optimal at once
    anchored: bool = True
    primal_tol: float = 1e-10  # [m] a row is violated below -primal_tol
    dual_tol: float = 1e-9  # relative: lam >= -dual_tol * max(1, |lam|_inf) is optimal
    dependent_tol: float = 1e-12  # relative pivot below which an added row is dependent


class _WorkingSet:
    """W = the 2P pins (U^x_0..U^x_{P-1}, then U^y) and ZMP rows; S, its factor L and the
    right-hand side -(A_W U_unc + c_W) of the multipliers, in that order."""

    def __init__(self, qp: WindowQP, z_unc: Array, u_unc: Array) -> None:
        seq = qp.seq
        self.G, self.HinvPuT, self.Hinv = seq.G, seq.HinvPuT, seq.H_inv_axis
        rows = qp.rows
        self.k, self.n2, self.e = rows.sample, rows.normals, rows.e
        self.z_unc = z_unc
        self.P = P = qp.n_pins
        self.p = 2 * P
        self.members: list[int] = []
        self._set_rows(self.k[:0], self.n2[:0])
        if P:
            self.S, self.L = seq.pin_block(P)
            self.rhs = (u_unc[:P] - qp.pins).T.ravel()  # x pins, then y pins
        else:
            self.S = self.L = np.zeros((0, 0))
            self.rhs = np.zeros(0)

    @property
    def size(self) -> int:
        return self.p + len(self.members)

    def _refresh(self) -> None:
        r = np.array(self.members, dtype=np.intp)
        self._set_rows(self.k.take(r), self.n2.take(r, 0))

    def _set_rows(self, k: Array, n: Array) -> None:
        self.kR, self.nR = k, n
        self.GR = self.G.take(k, 1)  # (N, w): Pu H^-1 Pu^T at the members' samples
        self.HR = self.HinvPuT.take(k, 1)  # (N, w): H^-1 Pu^T there

    def _column(self, r: int) -> tuple[Array, float, float]:
        """a_r^T H^-1 a_w for the members w, a_r^T H^-1 a_r, and c_r at U_unc."""
        k, n = int(self.k[r]), self.n2[r]
        parts = []
        if self.P:
            h = self.HinvPuT[:self.P, k]
            parts += [n[0] * h, n[1] * h]
        if self.members:
            parts.append(np.dot(self.nR, n) * self.G[k].take(self.kR))
        s = np.concatenate(parts) if parts else np.zeros(0)
        c = float(n @ self.z_unc[k]) + float(self.e[r])
        return s, float(self.G[k, k]), c

    def start(self, members: list[int], tol: float) -> None:
        """Add ``members`` at once (one small factorisation); if one of them is dependent,
        add them one by one instead (the dependent ones are left out)."""
        if not members:
            return
        r = np.array(members, dtype=np.intp)
        k, n = self.k.take(r), self.n2.take(r, 0)
        rows = np.dot(n, n.T) * self.G.take(k, 0).take(k, 1)
        z = self.z_unc.take(k, 0)
        c = n[:, 0] * z[:, 0] + n[:, 1] * z[:, 1] + self.e.take(r)
        if self.p:
            p, w = self.p, self.p + len(members)
            h = self.HinvPuT[:self.P].take(k, 1)  # (P, |r|)
            S = np.empty((w, w))
            S[:p, :p] = self.S
            S[:self.P, p:] = h * n[:, 0]
            S[self.P:p, p:] = h * n[:, 1]
            S[p:, :p] = S[:p, p:].T
            S[p:, p:] = rows
        else:
            S = rows
        L, info = _lapack.dpotrf(S, lower=1, clean=1)
        if info != 0 or min(L.diagonal().tolist()) ** 2 <= tol * max(S.diagonal().tolist()):
            for m in members:
                self.add(m, tol)
            return
        self.S, self.L = S, L
        self.rhs = np.concatenate((self.rhs, c)) if self.p else c
        self.members = list(members)
        self._set_rows(k, n)

    def add(self, r: int, tol: float) -> bool:
        """Append ZMP row r (O(|W|^2)); False, and no change, if it is dependent on W."""
        s, d, c = self._column(r)
        w = self.size
        if w:
            l_row, _ = _lapack.dtrtrs(self.L, s, lower=1)
            pivot = d - float(l_row @ l_row)
        else:
            l_row, pivot = s, d
        if pivot <= tol * d:
            return False
        S = np.empty((w + 1, w + 1))
        S[:w, :w] = self.S
        S[w, :w] = S[:w, w] = s
        S[w, w] = d
        L = np.zeros((w + 1, w + 1))
        L[:w, :w] = self.L
        L[w, :w] = l_row
        L[w, w] = np.sqrt(pivot)
        self.S, self.L = S, L
        self.rhs = np.append(self.rhs, c)
        self.members.append(r)
        self._refresh()
        return True

    def remove(self, position: int) -> None:
        """Drop the ZMP row at ``position`` in ``members`` and refactorise S."""
        keep = np.delete(np.arange(self.size), self.p + position)
        self.S = self.S[np.ix_(keep, keep)]
        self.rhs = self.rhs[keep]
        self.L = np.linalg.cholesky(self.S) if len(keep) else np.zeros((0, 0))
        del self.members[position]
        self._refresh()

    def multipliers(self) -> Array:
        """lam of the minimiser on W: S lam = -(A_W U_unc + c_W)."""
        lam, _ = _lapack.dpotrs(self.L, self.rhs, lower=1)
        return -lam

    def effect(self, lam: Array) -> tuple[Array, Array]:
        """(N, 2) each: Pu_bar H^-1 A_W^T lam and H^-1 A_W^T lam, the changes of Z and U
        from the unconstrained minimiser."""
        P, p = self.P, self.p
        weighted = self.nR * lam[p:, None]  # (w, 2): n_r lam_r
        dZ = np.dot(self.GR, weighted)
        dU = np.dot(self.HR, weighted)
        if P:
            lam_p = lam[:p].reshape(2, P).T  # (P, 2): x pins, y pins
            dZ += self.HinvPuT[:P].T @ lam_p
            dU += self.Hinv[:, :P] @ lam_p
        return dZ, dU


class ActiveSetSolver:
    """Primal active-set QP solver, hot-started from a guessed working set (Sec. III-C, IV).

    ``solve(qp, warm)`` hot-starts from the rows of ``warm.active_keys`` (those that exist
    in ``qp``) or ``warm.active_rows``, and from ``warm.U`` (the shifted previous plan) when
    that guess is not optimal at once (see the module's docstring); with no warm start it
    starts from the polygons' centres with an empty working set ("cold"). ``settings.clock``
    is what ``time_limit`` is read against (injectable, for deterministic tests).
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
            if options.time_limit is not None:
                changes['time_limit'] = options.time_limit
            settings = replace(settings, **changes)
        self.settings = settings

    def solve(self, qp: WindowQP, warm: WarmStart | None = None) -> QPSolution:
        rows = qp.rows
        E, e = qp.E_interleaved, rows.e  # problem data, like E_bar for the dense backends
        cfg = self.settings
        clock = cfg.clock
        t_start = clock()
        guess: list[int] = []
        if warm is not None and warm.active_rows is not None:
            guess = warm.active_rows.tolist()  # a working set of this window: usable as it is
        elif warm is not None and warm.active_keys:
            index = rows.index
            found = [index.get(k) for k in warm.active_keys]
            guess = select_guess(qp, [r for r in found if r is not None])
        shifted = warm.U if warm is not None and cfg.anchored else None
        seq, p = qp.seq, qp.n_eq
        N = seq.N
        Pu = seq.prediction.Pu
        H, g2 = seq.H_axis, qp.g.reshape(2, N).T
        # the unconstrained minimiser and its ZMP, as (N, 2) arrays
        U_unc = -(seq.H_inv_axis @ g2)
        Z_unc = qp.Zs2 + Pu @ U_unc

        def values(Z: Array) -> Array:  # E Z + e (eq. 9), all rows at once
            return np.dot(E, Z.ravel()) + e

        def objective(U2: Array) -> float:  # eq. 12 on (N, 2) jerks
            return float(0.5 * np.vdot(U2, H @ U2) + np.vdot(g2, U2))

        anchor: _Anchor | None = None

        def anchored() -> _Anchor:
            nonlocal anchor
            if anchor is None:
                U0, tight = shifted_feasible(qp, shifted)
                U2 = U0.reshape(2, N).T
                anchor = _Anchor(U2, qp.Zs2 + Pu @ U2, objective(U2), tight)
            return anchor

        ws = _WorkingSet(qp, Z_unc, U_unc)
        ws.start(guess, cfg.dependent_tol)
        excluded = np.zeros(qp.m, dtype=bool)  # rows in W, or found dependent on W
        excluded.put(ws.members, True)

        def restart(a: _Anchor) -> tuple[_WorkingSet, Array]:
            """W := the rows tight at the anchored point (a valid primal start)."""
            w = _WorkingSet(qp, Z_unc, U_unc)
            w.start(a.tight.tolist(), cfg.dependent_tol)
            ex = np.zeros(qp.m, dtype=bool)
            ex.put(w.members, True)
            return w, ex

        tol = cfg.primal_tol
        U: Array | None = None
        Z = c = Z_unc
        changes = iterations = 0
        status = SolverStatus.MAX_ITER
        lam = np.zeros(0)
        while iterations < cfg.max_iter:
            # at least one step, whatever the time: else a budget below the cost of one
            # iteration would freeze the plan at the shifted previous one, tick after tick
            if iterations and clock() - t_start > cfg.time_limit:
                status = SolverStatus.TIME_LIMIT
                break
            iterations += 1
            if ws.size:  # the minimiser on W: U_W = U_unc + H^-1 A_W^T lam
                lam = ws.multipliers()
                dZ, dU = ws.effect(lam)
                Z_w = Z_unc + dZ
            else:
                lam = np.zeros(0)
                Z_w, dU = Z_unc, None
            c_w = values(Z_w)
            r, alpha = -1, 1.0
            # rows in W sit at zero, so one minimum tells whether the step is blocked
            violated = None if c_w.min() >= -tol else (c_w < -tol) & ~excluded
            blocked = violated is not None and bool(violated.any())
            start = U is None  # the first step, from the hot start
            U_from = U
            if blocked:  # the step towards U_W is blocked
                if U_from is None:  # U_0 of eq. 14 with the guess active
                    U0, _ = feasible_point(qp, ws.members)
                    U_from = U0.reshape(2, N).T
                    Z = qp.Zs2 + Pu @ U_from
                    c = values(Z)
                decrease = c - c_w
                idx = np.flatnonzero(violated & (decrease > 0.0))
                if len(idx):
                    ratios = c[idx] / decrease[idx]
                    j = int(ratios.argmin())
                    alpha = min(1.0, max(0.0, float(ratios[j])))
                    r = int(idx[j])
            U_w = U_unc if dU is None else U_unc + dU
            if alpha == 1.0:
                U_new, Z_new, c_new = U_w, Z_w, c_w
            elif alpha > 0.0:
                U_new = U_from + alpha * (U_w - U_from)
                Z_new, c_new = Z + alpha * (Z_w - Z), c + alpha * (c_w - c)
            else:
                U_new, Z_new, c_new = U_from, Z, c
            if start and shifted is not None and (blocked or not self._optimal(lam, p)):
                # Anytime safety: the hot start did not end at the optimum. Iterate from
                # the better of its first step and the shifted previous plan made feasible,
                # with the rows tight there as W: every later step descends on its own W,
                # so an early stop never does worse than the previous plan (suboptimal
                # MPC's "feasibility + cost decrease", Scokaert, Mayne & Rawlings, IEEE TAC
                # 44(3), 1999). From a point off W's affine set the step towards U_W need
                # not descend, hence the restart with a new W rather than a step.
                a = anchored()
                if objective(U_new) > a.q:
                    ws, excluded = restart(a)
                    U, Z, c = a.U.copy(), a.Z, values(a.Z)
                    lam = np.zeros(0)
                    iterations -= 1  # the hot start made no step
                    continue
            U, Z, c = U_new, Z_new, c_new
            if r >= 0:  # a blocking row joins W (or is dependent on it and cannot block)
                changes += ws.add(r, cfg.dependent_tol)
                excluded[r] = True
                continue
            if self._optimal(lam, p):
                status = SolverStatus.OPTIMAL
                break
            lam_in = lam[p:].tolist()
            worst = lam_in.index(min(lam_in))
            excluded[ws.members[worst]] = False  # the most negative multiplier leaves W
            ws.remove(worst)
            changes += 1
        if U is None:  # stopped before the first step
            if shifted is not None:  # the shifted plan, made feasible, with its tight rows
                a = anchored()
                ws, _ = restart(a)
                U = a.U
            else:  # U_0 of eq. 14 with the guess active
                U0, _ = feasible_point(qp, ws.members)
                U = U0.reshape(2, N).T
            lam = np.zeros(0)
        multipliers = np.zeros(qp.m)
        eq = np.zeros(p)
        if len(lam) == ws.size:  # the multipliers of the last minimiser, for the final W
            multipliers.put(ws.members, lam[p:])
            eq = lam[:p]
        return QPSolution(U=U.T.ravel(), multipliers=multipliers,
                          active=np.array(sorted(ws.members), dtype=np.intp), status=status,
                          iterations=iterations, solve_time=clock() - t_start,
                          solver=self.name, active_set_changes=changes, eq_multipliers=eq)

    def _optimal(self, lam: Array, p: int) -> bool:
        """The minimiser on W is optimal: no multiplier of a ZMP row is negative."""
        lam_in = lam[p:]
        if not len(lam_in):
            return True
        low, high = float(lam_in.min()), float(lam_in.max())
        return low >= -self.settings.dual_tol * max(1.0, high, -low)


@dataclass(frozen=True, eq=False)
class _Anchor:
    """The shifted previous plan made feasible (``feasible.shifted_feasible``)."""

    U: Array  # (N, 2)
    Z: Array  # (N, 2) its ZMP
    q: float  # its objective (eq. 12)
    tight: Array  # rows tight at it
