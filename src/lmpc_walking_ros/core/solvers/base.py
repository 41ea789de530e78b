"""One result type for every QP backend, and the backend protocol."""

from __future__ import annotations

import enum
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np
from numpy.typing import NDArray

from ..lip import Array
from ..qp import WindowQP


class SolverStatus(enum.Enum):
    OPTIMAL = 'optimal'
    MAX_ITER = 'max_iter'  # stopped at the iteration cap; U is the current iterate
    TIME_LIMIT = 'time_limit'  # stopped at the time cap; U is the current iterate
    INFEASIBLE = 'infeasible'
    NUMERICAL_ERROR = 'numerical_error'

    @property
    def stopped_early(self) -> bool:
        return self in (SolverStatus.MAX_ITER, SolverStatus.TIME_LIMIT)


@dataclass(frozen=True)
class KKTResiduals:
    """Infinity norms of the KKT conditions of E U + e >= 0, A U = b (multipliers >= 0)."""

    stationarity: float  # |H U + g - E^T lam - A^T nu|
    primal: float  # max(0, -(E U + e)) and |A U - b|
    dual: float  # max(0, -lam)
    complementarity: float  # |min(lam, E U + e)|, per row: lam = 0 or the row is tight

    @property
    def max(self) -> float:
        return max(self.stationarity, self.primal, self.dual, self.complementarity)


@dataclass
class QPSolution:
    """Primal solution, multipliers, active set, status, effort and time of one solve."""

    U: Array  # (2N,) jerks [U^x; U^y]
    multipliers: Array  # (m,) lam >= 0 of E_bar U + e_bar >= 0
    active: NDArray[np.intp]  # indices of the rows held as equalities at the end
    status: SolverStatus
    iterations: int
    solve_time: float  # [s], the backend's own call
    solver: str
    active_set_changes: int = 0  # additions + removals of the working set
    eq_multipliers: Array = field(default_factory=lambda: np.zeros(0))

    def __repr__(self) -> str:
        return (f'QPSolution({self.solver}, {self.status.value}, iterations={self.iterations}, '
                f'active={len(self.active)}, {self.solve_time * 1e6:.0f} us)')

    @property
    def ok(self) -> bool:
        return self.status is SolverStatus.OPTIMAL

    def kkt_residuals(self, qp: WindowQP) -> KKTResiduals:
        U, lam, nu = self.U, self.multipliers, self.eq_multipliers
        c = qp.e_bar + qp.E_bar @ U
        grad = qp.seq.H @ U + qp.g - qp.E_bar.T @ lam
        primal = float(np.max(np.maximum(0.0, -c), initial=0.0))
        if qp.n_eq:
            grad = grad - qp.A_eq.T @ nu
            primal = max(primal, float(np.max(np.abs(qp.A_eq @ U - qp.b_eq))))
        return KKTResiduals(
            stationarity=float(np.max(np.abs(grad))),
            primal=primal,
            dual=float(np.max(np.maximum(0.0, -lam), initial=0.0)),
            complementarity=float(np.max(np.abs(np.minimum(lam, c)), initial=0.0)))

    def active_keys(self, qp: WindowQP) -> frozenset:
        """The keys of the active rows (computed once per solution and window)."""
        cached = self.__dict__.get('_keys')
        if cached is None or cached[0] is not qp.rows:
            keys = qp.rows.keys
            cached = (qp.rows, frozenset(keys[i] for i in self.active.tolist()))
            self.__dict__['_keys'] = cached
        return cached[1]


@dataclass(frozen=True)
class WarmStart:
    """A starting point for the next solve: a working set (row keys) and optionally U, lam."""

    active_keys: frozenset = frozenset()
    U: Array | None = None
    multipliers: Array | None = None  # (m,) for the rows of the new window
    active_rows: NDArray[np.intp] | None = None  # the same working set as row indices
    # what a backend made ahead of the solve from the above and the window's state-free
    # data (``ActiveSetSolver.hot_start``); backends that did not make it ignore it
    hot: object | None = None


@dataclass(frozen=True)
class SolverOptions:
    """Options every backend takes, each mapped onto its own settings (None: its default).

    ``tolerance``: primal feasibility [m] and optimality (active set: relative multipliers;
    proxsuite: residuals and duality gap; daqp: primal and dual); ``max_iterations``;
    ``time_budget`` [s] per solve (the node's ``time_budget`` parameter, its 0 made the control
    period): the active-set solver stops there with its feasible iterate; proxsuite, daqp and
    quadprog have no time limit and ignore it.
    """

    tolerance: float | None = None
    max_iterations: int | None = None
    time_budget: float | None = None


class QPSolver(Protocol):
    """A backend: ``solve`` one window, keeping whatever state it likes across ticks."""

    name: str

    def solve(self, qp: WindowQP, warm: WarmStart | None = None) -> QPSolution: ...
