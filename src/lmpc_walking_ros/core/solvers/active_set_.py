"""The paper's primal active-set solver with hot start (Sec. IV; Nocedal & Wright, Alg. 16.3).

Range-space method on the walking QP's structure. With L L^T = H factorised once per sampling
sequence and G = Pu H^-1 Pu^T precomputed, the equality-constrained QP on a working set W

    min 1/2 U^T H U + g^T U   s.t.  a_w^T U + c_w = 0  (w in W)

is solved through its Schur complement S = A_W H^-1 A_W^T, whose entries come from G
(S_rs = (n_r . n_s) G[k_r, k_s] for two ZMP rows), and whose Cholesky factor is extended by
one row per added constraint (O(|W|^2)) and refactorised only when a constraint is dropped.
Every quantity is tracked through the ZMP Z (2N), so a step evaluates all m rows with one
gather. Iterates stay feasible, so a solve stopped at an iteration or time cap returns a
feasible U and its working set.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
from scipy.linalg import lapack as _lapack

from ..feasible import feasible_point, select_guess
from ..lip import Array
from ..qp import WindowQP
from .base import QPSolution, SolverStatus, WarmStart


@dataclass(frozen=True)
class ActiveSetSettings:
    max_iter: int = 500  # iterations (each one a step, an addition or a removal)
    time_limit: float = float('inf')  # [s] per solve; stop there with a feasible iterate
    primal_tol: float = 1e-10  # [m] a row is violated below -primal_tol
    dual_tol: float = 1e-9  # relative: lam >= -dual_tol * max(1, |lam|_inf) is optimal
    dependent_tol: float = 1e-12  # relative pivot below which an added row is dependent


class _WorkingSet:
    """Working set W (the 2p pins first, then ZMP rows) with S = A_W H^-1 A_W^T, its
    Cholesky factor, and the columns H^-1 a_w and Pu_bar H^-1 a_w (their effect on Z)."""

    def __init__(self, qp: WindowQP, capacity: int) -> None:
        seq = qp.seq
        self.N = N = seq.N
        self.G = seq.G
        self.HinvPuT = seq.HinvPuT
        rows = qp.rows
        self.k, self.nx, self.ny = rows.sample, rows.nx, rows.ny
        self.n_pins = qp.n_eq
        cap = capacity + qp.n_eq
        self.members: list[int] = []  # row indices; the pins are not listed
        self.S = np.zeros((cap, cap))
        self.L = np.zeros((cap, cap))
        self.HA = np.zeros((2 * N, cap))
        self.ZA = np.zeros((2 * N, cap))
        P = qp.n_pins
        if P:  # pins of U^x_0..U^x_{P-1}, then of U^y (eq. 16c): a = e_v
            Hinv = seq.H_inv_axis
            self.S[:P, :P] = Hinv[:P, :P]
            self.S[P:2 * P, P:2 * P] = Hinv[:P, :P]
            self.HA[:N, :P] = Hinv[:, :P]
            self.HA[N:, P:2 * P] = Hinv[:, :P]
            self.ZA[:N, :P] = self.HinvPuT[:P, :].T
            self.ZA[N:, P:2 * P] = self.HinvPuT[:P, :].T
            self.L[:2 * P, :2 * P] = np.linalg.cholesky(self.S[:2 * P, :2 * P])

    def __len__(self) -> int:
        return self.n_pins + len(self.members)

    @property
    def capacity(self) -> int:
        return self.S.shape[0]

    def start(self, members: list[int], tol: float) -> list[int]:
        """Add ``members`` at once (one small Cholesky); if one of them is dependent, add
        them one by one instead. Returns the members kept."""
        if not members:
            return []
        p, N = self.n_pins, self.N
        r = np.asarray(members)
        k, nx, ny = self.k[r], self.nx[r], self.ny[r]
        w = p + len(r)
        S = self.S[:w, :w].copy()
        S[p:, p:] = (nx[:, None] * nx + ny[:, None] * ny) * self.G[k][:, k]
        if p:
            cross = nx * self.ZA[k, :p].T + ny * self.ZA[N + k, :p].T  # (p, |r|)
            S[:p, p:] = cross
            S[p:, :p] = cross.T
        L, info = _lapack.dpotrf(S, lower=1, clean=1)
        pivots = L.diagonal()
        if info != 0 or (pivots * pivots <= tol * S.diagonal()).any():
            return [m for m in members if self.add(m, tol)]
        cols = self.HinvPuT[:, k]
        gcols = self.G[:, k]
        self.S[:w, :w] = S
        self.L[:w, :w] = L
        self.HA[:N, p:w] = cols * nx
        self.HA[N:, p:w] = cols * ny
        self.ZA[:N, p:w] = gcols * nx
        self.ZA[N:, p:w] = gcols * ny
        self.members = list(members)
        return list(members)

    def add(self, r: int, tol: float) -> bool:
        """Append ZMP row r (O(|W|^2)); False, and no change, if it is dependent on W."""
        w, N = len(self), self.N
        k, nx, ny = self.k[r], self.nx[r], self.ny[r]
        s = nx * self.ZA[k, :w] + ny * self.ZA[N + k, :w]  # a_r^T H^-1 a_w
        d = float(self.G[k, k])  # unit normal: a_r^T H^-1 a_r = G[k, k]
        if w:
            l_row, _ = _lapack.dtrtrs(self.L[:w, :w], s, lower=1)
            pivot = d - l_row @ l_row
        else:
            l_row, pivot = s, d
        if pivot <= tol * d:
            return False
        self.S[w, :w] = s
        self.S[:w, w] = s
        self.S[w, w] = d
        self.L[w, :w] = l_row
        self.L[w, w] = np.sqrt(pivot)
        col, gcol = self.HinvPuT[:, k], self.G[:, k]
        self.HA[:N, w] = nx * col
        self.HA[N:, w] = ny * col
        self.ZA[:N, w] = nx * gcol
        self.ZA[N:, w] = ny * gcol
        self.members.append(r)
        return True

    def remove(self, position: int) -> None:
        """Drop the ZMP row at ``position`` in ``members`` and refactorise S."""
        w = len(self)
        drop = self.n_pins + position
        keep = np.array([i for i in range(w) if i != drop], dtype=np.intp)
        S = self.S[np.ix_(keep, keep)]
        self.S[:w - 1, :w - 1] = S
        self.HA[:, :w - 1] = self.HA[:, keep]
        self.ZA[:, :w - 1] = self.ZA[:, keep]
        del self.members[position]
        if w - 1:
            self.L[:w - 1, :w - 1] = np.linalg.cholesky(S)

    def solve(self, rhs: Array) -> Array:
        """lam with S lam = rhs, from the factor."""
        w = len(self)
        lam, _ = _lapack.dpotrs(self.L[:w, :w], rhs, lower=1)
        return lam

    def grown(self, qp: WindowQP) -> _WorkingSet:
        """A copy with twice the capacity."""
        w = len(self)
        bigger = _WorkingSet(qp, capacity=2 * self.capacity)
        bigger.members = list(self.members)
        for name in ('S', 'L'):
            getattr(bigger, name)[:w, :w] = getattr(self, name)[:w, :w]
        bigger.HA[:, :w] = self.HA[:, :w]
        bigger.ZA[:, :w] = self.ZA[:, :w]
        return bigger


class ActiveSetSolver:
    """Primal active-set QP solver, hot-started from a guessed working set (Sec. III-C, IV).

    ``solve(qp, warm)`` starts from the feasible point of eq. 14 with the rows of
    ``warm.active_keys`` (that exist in ``qp``) active at it, or from the centres with an empty
    working set when there is no guess ("cold").
    """

    name = 'active-set'

    def __init__(self, settings: ActiveSetSettings | None = None) -> None:
        self.settings = settings or ActiveSetSettings()

    def solve(self, qp: WindowQP, warm: WarmStart | None = None) -> QPSolution:
        E, e = qp.E_zmp, qp.rows.e  # problem data, like E_bar for the dense backends
        t_start = time.perf_counter()
        cfg = self.settings
        guess: list[int] = []
        if warm is not None and warm.active_keys:
            index = qp.rows.index
            guess = [index[k] for k in warm.active_keys if k in index]
        guess = [r for _, first, pair in select_guess(qp, guess) for r in (first, pair)
                 if r >= 0]
        seq, p = qp.seq, qp.n_eq
        # the unconstrained minimiser, and every quantity through the ZMP Z = [Z^x; Z^y]:
        # the row values are c = E Z + e (eq. 9), one product for all m rows
        U_unc = -(seq.H_inv @ qp.g)
        Zs, Pu_bar = qp.Zs_flat, seq.Pu_bar
        Z_unc = Zs + Pu_bar @ U_unc
        c_unc = E @ Z_unc + e
        # U_0 of eq. 14 (feasible, the guessed rows active) is formed only if the first step
        # is blocked: when the guess is right, the step from any U_0 ends at the minimiser on W
        U: Array | None = None
        Z = c = Zs
        pin_rhs = U_unc[qp.pinned_vars] - qp.b_eq  # pins' values at U_unc
        ws = _WorkingSet(qp, capacity=max(8, 2 * len(guess) + 8))
        ws.start(guess, cfg.dependent_tol)
        in_w = np.zeros(qp.m, dtype=bool)
        in_w[ws.members] = True
        dependent = np.zeros(qp.m, dtype=bool)  # rows found dependent on W: never block
        changes = 0
        iterations = 0
        status = SolverStatus.MAX_ITER
        lam = np.zeros(0)
        while iterations < cfg.max_iter:
            if time.perf_counter() - t_start > cfg.time_limit:
                status = SolverStatus.TIME_LIMIT
                break
            iterations += 1
            w = len(ws)
            # minimiser on W: U_W = U_unc + H^-1 A_W^T lam, S lam = -(A_W U_unc + c_W)
            if w:
                lam = -ws.solve(np.concatenate((pin_rhs, c_unc[ws.members])))
                Z_w = Z_unc + ws.ZA[:, :w] @ lam
            else:
                lam = np.zeros(0)
                Z_w = Z_unc
            c_w = E @ Z_w + e
            violated = (c_w < -cfg.primal_tol) & ~in_w & ~dependent
            r, alpha = -1, 1.0
            if violated.any():  # the step towards U_W is blocked
                if U is None:
                    U, _ = feasible_point(qp, ws.members)  # eq. 14
                    Z = Zs + Pu_bar @ U
                    c = E @ Z + e
                decrease = c - c_w
                idx = np.flatnonzero(violated & (decrease > 0.0))
                if len(idx):
                    ratios = c[idx] / decrease[idx]
                    j = int(ratios.argmin())
                    alpha = min(1.0, max(0.0, float(ratios[j])))
                    r = int(idx[j])
            if alpha > 0.0:
                U_w = U_unc + ws.HA[:, :w] @ lam if w else U_unc
                if alpha == 1.0:
                    U, Z, c = U_w, Z_w, c_w
                else:
                    U = U + alpha * (U_w - U)
                    Z = Z + alpha * (Z_w - Z)
                    c = c + alpha * (c_w - c)
            if r >= 0:  # a blocking row joins W
                if len(ws) >= ws.capacity:
                    ws = ws.grown(qp)
                if ws.add(r, cfg.dependent_tol):
                    in_w[r] = True
                    changes += 1
                else:
                    dependent[r] = True  # a combination of W's rows: it cannot block
                continue
            lam_in = lam[p:]
            if not len(lam_in):
                status = SolverStatus.OPTIMAL
                break
            worst = int(lam_in.argmin())
            low, high = float(lam_in[worst]), float(lam_in.max())
            if low >= -cfg.dual_tol * max(1.0, high, -low):
                status = SolverStatus.OPTIMAL
                break
            in_w[ws.members[worst]] = False  # the most negative multiplier leaves W
            ws.remove(worst)
            changes += 1
        multipliers = np.zeros(qp.m)
        eq = np.zeros(p)
        if len(lam) == len(ws):  # the multipliers of the last minimiser, for the final W
            multipliers[ws.members] = lam[p:]
            eq = lam[:p]
        return QPSolution(U=U, multipliers=multipliers,
                          active=np.array(sorted(ws.members), dtype=np.intp), status=status,
                          iterations=iterations, solve_time=time.perf_counter() - t_start,
                          solver=self.name, active_set_changes=changes, eq_multipliers=eq)
