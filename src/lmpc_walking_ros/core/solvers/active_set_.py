"""The paper's primal active-set solver with hot start (Sec. IV; Nocedal & Wright, Alg. 16.3).

Range-space method on the walking QP's structure. With H factorised once per sampling sequence
and G = Pu H^-1 Pu^T precomputed, the equality-constrained QP on a working set W

    min 1/2 U^T H U + g^T U   s.t.  a_w^T U + c_w = 0  (w in W)

is solved through its Schur complement S = A_W H^-1 A_W^T, whose entries are read off G
(S_rs = (n_r . n_s) G[k_r, k_s] for two ZMP rows with unit normals n at samples k) and off
H^-1 Pu^T for the pinned jerks (eq. 16c). The Cholesky factor of S is extended by one row per
added constraint (O(|W|^2)) and rebuilt only when a constraint is dropped: no factorisation of
H or of the full KKT system during a solve. Everything is tracked through the ZMP, as (N, 2)
arrays (columns x, y), so that one step evaluates all m rows with one gather. Iterates stay
feasible, so a solve stopped at an iteration or time cap returns a feasible U and its working
set. U_0 of eq. 14 is formed only if the first step is blocked: when the guess is right, the
step from any feasible U_0 ends at the minimiser on W.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, replace

import numpy as np
from scipy.linalg import lapack as _lapack

from ..feasible import feasible_point, select_guess
from ..lip import Array
from ..qp import WindowQP
from .base import QPSolution, SolverOptions, SolverStatus, WarmStart


@dataclass(frozen=True)
class ActiveSetSettings:
    max_iter: int = 500  # iterations (each one a step, an addition or a removal)
    time_limit: float = float('inf')  # [s] per solve; stop there with a feasible iterate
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

    ``solve(qp, warm)`` starts from the feasible point of eq. 14 with the rows of
    ``warm.active_keys`` (those that exist in ``qp``) active at it, or from the polygons'
    centres with an empty working set when there is no guess ("cold").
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
        t_start = time.perf_counter()
        cfg = self.settings
        guess: list[int] = []
        if warm is not None and warm.active_rows is not None:
            guess = warm.active_rows.tolist()  # a working set of this window: usable as it is
        elif warm is not None and warm.active_keys:
            index = rows.index
            found = [index.get(k) for k in warm.active_keys]
            guess = select_guess(qp, [r for r in found if r is not None])
        seq, p = qp.seq, qp.n_eq
        N = seq.N
        Pu = seq.prediction.Pu
        # the unconstrained minimiser and its ZMP, as (N, 2) arrays
        U_unc = -(seq.H_inv_axis @ qp.g.reshape(2, N).T)
        Z_unc = qp.Zs2 + Pu @ U_unc

        def values(Z: Array) -> Array:  # E Z + e (eq. 9), all rows at once
            return np.dot(E, Z.ravel()) + e

        ws = _WorkingSet(qp, Z_unc, U_unc)
        ws.start(guess, cfg.dependent_tol)
        excluded = np.zeros(qp.m, dtype=bool)  # rows in W, or found dependent on W
        excluded.put(ws.members, True)
        tol = cfg.primal_tol
        U: Array | None = None
        Z = c = Z_unc
        changes = iterations = 0
        status = SolverStatus.MAX_ITER
        lam = np.zeros(0)
        while iterations < cfg.max_iter:
            if time.perf_counter() - t_start > cfg.time_limit:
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
            if violated is not None and violated.any():  # the step towards U_W is blocked
                if U is None:
                    U0, _ = feasible_point(qp, ws.members)  # eq. 14
                    U = U0.reshape(2, N).T
                    Z = qp.Zs2 + Pu @ U
                    c = values(Z)
                decrease = c - c_w
                idx = np.flatnonzero(violated & (decrease > 0.0))
                if len(idx):
                    ratios = c[idx] / decrease[idx]
                    j = int(ratios.argmin())
                    alpha = min(1.0, max(0.0, float(ratios[j])))
                    r = int(idx[j])
            if alpha > 0.0:
                U_w = U_unc if dU is None else U_unc + dU
                if alpha == 1.0:
                    U, Z, c = U_w, Z_w, c_w
                else:
                    U = U + alpha * (U_w - U)
                    Z = Z + alpha * (Z_w - Z)
                    c = c + alpha * (c_w - c)
            if r >= 0:  # a blocking row joins W (or is dependent on it and cannot block)
                changes += ws.add(r, cfg.dependent_tol)
                excluded[r] = True
                continue
            lam_in = lam[p:].tolist()
            if not lam_in:
                status = SolverStatus.OPTIMAL
                break
            low, high = min(lam_in), max(lam_in)
            worst = lam_in.index(low)
            if low >= -cfg.dual_tol * max(1.0, high, -low):
                status = SolverStatus.OPTIMAL
                break
            excluded[ws.members[worst]] = False  # the most negative multiplier leaves W
            ws.remove(worst)
            changes += 1
        if U is None:  # stopped before the first step: U_0 is the feasible iterate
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
                          iterations=iterations, solve_time=time.perf_counter() - t_start,
                          solver=self.name, active_set_changes=changes, eq_multipliers=eq)
