"""The paper's primal active-set solver with hot start (Sec. IV; Nocedal & Wright, Alg. 16.3).

Range-space method on the walking QP's structure. With H factorised once per sampling sequence
and G = Pu H^-1 Pu^T precomputed, the equality-constrained QP on a working set W

    min 1/2 U^T H U + g^T U   s.t.  a_w^T U + c_w = 0  (w in W)

is solved through its Schur complement S = A_W H^-1 A_W^T, whose entries are read off G
(S_rs = (n_r . n_s) G[k_r, k_s] for two ZMP rows with unit normals n at samples k) and off
H^-1 Pu^T for the pinned jerks (eq. 16c). The Cholesky factor of S is extended by one row per
added constraint (O(|W|^2)) and rebuilt only when a constraint is dropped: no factorisation of
H or of the full KKT system during a solve. Iterates are (2, 2N) arrays of the jerks and the
ZMP (rows x, y), so that one step evaluates all m rows with one gather, and the minimiser on W
is one product with W's rows of a per-sequence matrix (``_Basis``, made by ``prepare`` at
configure). The fixed cost per solve is that of its few dozen numpy and LAPACK calls: the hot
start's S lam = -c is one ``dposv``, and nothing of the anytime-safety path below is computed
when the hot start is optimal.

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


class _Basis:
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


class _WorkingSet:
    """W = the 2P pins (U^x_0..U^x_{P-1}, then U^y) and ZMP rows; S, its factor L and the
    right-hand side -(A_W U_unc + c_W) of the multipliers, in that order."""

    __slots__ = ('BR', 'L', 'P', 'S', 'UZ_unc', 'basis', 'e', 'k', 'kR', 'members', 'n2',
                 'nR', 'nT', 'p', 'r', 'rhs')

    def __init__(self, qp: WindowQP, basis: _Basis, UZ_unc: Array) -> None:
        self.basis = basis
        rows = qp.rows
        self.k, self.n2, self.e = rows.sample, rows.normals, rows.e
        self.UZ_unc = UZ_unc
        self.P = P = len(qp.pins)
        self.p = 2 * P
        self.members: list[int] = []
        self.kR, self.nR, self.nT, self.BR = _EMPTY_K, _EMPTY_N, _EMPTY_N.T, basis.B0
        self.r = _EMPTY_K  # the members as an array
        if P:
            self.S, self.L = qp.seq.pin_block(P)
            self.rhs = (UZ_unc[:, :P] - qp.pins.T).ravel()  # x pins, then y pins
        else:
            self.S = self.L = _EMPTY2
            self.rhs = _EMPTY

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
        s = np.concatenate(parts) if parts else _EMPTY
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
        self.L = np.linalg.cholesky(self.S) if len(keep) else _EMPTY2
        del self.members[position]
        self._refresh()

    def multipliers(self) -> Array:
        """lam of the minimiser on W: S lam = -(A_W U_unc + c_W)."""
        lam, _ = _lapack.dpotrs(self.L, self.rhs, lower=1)
        return -lam

    def minimiser(self, lam: Array) -> Array:
        """(2, 2N): U and Z of the minimiser on W, U_unc + H^-1 A_W^T lam and its ZMP."""
        weighted = self.nT * (lam[self.p:] if self.p else lam)  # (2, w): n_r lam_r
        UZ = np.dot(weighted, self.BR)
        if self.P:  # x pins, then y pins
            UZ += np.dot(lam[:self.p].reshape(2, self.P), self.basis.A[:self.P])
        UZ += self.UZ_unc
        return UZ


def _values(UZ: Array, N: int, rows: WindowConstraints) -> Array:
    """E Z + e (eq. 9) of every row at the ZMP of UZ (2, 2N): one gather."""
    z = UZ[:, N:].take(rows.sample, 1)  # (2, m): the ZMP at the rows' samples
    z *= rows.normals.T
    c = z[0] + z[1]
    c += rows.e
    return c


_EMPTY = np.zeros(0)
_EMPTY2 = np.zeros((0, 0))
_EMPTY_K = np.zeros(0, dtype=np.intp)
_EMPTY_N = np.zeros((0, 2))
for _arr in (_EMPTY, _EMPTY2, _EMPTY_K, _EMPTY_N):
    _arr.setflags(write=False)
_posv = _lapack.dposv
_minimum = np.minimum.reduce  # (x.min() goes through numpy's Python layer first)
_potrf = _lapack.dpotrf
_potrs = _lapack.dpotrs
_MAX_BASES = 256  # sequences whose _Basis a solver keeps (40 in the shipped scheme)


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
        # per sampling sequence (a plain dict, read every solve; emptied when a rebuild's new
        # sequences have pushed it past _MAX_BASES, so that old ones are not kept)
        self._bases: dict[SequenceQP, _Basis] = {}
        # (g's state-free terms, basis, their U_unc and Z_unc in v) of the last hot start
        self._unc: tuple | None = None

    def prepare(self, scheme) -> None:
        """Make what a solve reads of each sequence of ``scheme`` ahead of the first tick."""
        for seq in scheme.sequences:
            self._basis(seq)

    def _basis(self, seq: SequenceQP) -> _Basis:
        basis = self._bases.get(seq)
        if basis is None:
            if len(self._bases) >= _MAX_BASES:
                self._bases.clear()
            basis = self._bases[seq] = _Basis(seq)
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
        ws = _WorkingSet(qp, basis, UZ_unc)
        lam = ws.start(guess, cfg.dependent_tol) if guess else None
        # the hot start: the minimiser on the guessed W, U_W = U_unc + H^-1 A_W^T lam
        if ws.members or ws.p:
            if lam is None:
                lam = ws.multipliers()
            UZ_w = ws.minimiser(lam)
        else:
            lam, UZ_w = _EMPTY, UZ_unc
        c_w = _values(UZ_w, N, rows)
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
        # XM, rows in the layout v of _Basis: U_unc and Z_unc per unit of each state entry,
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
            lam, VT = _EMPTY2, XM[:7]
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

    def _iterate(self, qp: WindowQP, ws: _WorkingSet, shifted: Array | None,
                 first: tuple[Array, Array, Array] | None, t_start: float) -> QPSolution:
        """The iterations from the hot start, whose multipliers, minimiser and row values
        on the guessed W are ``first``."""
        cfg = self.settings
        clock = cfg.clock
        rows, seq, basis, UZ_unc = qp.rows, qp.seq, ws.basis, ws.UZ_unc
        N, p = basis.N, ws.p
        g2 = qp.g.reshape(2, N)
        Zs2 = qp.Zs2

        def values(UZ: Array) -> Array:  # E Z + e (eq. 9), all rows at once
            return _values(UZ, N, rows)

        def objective(UZ: Array) -> float:  # eq. 12 on (N, 2) jerks
            U2 = UZ[:, :N].T
            return float(0.5 * np.vdot(U2, seq.H_axis @ U2) + np.vdot(g2.T, U2))

        def at(U: Array) -> Array:  # (2, 2N): jerks U (2N,) and their ZMP
            U2 = U.reshape(2, N).T
            UZ = np.empty((2, 2 * N))
            UZ[:, :N] = U2.T
            UZ[:, N:] = (Zs2 + seq.prediction.Pu @ U2).T
            return UZ

        anchor: _Anchor | None = None

        def anchored() -> _Anchor:
            nonlocal anchor
            if anchor is None:
                U0, tight = shifted_feasible(qp, shifted)
                UZ = at(U0)
                anchor = _Anchor(UZ, objective(UZ), tight)
            return anchor

        def restart(a: _Anchor) -> _WorkingSet:
            """W := the rows tight at the anchored point (a valid primal start)."""
            w = _WorkingSet(qp, basis, UZ_unc)
            w.start(a.tight.tolist(), cfg.dependent_tol)
            return w

        excluded: Array | None = None  # rows in W, or found dependent on W (made on demand)
        tol = cfg.primal_tol
        UZ: Array | None = None  # the iterate
        c = _EMPTY
        changes = iterations = 0
        status = SolverStatus.MAX_ITER
        lam = _EMPTY
        while iterations < cfg.max_iter:
            # at least one step, whatever the time: else a budget below the cost of one
            # iteration would freeze the plan at the shifted previous one, tick after tick
            if iterations and clock() - t_start > cfg.time_limit:
                status = SolverStatus.TIME_LIMIT
                break
            iterations += 1
            if first is not None:  # the hot start, made by solve
                (lam, UZ_w, c_w), first = first, None
            else:
                if ws.size:  # the minimiser on W: U_W = U_unc + H^-1 A_W^T lam
                    lam = ws.multipliers()
                    UZ_w = ws.minimiser(lam)
                else:
                    lam, UZ_w = _EMPTY, UZ_unc
                c_w = values(UZ_w)
            r, alpha = -1, 1.0
            # rows in W sit at zero, so one minimum tells whether the step is blocked
            blocked = False
            if float(c_w.min()) < -tol:
                if excluded is None:
                    excluded = np.zeros(qp.m, dtype=bool)
                    excluded.put(ws.members, True)
                violated = (c_w < -tol) & ~excluded
                blocked = bool(violated.any())
            start = UZ is None  # the first step, from the hot start
            UZ_from = UZ
            if blocked:  # the step towards U_W is blocked
                if UZ_from is None:  # U_0 of eq. 14 with the guess active
                    U0, _ = feasible_point(qp, ws.members)
                    UZ_from = at(U0)
                    c = values(UZ_from)
                decrease = c - c_w
                idx = np.flatnonzero(violated & (decrease > 0.0))
                if len(idx):
                    ratios = c[idx] / decrease[idx]
                    j = int(ratios.argmin())
                    alpha = min(1.0, max(0.0, float(ratios[j])))
                    r = int(idx[j])
            if alpha == 1.0:
                UZ_new, c_new = UZ_w, c_w
            elif alpha > 0.0:
                UZ_new = UZ_from + alpha * (UZ_w - UZ_from)
                c_new = c + alpha * (c_w - c)
            else:
                UZ_new, c_new = UZ_from, c
            optimal = self._optimal(lam, p)
            if start and shifted is not None and (blocked or not optimal):
                # Anytime safety: the hot start did not end at the optimum. Iterate from
                # the better of its first step and the shifted previous plan made feasible,
                # with the rows tight there as W: every later step descends on its own W,
                # so an early stop never does worse than the previous plan (suboptimal
                # MPC's "feasibility + cost decrease", Scokaert, Mayne & Rawlings, IEEE TAC
                # 44(3), 1999). From a point off W's affine set the step towards U_W need
                # not descend, hence the restart with a new W rather than a step.
                a = anchored()
                if objective(UZ_new) > a.q:
                    ws = restart(a)
                    excluded = np.zeros(qp.m, dtype=bool)
                    excluded.put(ws.members, True)
                    UZ, c = a.UZ.copy(), values(a.UZ)
                    lam = _EMPTY
                    iterations -= 1  # the hot start made no step
                    continue
            UZ, c = UZ_new, c_new
            if r >= 0:  # a blocking row joins W (or is dependent on it and cannot block)
                changes += ws.add(r, cfg.dependent_tol)
                excluded[r] = True  # type: ignore[index]  (made when a row was violated)
                continue
            if optimal:
                status = SolverStatus.OPTIMAL
                break
            lam_in = lam[p:].tolist()
            worst = lam_in.index(min(lam_in))
            if excluded is None:
                excluded = np.zeros(qp.m, dtype=bool)
                excluded.put(ws.members, True)
            excluded[ws.members[worst]] = False  # the most negative multiplier leaves W
            ws.remove(worst)
            changes += 1
        if UZ is None:  # stopped before the first step
            if shifted is not None:  # the shifted plan, made feasible, with its tight rows
                a = anchored()
                ws = restart(a)
                UZ = a.UZ
            else:  # U_0 of eq. 14 with the guess active
                U0, _ = feasible_point(qp, ws.members)
                UZ = at(U0)
            lam = _EMPTY
        return self._solution(qp, ws, UZ, lam, status, iterations, changes, t_start)

    def _solution(self, qp: WindowQP, ws: _WorkingSet, UZ: Array, lam: Array,
                  status: SolverStatus, iterations: int, changes: int,
                  t_start: float) -> QPSolution:
        """The result at the iterate UZ on W, with the multipliers ``lam`` of the last
        minimiser if they are W's."""
        multipliers = np.zeros(len(qp.rows.e))
        eq = _EMPTY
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
