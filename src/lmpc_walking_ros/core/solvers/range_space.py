"""The range-space linear algebra of the active-set solver on one working set W (Sec. IV;
Nocedal & Wright, Sec. 16.2): what ``active_set_.py`` iterates with.

With H factorised once per sampling sequence and G = Pu H^-1 Pu^T precomputed, the
equality-constrained QP on a working set W

    min 1/2 U^T H U + g^T U   s.t.  a_w^T U + c_w = 0  (w in W)

is solved through its Schur complement S = A_W H^-1 A_W^T, whose entries are read off G
(S_rs = (n_r . n_s) G[k_r, k_s] for two ZMP rows with unit normals n at samples k) and off
H^-1 Pu^T for the pinned jerks (eq. 16c). The Cholesky factor of S is extended by one row per
added constraint (O(|W|^2)) and rebuilt only when a constraint is dropped: no factorisation of
H or of the full KKT system during a solve. Iterates are (2, 2N) arrays of the jerks and the
ZMP (rows x, y), so that one step evaluates all m rows with one gather (``row_values``), and
the minimiser on W is one product with W's rows of a per-sequence matrix (``Basis``, made by
the solver's ``prepare`` at configure).
"""

from __future__ import annotations

import numpy as np
from scipy.linalg import lapack as _lapack

from ..constraints import WindowConstraints
from ..lip import Array
from ..qp import SequenceQP, WindowQP

EMPTY = np.zeros(0)
EMPTY2 = np.zeros((0, 0))
EMPTY_K = np.zeros(0, dtype=np.intp)
EMPTY_N = np.zeros((0, 2))
for _arr in (EMPTY, EMPTY2, EMPTY_K, EMPTY_N):
    _arr.setflags(write=False)
_posv = _lapack.dposv


class Basis:
    """What a solve reads of its sequence, in the solver's layout (made once per sequence).

    Iterates are (2, 2N) arrays ``UZ``: row 0 the x axis, row 1 the y axis; columns 0..N-1
    the jerks U, N..2N-1 the ZMP Z at the samples. A multiplier's effect on U and Z (the
    step H^-1 a lam and Pu H^-1 a lam) is one row of A (a pinned jerk i: [H^-1 e_i,
    H^-1 Pu^T e_i]) or of B (a ZMP row at sample k: [H^-1 Pu^T e_k, G e_k], times its
    normal), so that the minimiser on W costs one product with W's rows gathered.
    """

    __slots__ = ('A', 'A_neg', 'B', 'B0', 'G', 'HinvPuT', 'N', 'X_state')

    def __init__(self, seq: SequenceQP) -> None:
        Hinv, HinvPuT = seq.H_inv_axis, seq.HinvPuT
        self.N = seq.N
        self.A = np.hstack((Hinv.T, HinvPuT))  # (N, 2N)
        self.A_neg = -self.A  # g^T A_neg = [U_unc, Z_unc - Zs] (one axis a row)
        # (N, 2N), C-ordered: a solve gathers its rows (hstack of transposes is F-ordered,
        # whose rows are strided: a row's gather then reads 2N cache lines)
        self.B = np.ascontiguousarray(np.hstack((HinvPuT.T, seq.G.T)))
        self.B0 = self.B[:0]  # B's rows of an empty W
        self.G, self.HinvPuT = seq.G, HinvPuT
        # For ``ActiveSetSolver.hot_start``, in the layout v = [U^x, U^y, Z^x, Z^y] (4N):
        # U_unc and Z_unc per unit of each entry of the state (3, 2) raveled (entry i of
        # axis a is column 2i + a), without g's state-free terms (g_axis = Gs x_hat + ...,
        # Z_unc = Ps x_hat + Pu U_unc, eq. 7, 12)
        N = self.N
        Ks = np.dot(seq.Gs.T, self.A_neg)  # (3, 2N) per axis: [U, Z]
        Ks[:, N:] += seq.prediction.Ps.T
        X = np.zeros((2, 2, N, 3, 2))  # [U/Z, axis, sample, state entry, its axis]
        for a in range(2):
            X[:, a, :, :, a] = Ks.reshape(3, 2, N).transpose(1, 2, 0)
        self.X_state = np.ascontiguousarray(X.reshape(4 * N, 6).T)  # (6, 4N)
        for arr in (self.A, self.A_neg, self.B, self.X_state):
            arr.setflags(write=False)


class WorkingSet:
    """W = the 2P pins (U^x_0..U^x_{P-1}, then U^y) and ZMP rows; S, its factor L and the
    right-hand side -(A_W U_unc + c_W) of the multipliers, in that order."""

    __slots__ = ('BR', 'L', 'P', 'S', 'UZ_unc', 'basis', 'e', 'k', 'kR', 'members', 'n2',
                 'nR', 'nT', 'p', 'r', 'rhs')

    def __init__(self, qp: WindowQP, basis: Basis, UZ_unc: Array) -> None:
        self.basis = basis
        rows = qp.rows
        self.k, self.n2, self.e = rows.sample, rows.normals, rows.e
        self.UZ_unc = UZ_unc
        self.P = P = len(qp.pins)
        self.p = 2 * P
        self.members: list[int] = []
        self.kR, self.nR, self.nT, self.BR = EMPTY_K, EMPTY_N, EMPTY_N.T, basis.B0
        self.r = EMPTY_K  # the members as an array
        if P:
            self.S, self.L = qp.seq.pin_block(P)
            self.rhs = (UZ_unc[:, :P] - qp.pins.T).ravel()  # x pins, then y pins
        else:
            self.S = self.L = EMPTY2
            self.rhs = EMPTY

    @property
    def size(self) -> int:
        return self.p + len(self.members)

    def _refresh(self) -> None:
        r = self.r = np.array(self.members, dtype=np.intp)
        k, n = self.k.take(r), self.n2.take(r, 0)
        self.kR, self.nR, self.nT = k, n, n.T
        self.BR = self.basis.B.take(k, 0)  # (w, 2N): the members' rows of B

    def _column(self, r: int) -> tuple[Array, float, float]:
        """a_r^T H^-1 a_w for the members w, a_r^T H^-1 a_r, and c_r at U_unc."""
        k, n, G = int(self.k[r]), self.n2[r], self.basis.G
        parts = []
        if self.P:
            h = self.basis.HinvPuT[:self.P, k]
            parts += [n[0] * h, n[1] * h]
        if self.members:
            parts.append(np.dot(self.nR, n) * G[k].take(self.kR))
        s = np.concatenate(parts) if parts else EMPTY
        z = self.UZ_unc[:, self.basis.N + k]
        c = float(n @ z) + float(self.e[r])
        return s, float(G[k, k]), c

    def start(self, members: list[int], tol: float) -> Array | None:
        """Add ``members`` at once (one small factorisation); if one of them is dependent,
        add them one by one instead (the dependent ones are left out). Returns the
        multipliers of the minimiser on the new W when they came with the factorisation
        (None: call ``multipliers``)."""
        if not members:
            return None
        basis = self.basis
        N = basis.N
        r = np.array(members, dtype=np.intp)
        k = self.k.take(r)
        n = self.n2.take(r, 0)
        BR = basis.B.take(k, 0)  # (|r|, 2N)
        rows = np.dot(n, n.T)
        rows *= BR[:, N:].take(k, 1)  # (n_r . n_s) G[k_s, k_r]
        nT = n.T
        z = self.UZ_unc[:, N:].take(k, 1)  # (2, |r|): Z_unc at the rows' samples
        z *= nT
        c = z[0] + z[1]
        c += self.e.take(r)
        if self.p:
            p, w = self.p, self.p + len(members)
            h = basis.HinvPuT[:self.P].take(k, 1)  # (P, |r|)
            S = np.empty((w, w))
            S[:p, :p] = self.S
            S[:self.P, p:] = h * n[:, 0]
            S[self.P:p, p:] = h * n[:, 1]
            S[p:, :p] = S[:p, p:].T
            S[p:, p:] = rows
            rhs = np.concatenate((self.rhs, c))
        else:
            S, rhs = rows, c
        # S lam = -(A_W U_unc + c_W): potrf and potrs in one call (L: the lower triangle,
        # the only one LAPACK reads of it here)
        L, lam, info = _posv(S, rhs, lower=1)
        if info != 0 or min(L.diagonal().tolist()) ** 2 <= tol * max(S.diagonal().tolist()):
            for m in members:
                self.add(m, tol)
            return None
        self.S, self.L, self.rhs = S, L, rhs
        self.members = list(members)
        self.r = r
        self.kR, self.nR, self.nT, self.BR = k, n, nT, BR
        lam *= -1.0
        return lam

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
        self.L = np.linalg.cholesky(self.S) if len(keep) else EMPTY2
        del self.members[position]
        self._refresh()

    def multipliers(self) -> Array:
        """lam of the minimiser on W: S lam = -(A_W U_unc + c_W)."""
        lam, _ = _lapack.dpotrs(self.L, self.rhs, lower=1)
        return -lam

    def minimum(self, lam: Array | None = None) -> tuple[Array, Array]:
        """(lam, UZ_W) of the minimiser on W: its multipliers (``lam`` when ``start`` gave
        them) and its U and Z, U_W = U_unc + H^-1 A_W^T lam; on an empty W, U_unc."""
        if not self.size:
            return EMPTY, self.UZ_unc
        if lam is None:
            lam = self.multipliers()
        return lam, self.minimiser(lam)

    def minimiser(self, lam: Array) -> Array:
        """(2, 2N): U and Z of the minimiser on W, U_unc + H^-1 A_W^T lam and its ZMP."""
        weighted = self.nT * (lam[self.p:] if self.p else lam)  # (2, w): n_r lam_r
        UZ = np.dot(weighted, self.BR)
        if self.P:  # x pins, then y pins
            UZ += np.dot(lam[:self.p].reshape(2, self.P), self.basis.A[:self.P])
        UZ += self.UZ_unc
        return UZ


def row_values(UZ: Array, N: int, rows: WindowConstraints) -> Array:
    """E Z + e (eq. 9) of every row at the ZMP of UZ (2, 2N): one gather."""
    z = UZ[:, N:].take(rows.sample, 1)  # (2, m): the ZMP at the rows' samples
    z *= rows.normals.T
    c = z[0] + z[1]
    c += rows.e
    return c
