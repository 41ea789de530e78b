"""Warm starts from one solve to the next: the guessed active set (Sec. III-C) and the
previous primal and dual solution shifted to the new window.

A new window gets the guess of ``ActiveSetGuess`` and the previous jerks resampled at its
intervals (a piecewise-constant jerk is a function of absolute time, whatever the sampling);
multipliers are carried by row key, zero for rows outside the guess. A tick inside the same
window (the pinned sub-intervals of eq. 16) gets the previous tick's working set and solution
as they are.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field, replace

import numpy as np

from .constraints import EDGE, TIME, WindowConstraints, frozen_instance
from .guess import ActiveSetGuess
from .lip import Array
from .qp import SequenceQP, WindowQP
from .solvers.base import QPSolution, WarmStart


def shift_jerks(U: Array, t0: float, intervals: tuple[float, ...], t0_new: float,
                seq: SequenceQP) -> Array:
    """The jerks U (2N,) of a window starting at t0, resampled on the intervals of ``seq``
    starting at ``t0_new``: each new interval takes the jerk in force at its middle (the last
    one beyond the old horizon)."""
    N_old = len(intervals)
    ends = t0 + np.cumsum(intervals)
    times = t0_new + seq.midpoints
    j = np.minimum(np.searchsorted(ends, times, side='right'), N_old - 1)
    return U.take(np.concatenate((j, N_old + j)))


def _shift(U: Array, prev: SequenceQP, t0: float, t0_new: float, seq: SequenceQP) -> Array:
    """``shift_jerks`` from a window of sequence ``prev``: its interval ends are its
    prediction's sample times (the same floats as the cumulative sum of its intervals)."""
    N_old = prev.N
    j = (t0 + prev.prediction.times).searchsorted(t0_new + seq.midpoints, side='right')
    np.minimum(j, N_old - 1, out=j)
    return U.reshape(2, N_old).take(j, axis=1).reshape(-1)  # [U^x[j]; U^y[j]]


@dataclass
class WarmStarter:
    """Remembers the last solve and forms the warm start of the next one.

    ``prepare`` forms a new window's warm start ahead of time (it needs the window's rows,
    not its state), so that the window's first tick only assembles and solves the QP;
    ``prepare_tick`` the same for the next tick of the last solve's window. Both take what
    the solver makes of the warm start ahead (``WarmStart.hot``).
    """

    guesser: ActiveSetGuess = field(default_factory=ActiveSetGuess)
    _qp: WindowQP | None = None
    _sol: QPSolution | None = None
    _guess: frozenset | None = None  # the guess given to the last solve (None: same window)
    # (rows, solution it came from, warm start, pins: None for a window's first tick)
    _prepared: tuple | None = None
    _by_key: bool = False  # the next warm start carries the last solve by row key only

    def reset(self) -> None:
        self._qp = self._sol = self._guess = self._prepared = None
        self._by_key = False
        self.guesser.reset()

    def new_plan(self) -> None:
        """The plan changed (its rows may differ in number and order, even within the window
        of the last solve): the next warm start carries the last solve by row key, as a new
        window's does (the guess, the jerks by absolute time, multipliers by key), not by row
        index. A replanned footstep or touchdown moves few active rows, so the solve stays
        warm (a planner replanning at every tick made every solve cold: 12 iterations a tick
        instead of 1); a wrong guess costs iterations, never correctness."""
        self._prepared = None
        self._by_key = self._qp is not None

    def prepare(self, t0: float, seq: SequenceQP, rows: WindowConstraints,
                hot: Callable[[WarmStart], object] | None = None) -> WarmStart | None:
        """Form the warm start of the window (t0, seq) with these rows, from the last solve;
        ``hot``: what the solver makes of it ahead (``WarmStart.hot``)."""
        if self._qp is None or self._sol is None:
            return None
        # (the multipliers are left out for a solver that makes a hot start: it reads none)
        warm = self._new_window(t0, seq, rows, multipliers=hot is None)
        if hot is not None:
            warm = _with_hot(warm, hot(warm))
        self._prepared = (rows, self._sol, warm, None)
        return warm

    def prepare_tick(self, rows: WindowConstraints, pins: Array,
                     hot: Callable[[WarmStart], object] | None = None) -> WarmStart | None:
        """Form the warm start of the next tick of the last solve's window, whose rows are
        these (``rows.after(len(pins))`` of the window's) and whose pinned jerks are ``pins``
        (this very array: ``warm`` takes it for a QP with these rows and pins)."""
        prev, sol = self._qp, self._sol
        if prev is None or sol is None:
            return None
        # (the multipliers are left out for a solver that makes a hot start: it reads none)
        warm = _same_window(prev, sol, rows, pins, multipliers=hot is None)
        if hot is not None:
            warm = _with_hot(warm, hot(warm))
        self._prepared = (rows, sol, warm, pins)
        return warm

    def _new_window(self, t0: float, seq: SequenceQP, rows: WindowConstraints,
                    multipliers: bool = True) -> WarmStart:
        prev, sol = self._qp, self._sol
        self.guesser.update(prev, sol)
        keys = self.guesser.guess(rows, t0)
        U = _shift(sol.U, prev.seq, prev.t0, t0, seq)
        lam = _carry(sol, prev, rows, keys) if multipliers else None
        return frozen_instance(WarmStart, {'active_keys': keys, 'U': U, 'multipliers': lam,
                                           'active_rows': None, 'hot': None})

    def warm(self, qp: WindowQP) -> WarmStart:
        """The warm start for ``qp``."""
        prev, sol = self._qp, self._sol
        if prev is None or sol is None:
            self._guess = self.guesser.guess(qp.rows, qp.t0)
            return WarmStart(active_keys=self._guess)
        prepared, by_key, self._by_key = self._prepared, self._by_key, False
        if (not by_key and abs(prev.t0 - qp.t0) < 1e-9 and prev.seq is qp.seq
                and qp.n_pins >= prev.n_pins):
            self._guess = None
            if (prepared is not None and prepared[0] is qp.rows and prepared[1] is sol
                    and prepared[3] is qp.pins):  # made by prepare_tick
                self._prepared = None
                return prepared[2]
            return _same_window(prev, sol, qp.rows, qp.pins)
        if (prepared is not None and prepared[0] is qp.rows and prepared[1] is sol
                and prepared[3] is None):
            warm = prepared[2]
        else:
            warm = self._new_window(qp.t0, qp.seq, qp.rows)
        self._prepared = None
        self._guess = warm.active_keys
        if qp.n_pins:  # a window entered without its first tick
            warm.U[qp.pinned_vars] = qp.b_eq
        return warm

    def update(self, qp: WindowQP, sol: QPSolution, used: Array | None = None) -> bool | None:
        """Remember the solve, and the jerks ``used`` if they are not the solution's (a
        fallback): the next warm start shifts those. Returns whether the window's guess was
        exact (None for a later tick of a window, or a solve that did not reach
        optimality)."""
        if used is not None and used is not sol.U:
            sol = replace(sol, U=used)
        self._qp, self._sol = qp, sol
        if self._guess is None or not sol.ok:
            return None
        return self.guesser.stats.record(self._guess, sol.active_keys(qp))


def _same_window(prev: WindowQP, sol: QPSolution, rows: WindowConstraints,
                 pins: Array, multipliers: bool = True) -> WarmStart:
    """A later tick of the same window: the previous working set, as it is; the rows are
    the previous ones without those of the newly pinned samples."""
    shift = len(prev.rows.e) - len(rows.e)
    active = sol.active
    kept = active[active >= shift]
    U = sol.U.copy()
    # the pins (eq. 16c): U^x_0..p-1, U^y_0..p-1
    U.reshape(2, prev.seq.N)[:, :len(pins)] = pins.T
    lam = None
    if multipliers:
        lam = np.zeros(rows.m)
        lam[kept - shift] = sol.multipliers[kept]
    return frozen_instance(WarmStart, {'active_keys': _NO_KEYS, 'U': U, 'multipliers': lam,
                                       'active_rows': kept - shift, 'hot': None})


_NO_KEYS: frozenset = frozenset()


def _with_hot(warm: WarmStart, hot: object) -> WarmStart:
    """``warm`` with the solver's hot start ``hot`` (``dataclasses.replace``, without its
    look-up of the fields: a warm start is made every tick)."""
    fields = dict(warm.__dict__)
    fields['hot'] = hot
    return frozen_instance(WarmStart, fields)


def _carry(sol: QPSolution, prev: WindowQP, rows: WindowConstraints,
           keys: frozenset) -> Array:
    """Multipliers of the new rows: the previous ones by key for guessed rows, else zero."""
    lam = np.zeros(rows.m)
    old = prev.rows.index
    new = rows.index
    for key in keys:
        i = old.get(key)
        if i is None:
            i = old.get((prev.rows.keys[-1][TIME], key[EDGE]))  # end of the preview
        if i is not None:
            lam[new[key]] = sol.multipliers[i]
    return lam
