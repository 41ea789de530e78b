"""A guess of the active set of the next window (Sec. III-C).

From the active set at optimality of window i (or the working set of a solve stopped early,
the last paragraph of III-C), the guess for window i + 1 is formed by row keys, not indices,
so it does not depend on the number of edges per sample or on the sampling sequence:

- o1, sliding: a row active at absolute time t stays active at t (the same edge at the same
  time); with variable sampling, at the nearest sample of the same edge and phase;
- the end of the preview: a row active at the window's last sample, in the middle of a
  support phase, is held there by the end of the horizon, not by time: it moves to the new
  last sample;
- o3, a new single support entering the preview: the ZMP enters the new sole at its corner
  nearest to the previous sole (two rows, the edges meeting there), and leaves the previous
  sole through the edge that the segment between them crosses (one row, at the last sample
  of the previous single support).

The paper's irregular constraints depend on the gains (the paper tunes its guess for them).
Here they are caught by extrapolating, row by row, the last two windows' optimal values: a
guessed row whose multiplier, continued linearly, would fall to zero is left out, and a row
whose distance to its edge (within ``near`` of it), continued linearly, would reach zero is
added. The end-of-preview rows are followed as (edge, last sample). Extrapolation is skipped
right after a new single support entered the preview, which changes the solution's shape.
``GuessStats`` measures how often the guess is exact.
"""

from __future__ import annotations

from bisect import bisect_left
from dataclasses import dataclass, field
from operator import itemgetter
from typing import NamedTuple

import numpy as np

from .constraints import EDGE, TIME, RowKey, WindowConstraints
from .footsteps import SupportPhase
from .qp import WindowQP
from .solvers.base import QPSolution


class _Active(NamedTuple):  # a tuple: made for every active row of every window
    key: RowKey
    tail: bool  # at the window's last sample, which is not the first of its phase
    phase: SupportPhase


@dataclass
class GuessStats:
    """How often the guess equalled the active set at optimality."""

    windows: int = 0
    exact: int = 0

    @property
    def exact_share(self) -> float:
        return self.exact / self.windows if self.windows else float('nan')

    def record(self, guess: frozenset, active: frozenset) -> bool:
        self.windows += 1
        exact = guess == active
        self.exact += exact
        return exact


@dataclass
class ActiveSetGuess:
    """Keeps the last windows' active rows and forms the next window's guess.

    ``extrapolate``: use the last two windows' values (False: o1, end of preview and o3 only).
    ``near`` [m]: inactive rows closer than this to their edge are followed.
    """

    extrapolate: bool = True
    near: float = 0.02
    _previous: list[_Active] = field(default_factory=list)
    _previous_singles: frozenset = frozenset()
    _values: tuple[dict, dict] | None = None  # (window i-1, window i): key -> value
    _entered: bool = True  # a single support entered the preview in the last window
    stats: GuessStats = field(default_factory=GuessStats)

    def reset(self) -> None:
        """Forget the previous windows (a new plan, a jump in time)."""
        self._previous = []
        self._previous_singles = frozenset()
        self._values = None
        self._entered = True

    def update(self, qp: WindowQP, solution: QPSolution) -> None:
        """Remember the active (or working) set of ``solution`` on ``qp``."""
        rows = qp.rows
        singles = frozenset(p.step for p in set(rows.phases) if p.kind == 'single')
        self._entered = not self._previous or bool(singles - self._previous_singles)
        if self.extrapolate:
            values = _row_values(qp, solution, self.near)
            self._values = (self._values[1] if self._values else {}, values)
        last = len(rows.phases) - 1
        last_phase = rows.phases[last]
        # rows at the last sample are held by the end of the horizon, except the o3 rows of
        # a single support whose first sample is the last one (those slide with time)
        tail_ok = not (last_phase.kind == 'single' and (
            last == 0 or rows.phases[last - 1] is not last_phase))
        active = solution.active.tolist()
        keys = rows.keys
        samples = rows.sample.take(active).tolist() if active else []
        phases = rows.phases
        self._previous = [_Active(keys[r], tail_ok and k == last, phases[k])
                          for r, k in zip(active, samples, strict=True)]
        self._previous_singles = singles

    def guess(self, rows: WindowConstraints, t0: float) -> frozenset:
        """The guessed active keys of the window starting at t0 with these rows (all of them
        keys of ``rows``)."""
        index = rows.index
        last = len(rows.phases) - 1
        t_last = _sample_time_us(rows, last)
        out: set[RowKey] = set()
        by_edge: dict | None = None
        t0_us = round(t0 * 1e6)
        for a in self._previous:
            if a.tail:
                key = RowKey(t_last, a.key[EDGE])
                if key in index:
                    out.add(key)
                continue
            if a.key in index:
                out.add(a.key)
                continue
            if a.key[TIME] <= t0_us:  # it has left the window
                continue
            if by_edge is None:
                by_edge = _keys_by_edge(rows)
            near = _nearest(by_edge.get(a.key[EDGE], ()), a.key[TIME], a.phase, rows)
            if near is not None:
                out.add(near)
        if self._previous:
            out |= self._entering_single_support(rows, t_last)
        if self.extrapolate and self._values and not self._entered:
            self._extrapolate(rows, out, t_last)
        return frozenset(out)

    def _extrapolate(self, rows: WindowConstraints, out: set[RowKey], t_last: int) -> None:
        """Linear extrapolation of each followed row's value (multiplier > 0 when active,
        minus the distance to its edge when not)."""
        before, last = self._values
        get1, get0 = last.get, before.get
        # (the value continued linearly: 2 v1 - v0, when both windows followed the row with
        # the same sign; the last sample's rows are followed as ('tail', edge))
        for key in list(out):
            tracked = ('tail', key[EDGE]) if key[TIME] == t_last else key
            v1 = get1(tracked)
            if v1 is None:
                continue
            v0 = get0(tracked)
            if v0 is None or (v1 > 0) != (v0 > 0) or not 2.0 * v1 - v0 <= 0.0:
                continue
            now = get1(key)
            if (get1(('tail', key[EDGE]), 0) if now is None else now) > 0:
                out.discard(key)  # its multiplier would reach zero
        index = rows.index
        for tracked, v1 in last.items():  # the rows followed while inactive
            if v1 > 0:
                continue
            if tracked[0] == 'tail':
                key = (t_last, tracked[1])
            else:
                key = tracked
                if key[TIME] == t_last:
                    tracked = ('tail', key[EDGE])
                    v1 = get1(tracked)
                    if v1 is None:
                        continue
            if key in out or key not in index:
                continue
            v0 = get0(tracked)
            if v0 is None or (v1 > 0) != (v0 > 0):
                continue
            if 2.0 * v1 - v0 >= 0.0:
                out.add(key)  # its distance would reach zero

    def _entering_single_support(self, rows: WindowConstraints, t_last: int) -> set[RowKey]:
        """o3: the rows that become active when a new single support enters the preview."""
        last = len(rows.phases) - 1
        new = rows.phases[last]
        if new.kind != 'single' or new.step in self._previous_singles:
            return set()
        first = last
        while first > 0 and rows.phases[first - 1] is new:
            first -= 1
        before = next((j for j in range(last, -1, -1) if rows.phases[j].kind == 'single'
                       and rows.phases[j].step == new.step - 1), None)
        if before is None:
            return set()
        old = rows.phases[before]
        # entry: the new sole's corner nearest to the previous sole
        v = new.polygon.vertices
        c = int(np.argmin(np.linalg.norm(v - old.reference, axis=1)))
        p = len(v)
        edges = new.polygon.edge_ids
        t_entry = _sample_time_us(rows, first)
        out = {RowKey(t_entry, edges[(c - 1) % p]), RowKey(t_entry, edges[c])}
        # exit: the previous sole's edge crossed on the way from its centre to that corner
        d = v[c] - old.reference
        nd = old.polygon.normals @ d
        dist = old.polygon.normals @ old.reference + old.polygon.offsets
        with np.errstate(divide='ignore', invalid='ignore'):
            s = np.where(nd < 0, -dist / nd, np.inf)
        exit_edge = int(np.argmin(s))
        out.add(RowKey(_sample_time_us(rows, before), old.polygon.edge_ids[exit_edge]))
        return {k for k in out if k in rows.index}


def _row_values(qp: WindowQP, solution: QPSolution, near: float) -> dict:
    """Per row key: its multiplier if active, minus its distance to the edge if within
    ``near``; the last sample's rows also as ('tail', edge)."""
    rows = qp.rows
    c = qp.constraint_values(solution.U)
    active = solution.active
    followed = c < near
    followed[active] = True
    followed = followed.nonzero()[0]
    if not len(followed):
        return {}
    # minus the distance (at least 1e-12), or the multiplier of an active row when positive
    v = c.take(followed)
    np.maximum(v, 1e-12, out=v)
    np.negative(v, out=v)
    values = v.tolist()
    index = followed.tolist()
    act = active.tolist()
    if act:  # each active row is followed: its place in the sorted ``index``
        for r, lam in zip(act, solution.multipliers.take(active).tolist(), strict=True):
            if lam > 0:
                values[bisect_left(index, r)] = lam
    keys = itemgetter(*index)(rows.keys) if len(index) > 1 else (rows.keys[index[0]],)
    out: dict = dict(zip(keys, values, strict=True))
    # the last sample's rows come last
    first = bisect_left(index, int(rows.sample.searchsorted(len(rows.phases) - 1)))
    for key, value in zip(keys[first:], values[first:], strict=True):
        out[('tail', key[EDGE])] = value
    return out


def _sample_time_us(rows: WindowConstraints, k: int) -> int:
    """Absolute time [us] of sample k, read off its rows' keys (-1 if it has no rows)."""
    r = int(rows.sample.searchsorted(k))
    if r >= rows.m or rows.sample[r] != k:
        return -1
    return rows.keys[r][TIME]


def _keys_by_edge(rows: WindowConstraints) -> dict:
    out: dict = {}
    for r, key in enumerate(rows.keys):
        out.setdefault(key[EDGE], []).append((key[TIME], r))
    return out


def _nearest(candidates, time_us: int, phase: SupportPhase,
             rows: WindowConstraints) -> RowKey | None:
    """The row of the same edge and support phase nearest in time, if any."""
    best = None
    for t, r in candidates:
        if rows.phases[int(rows.sample[r])] is not phase:
            continue
        if best is None or abs(t - time_us) < abs(best[0] - time_us):
            best = (t, r)
    return rows.keys[best[1]] if best else None
