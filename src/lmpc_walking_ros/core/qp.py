"""The walking QP of eq. 10-12 for both axes, U = [U^x; U^y].

    min_U  1/2 U^T H U + U^T g     s.t.  E_bar U + e_bar >= 0,   A_eq U = b_eq

H depends only on the sampling sequence and the weights: ``SequenceQP`` builds it, its
Cholesky factor and the products every solver reuses, once per sequence. ``WindowQP`` holds
what changes every tick: the state, g, the rows and their keys.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property

import numpy as np
import scipy.linalg

from .constraints import WindowConstraints
from .errors import InputError
from .lip import Array
from .params import CostWeights
from .prediction import Prediction


class SequenceQP:
    """Everything that depends only on the sampling sequence and the weights.

    Parameters
    ----------
    prediction : Prediction
        The sequence's matrices (eq. 6-8).
    weights : CostWeights
        The weights of eq. 11 and of the terminal capture-point cost.
    label : str
        A name for logs and benchmarks.
    time_weights : array (N,), optional
        w_k: each sample's terms of eq. 11 count w_k times (T_k / T_1: time-weighted).
    omega : float, optional
        sqrt(g / h) [1/s] of the LIP (``LipParams.omega``), for the capture point; needed
        when ``weights.capture_weight > 0``.
    period : float, optional
        T_1 [s], the unit of the time weights (the terminal weight is capture_weight / T_1);
        needed when ``weights.capture_weight > 0``.
    """

    def __init__(self, prediction: Prediction, weights: CostWeights, label: str = '',
                 time_weights: Array | None = None, omega: float | None = None,
                 period: float | None = None) -> None:
        p = prediction
        self.label = label or f'N={prediction.N}'
        self.prediction = p
        self.weights = weights
        self.zeta = float(-p.Ps[0, 2] + p.Pps[0, 2])  # h / g, read off eq. 4
        N = p.N
        self.N = N
        self.n = 2 * N
        a, b = weights.alpha, weights.beta
        # eq. 11 -> 12, one axis: H = jerk I + alpha Pvu^T Pvu + beta Ppu^T Ppu; with
        # ``time_weights`` w_k (the sums of eq. 11 weighted by the intervals, for variable
        # sampling) each term of sample k counts w_k times
        w = np.ones(N) if time_weights is None else np.asarray(time_weights, dtype=float)
        H_axis = (weights.jerk_weight * np.diag(w) + a * p.Pvu.T @ (w[:, None] * p.Pvu)
                  + b * p.Ppu.T @ (w[:, None] * p.Ppu))
        # g_axis = Gs x_hat + Gr S_ref_axis
        Gs = a * p.Pvu.T @ (w[:, None] * p.Pvs) + b * p.Ppu.T @ (w[:, None] * p.Pps)
        Gr = -b * p.Ppu.T * w
        # Extension of eq. 11: a terminal cost on the divergent component of motion (as in
        # DCM-based MPC), gamma / 2 |xi_N - xi_ref|^2 per axis with the capture point of the
        # last previewed state xi_N = Pxs x_hat + Pxu U, Pxs = (Pps + Pvs / omega)[N-1],
        # Pxu = (Ppu + Pvu / omega)[N-1], and xi_ref the capture point of the reference ZMP
        # path at t_N (``viability.CaptureRegion.reference``); gamma = capture_weight / T_1,
        # counted once (not weighted by T_N / T_1: a terminal term, the same in every
        # sequence). H gains the rank-one gamma Pxu Pxu^T, Gs gamma Pxu Pxs^T, and
        # g_axis the term Gxi xi_ref, Gxi = -gamma Pxu.
        self.capture_gain = 0.0  # gamma, in the units of eq. 12 (0: the paper's QP)
        self.Gxi = np.zeros(N)
        if weights.capture_weight > 0.0:
            if omega is None or period is None or not (omega > 0.0 and period > 0.0):
                raise InputError('a terminal capture-point cost needs omega and T_1 '
                                 f'(got omega={omega!r}, period={period!r})')
            gamma = weights.capture_weight / period
            Pxs = p.Pps[-1] + p.Pvs[-1] / omega
            Pxu = p.Ppu[-1] + p.Pvu[-1] / omega
            H_axis = H_axis + gamma * np.outer(Pxu, Pxu)
            Gs = Gs + gamma * np.outer(Pxu, Pxs)
            self.Gxi = -gamma * Pxu
            self.capture_gain = gamma
        self.H_axis = H_axis
        self.H = scipy.linalg.block_diag(H_axis, H_axis)
        self.L = scipy.linalg.cholesky(H_axis, lower=True)  # H_axis = L L^T
        self.Gs, self.Gr = Gs, Gr
        # Products for range-space solvers and the feasible start (Sec. III-D, IV)
        H_inv = scipy.linalg.cho_solve((self.L, True), np.eye(N))
        self.H_inv_axis = H_inv
        self.HinvPuT = H_inv @ p.Pu.T  # H^-1 Pu^T, (N, N)
        self.G = p.Pu @ self.HinvPuT  # Pu H^-1 Pu^T, (N, N)
        self.Pu_inv = scipy.linalg.solve_triangular(p.Pu, np.eye(N), lower=True)
        self.Pu_inv_Ps = self.Pu_inv @ p.Ps  # eq. 14: U_0 = Pu^-1 Z^f - Pu^-1 Ps x_hat
        for arr in (self.H_axis, self.H, self.L, self.Gs, self.Gr, self.Gxi, self.H_inv_axis,
                    self.HinvPuT, self.G, self.Pu_inv, self.Pu_inv_Ps):
            arr.setflags(write=False)
        # the middle of each interval, from the window start (eq. 3's T_k halved)
        self.midpoints = p.times - np.asarray(p.intervals) / 2.0
        self.midpoints.setflags(write=False)
        # per pin count, made on first use (an lru_cache shared by all sequences would thrash
        # with the 40 sequences of the variable scheme)
        self._pin_blocks: dict[int, tuple[Array, Array]] = {}
        self._tail_invs: dict[int, Array] = {}
        self._pinned: dict[int, Array] = {}
        self._state_rows: dict[bytes, tuple[Array, Array]] = {}

    @property
    def intervals(self) -> tuple[float, ...]:
        return self.prediction.intervals

    def pin_block(self, P: int) -> tuple[Array, Array]:
        """S = A H^-1 A^T of the pins of U^x_0..U^x_{P-1} and U^y_0..U^y_{P-1} (eq. 16c),
        and its Cholesky factor (made once per pin count, kept by the sequence)."""
        cached = self._pin_blocks.get(P)
        if cached is not None:
            return cached
        S = np.zeros((2 * P, 2 * P))
        S[:P, :P] = S[P:, P:] = self.H_inv_axis[:P, :P]
        L = np.linalg.cholesky(S)
        S.setflags(write=False)
        L.setflags(write=False)
        self._pin_blocks[P] = (S, L)
        return S, L

    def pinned_index(self, p: int) -> Array:
        """Indices of U^x_0..U^x_{p-1} and U^y_0..U^y_{p-1} in U (read-only, made once per
        pin count)."""
        out = self._pinned.get(p)
        if out is None:
            out = self._pinned[p] = np.concatenate((np.arange(p), self.N + np.arange(p)))
            out.setflags(write=False)
        return out

    def state_rows(self, samples: Array) -> tuple[Array, Array]:
        """[Pps; Pvs; Pas] (3k, 3) and [Ppu; Pvu; Pau] (3k, N) at the k ``samples`` (eq. 6-8
        restricted to those rows; read-only, kept per samples, a few dozen at most)."""
        key = samples.tobytes()
        out = self._state_rows.get(key)
        if out is None:
            p = self.prediction
            Ps = np.concatenate([M.take(samples, 0) for M in (p.Pps, p.Pvs, p.Pas)])
            Pu = np.concatenate([M.take(samples, 0) for M in (p.Ppu, p.Pvu, p.Pau)])
            Ps.setflags(write=False)
            Pu.setflags(write=False)
            if len(self._state_rows) >= 64:
                self._state_rows.clear()
            out = self._state_rows[key] = (Ps, Pu)
        return out

    def Pu_tail_inv(self, p: int) -> Array:
        """inv(Pu[p:, p:]): the ZMP of samples p.. to the free jerks when U_0..U_{p-1} are
        pinned (eq. 14 with eq. 16c; made once per pin count, kept by the sequence)."""
        if p == 0:
            return self.Pu_inv
        out = self._tail_invs.get(p)
        if out is None:
            out = scipy.linalg.solve_triangular(self.prediction.Pu[p:, p:],
                                                np.eye(self.N - p), lower=True)
            out.setflags(write=False)
            self._tail_invs[p] = out
        return out

    def gradient_parts(self, s_ref: Array, capture_target: Array | None = None
                       ) -> tuple[Array, Array | None]:
        """The terms of g (eq. 12) that do not depend on the state: Gr S_ref (N, 2) and, with
        a terminal capture-point cost, Gxi xi_ref (N, 2) (read-only; a window's ticks share
        them)."""
        base = self.Gr @ s_ref
        base.setflags(write=False)
        if not self.capture_gain:
            return base, None
        if capture_target is None:
            raise InputError(f'the sequence {self.label} has a terminal capture-point '
                             'cost: its target is needed')
        cap = self.Gxi[:, None] * capture_target  # Gxi xi_ref^T
        cap.setflags(write=False)
        return base, cap

    def gradient(self, state: Array, s_ref: Array, capture_target: Array | None = None,
                 parts: tuple[Array, Array | None] | None = None) -> Array:
        """g of eq. 12 (2N,) for the state (3, 2), the CoM references s_ref (N, 2) and, with
        a terminal capture-point cost, its target xi_ref (2,); ``parts``: their terms made
        beforehand (``gradient_parts`` of the same s_ref and target)."""
        base, cap = self.gradient_parts(s_ref, capture_target) if parts is None else parts
        g = self.Gs @ state
        g += base
        if cap is not None:
            g += cap
        return g.T.ravel()


@dataclass(frozen=True, eq=False)
class WindowQP:
    """The QP of one preview window (eq. 10-12), with optional pinned jerks (eq. 16c)."""

    seq: SequenceQP
    t0: float  # absolute window start [s]
    state: Array  # (3, 2): x_hat and y_hat, the state at t0, as columns
    s_ref: Array  # (N, 2)
    rows: WindowConstraints  # rows of samples >= n_pins only
    pins: Array = field(default_factory=lambda: np.zeros((0, 2)))  # (p, 2) jerks (eq. 16c)
    # (2,) xi_ref of the terminal capture-point cost at the last sample (None without one)
    capture_target: Array | None = None
    # g's terms that do not depend on the state (``SequenceQP.gradient_parts`` of s_ref and
    # capture_target), shared by a window's ticks; None: made with g
    g_parts: tuple[Array, Array | None] | None = None

    def __repr__(self) -> str:
        return (f'WindowQP(t0={self.t0:.4f}, n={self.n}, m={self.m}, '
                f'pins={self.n_pins})')

    @cached_property
    def g(self) -> Array:
        """(2N,): g of eq. 12 at the state (made when first read)."""
        return self.seq.gradient(self.state, self.s_ref, self.capture_target, self.g_parts)

    @property
    def x_hat(self) -> Array:
        return self.state[:, 0]

    @property
    def y_hat(self) -> Array:
        return self.state[:, 1]

    @cached_property
    def Zs2(self) -> Array:
        """(N, 2): Ps x_hat and Ps y_hat, the ZMP with zero jerk (eq. 7, 8)."""
        return self.seq.prediction.Ps @ self.state

    @property
    def Zs(self) -> tuple[Array, Array]:
        return self.Zs2[:, 0], self.Zs2[:, 1]

    @property
    def E_interleaved(self) -> Array:
        """E of eq. 9, (m, 2N), acting on Z as an (N, 2) array raveled."""
        return self.rows.E_interleaved

    @cached_property
    def E_bar(self) -> Array:
        """E_bar of eq. 10, (m, 2N): row r is [n_x Pu[k], n_y Pu[k]]."""
        Pu_rows = self.seq.prediction.Pu[self.rows.sample]
        return np.hstack((self.rows.nx[:, None] * Pu_rows, self.rows.ny[:, None] * Pu_rows))

    @cached_property
    def e_bar(self) -> Array:
        """e_bar of eq. 10, (m,)."""
        Zx, Zy = self.Zs
        return self.rows.values(Zx, Zy)

    @property
    def n_pins(self) -> int:
        """p: jerks U_0..U_{p-1} of both axes are pinned (eq. 16c)."""
        return len(self.pins)

    @property
    def n_eq(self) -> int:
        return 2 * len(self.pins)

    @cached_property
    def pinned_vars(self) -> Array:
        """Indices of U^x_0..U^x_{p-1}, U^y_0..U^y_{p-1} (read-only, kept by the sequence)."""
        return self.seq.pinned_index(self.n_pins)

    @cached_property
    def A_eq(self) -> Array:
        """U_i = pinned jerk, rows for x then y (eq. 16c)."""
        A = np.zeros((self.n_eq, self.seq.n))
        A[np.arange(self.n_eq), self.pinned_vars] = 1.0
        return A

    @cached_property
    def b_eq(self) -> Array:
        return self.pins.T.flatten()  # [pins x; pins y]

    @property
    def n(self) -> int:
        return self.seq.n

    @property
    def m(self) -> int:
        return self.rows.m

    def zmp(self, U: Array) -> tuple[Array, Array]:
        """Predicted ZMP at the samples for jerks U (eq. 7, 8)."""
        N, Pu = self.seq.N, self.seq.prediction.Pu
        Zs = self.Zs2
        Zx = Pu @ U[:N]
        Zx += Zs[:, 0]
        Zy = Pu @ U[N:]
        Zy += Zs[:, 1]
        return Zx, Zy

    def constraint_values(self, U: Array) -> Array:
        """E_bar U + e_bar (eq. 10) through the ZMP, cheaper than the dense product: row r is
        n_r . (Pu U2)[k_r] + e_bar_r, U2 = [U^x, U^y], one product for both axes."""
        Zr = (self.seq.prediction.Pu @ U.reshape(2, self.seq.N).T).take(self.rows.sample, 0)
        Zr *= self.rows.normals
        out = Zr[:, 0] + Zr[:, 1]  # (np.add.reduce over the short axis is slower)
        out += self.e_bar
        return out

    def objective(self, U: Array) -> float:
        return float(0.5 * U @ self.seq.H @ U + U @ self.g)
