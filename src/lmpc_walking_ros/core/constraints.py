"""ZMP constraints of one preview window, E Z + e >= 0 (eq. 9), with a stable key per row.

Phase changes need not fall on the sampling grid (a planner has its own clock). The ZMP is
only constrained at the samples, and between two samples it moves almost along the chord, so
the ZMP at sample t_j is kept inside every polygon that holds on (t_{j-1}, t_{j+1}): both ends
of each interval then lie in the polygon of every instant of it. Around a phase change this
is the intersection of the two polygons, which is the single-support foot (it lies inside the
double-support hull). If a neighbourhood spans two different single supports (sampling
coarser than T_d), the sample falls back to the polygon at t_j and is counted in
``fallback_samples``.

Which phase each sample gets, and the rows' layout, depend only on the sample times and
phase starts relative to t0 (and on the edge counts of those phases): they are kept by that
relative timing (``_STRUCTURES``, bounded), which recurs from one step cycle to the next and
across plans of the same timing, so a window gathers its rows with a few array operations.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from functools import cached_property
from operator import itemgetter
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from .footsteps import SupportPhase, SupportSchedule
from .lip import Array
from .polygons import EdgeId


class RowKey(NamedTuple):
    """Identity of one inequality row across windows: which edge, at which absolute time.

    Windows store their keys as plain tuples ``(time_us, edge)`` (cheaper to build), which
    compare and hash equal to RowKey; read them with ``key[TIME]`` and ``key[EDGE]``.
    """

    time_us: int  # absolute sample time [us]
    edge: EdgeId  # ((footstep, corner), (footstep, corner)) of the edge's two vertices


TIME, EDGE = 0, 1  # fields of a row key


def frozen_instance(cls: type, fields: dict):
    """An instance of the frozen dataclass ``cls`` with ``fields`` (every field, no
    ``__post_init__``), made without its ``__init__``'s one ``object.__setattr__`` per
    field: a few us for the objects made every window and tick (rows, QP, warm start)."""
    obj = object.__new__(cls)
    obj.__dict__.update(fields)
    return obj


@dataclass(frozen=True, eq=False)
class WindowConstraints:
    """Rows n_x z^x_k + n_y z^y_k + e >= 0 of one window, one per (sample, edge)."""

    sample: NDArray[np.intp]  # 0-based sample k: the row constrains z at t_{k+1}
    edge: NDArray[np.intp]  # index of the row's edge in its sample's polygon
    normals: Array  # (m, 2) unit inward normals; nx, ny are its columns
    e: Array
    keys: tuple[RowKey, ...]
    phases: tuple[SupportPhase, ...]  # the polygon used at each sample (N,)
    centres: Array  # (N, 2) a point inside each sample's polygon (its vertex mean)
    fallback_samples: int
    references: Array | None = None  # (N, 2) S_ref of each sample's phase (read-only)
    # (m, 2) where each row's n_x, n_y go in E_interleaved raveled (read-only, shared)
    E_flat: NDArray[np.intp] | None = field(default=None, repr=False)

    @property
    def nx(self) -> Array:
        return self.normals[:, 0]

    @property
    def ny(self) -> Array:
        return self.normals[:, 1]

    @cached_property
    def index(self) -> Mapping[RowKey, int]:
        """Row index of each key."""
        return dict(zip(self.keys, range(len(self.keys)), strict=True))

    @property
    def m(self) -> int:
        """Number of inequality rows m^i."""
        return len(self.e)

    def edges_per_sample(self) -> NDArray[np.intp]:
        return np.bincount(self.sample, minlength=len(self.phases))

    def after(self, first: int) -> WindowConstraints:
        """The rows of samples ``first`` and later only (the earlier samples' ZMP is fixed by
        pinned jerks, eq. 16c, and lies in the past)."""
        if first <= 0:
            return self
        tails = self.__dict__.setdefault('_tails', {})  # each window's ticks ask the same
        tail = tails.get(first)
        if tail is not None:
            return tail
        r0 = int(self.sample.searchsorted(first))  # rows are ordered by sample
        tail = tails[first] = frozen_instance(WindowConstraints, {
            'sample': self.sample[r0:], 'edge': self.edge[r0:], 'normals': self.normals[r0:],
            'e': self.e[r0:], 'keys': self.keys[r0:], 'phases': self.phases,
            'centres': self.centres, 'fallback_samples': self.fallback_samples,
            'references': self.references, 'E_flat': None,
            'index': _TailIndex(self.index, r0, self.m)})  # no new dict per tick
        if 'E_interleaved' in self.__dict__:  # the same rows of E, if made (else when read)
            tail.__dict__['E_interleaved'] = self.E_interleaved[r0:]
        return tail

    @cached_property
    def E_interleaved(self) -> Array:
        """E of eq. 9, (m, 2N), acting on Z as an (N, 2) array raveled: [z^x_1, z^y_1, ...]."""
        m, N = self.m, len(self.phases)
        E = np.zeros((m, 2 * N))
        at = self.E_flat
        if at is None:  # row r: n_x, n_y at z_k, k its sample
            at = (np.arange(m) * (2 * N) + 2 * self.sample)[:, None] + _XY
        E.reshape(-1)[at] = self.normals
        return E

    def values(self, Zx: Array, Zy: Array) -> Array:
        """Row values at ZMP samples Zx, Zy (N,); >= 0 when feasible."""
        n, k = self.normals, self.sample
        out = Zx.take(k)
        out *= n[:, 0]
        y = Zy.take(k)
        y *= n[:, 1]
        out += y
        out += self.e
        return out


class _TailIndex(Mapping):
    """The row index of the rows r0.. of a window, read off the whole window's index."""

    def __init__(self, index: dict, r0: int, m: int) -> None:
        self._index, self._r0, self._len = index, r0, m - r0

    def __getitem__(self, key) -> int:
        i = self._index[key] - self._r0
        if i < 0:
            raise KeyError(key)
        return i

    def get(self, key, default=None):
        i = self._index.get(key)
        return default if i is None or i < self._r0 else i - self._r0

    def __contains__(self, key) -> bool:
        i = self._index.get(key)
        return i is not None and i >= self._r0

    def __iter__(self):
        return (k for k, i in self._index.items() if i >= self._r0)

    def __len__(self) -> int:
        return self._len


def window_constraints(schedule: SupportSchedule, t0: float, times: Array,
                       neighbourhood: bool = True) -> WindowConstraints:
    """Constraints for the window starting at absolute time t0 with sample offsets ``times``.

    ``neighbourhood=False`` uses the polygon at each sample time only (the plain rule, which
    lets the ZMP leave the foot between samples when phases change off the grid).
    """
    t_ns = np.add(times, t0)  # to_ns(t0 + times), in place
    t_ns *= 1e9
    t_ns = np.rint(t_ns, out=t_ns).astype(np.int64)
    starts = schedule.starts_ns  # starts[0] is -inf (clamped): every search below is >= 1
    t0_ns = round(t0 * 1e9)
    if neighbourhood:
        # the phases [lo, hi) the samples' neighbourhoods reach; which of them each sample
        # gets depends only on the times relative to t0 and on lo's kind (kinds alternate)
        lo = int(starts.searchsorted(t0_ns, side='right')) - 1
        hi = int(starts.searchsorted(int(t_ns[-1]) + 1, side='right'))
        rel, rel_starts = t_ns - t0_ns, starts[lo:hi] - t0_ns
        rel_starts[0] = 0  # phase lo started at or before t0: how long before changes nothing
        key = (lo % 2, rel.tobytes(), rel_starts.tobytes())
        structure = _STRUCTURES.get(key)
        if structure is None:
            structure = _structure(key, rel, rel_starts, schedule.single[lo:hi])
    else:
        chosen = starts.searchsorted(t_ns, side='right') - 1
        lo = int(chosen[0])
        structure = _Structure(chosen - lo, 0)
    # rows: the chosen phases' edges, gathered from the schedule's stacked arrays
    first = lo + structure.first
    stack = schedule.stacked(first, lo + structure.last + 1)
    local = structure.chosen + (lo - stack.lo)
    counts = stack.edge_counts[first - stack.lo:lo + structure.last + 1 - stack.lo]
    layout = structure.layouts.get(counts.tobytes())
    if layout is None:
        layout = structure.layout(counts, stack.edge_counts.take(local), t0_ns, t_ns)
    sample, edge = layout.sample, layout.edge
    rows = layout.rows + stack.row_start[first - stack.lo]
    local_list = local.tolist()
    phases = itemgetter(*local_list)(stack.phases) if len(local_list) > 1 else (
        tuple(stack.phases[p] for p in local_list))
    if layout.rel_us is not None and t0_ns % 1000 == 0:  # t0 on the us grid: exact
        t_us = (layout.rel_us + t0_ns // 1000).tolist()
    else:
        t_us = ((t_ns + 500) // 1000).take(sample).tolist()
    keys = tuple(zip(t_us, stack.edge_ids.take(rows).tolist(), strict=True))
    references = stack.references.take(local, 0)
    references.setflags(write=False)  # shared by the window's ticks
    return frozen_instance(WindowConstraints, {
        'sample': sample, 'edge': edge, 'normals': stack.normals.take(rows, 0),
        'e': stack.offsets.take(rows), 'keys': keys, 'phases': phases,
        'centres': stack.centres.take(local, 0), 'fallback_samples': structure.fallback,
        'references': references, 'E_flat': layout.E_flat})


_XY = np.array([0, 1])


class _Layout(NamedTuple):
    """(sample, edge) of every row, its row in the span of chosen phases' stacked edges, its
    sample's time [us] from t0 (None unless t0 was on the us grid), and where its normal
    goes in E_interleaved (``WindowConstraints.E_flat``)."""

    sample: NDArray[np.intp]
    edge: NDArray[np.intp]
    rows: NDArray[np.intp]
    rel_us: NDArray[np.int64] | None
    E_flat: NDArray[np.intp]


class _Structure:
    """The neighbourhood rule's outcome for one relative timing: the phase of each sample
    (``chosen``, from lo), the first and last of them, the fallback count, and the row
    layouts for the edge counts of the phases first..last (read-only, shared)."""

    __slots__ = ('chosen', 'first', 'last', 'fallback', 'layouts')

    def __init__(self, chosen: NDArray[np.intp], fallback: int) -> None:
        chosen.setflags(write=False)
        self.chosen, self.fallback = chosen, fallback
        self.first, self.last = int(chosen[0]), int(chosen.max())
        self.layouts: dict[bytes, _Layout] = {}

    def layout(self, span_counts: NDArray[np.intp], counts: NDArray[np.intp], t0_ns: int,
               t_ns: NDArray[np.int64]) -> _Layout:
        m = int(counts.sum())
        sample = np.repeat(np.arange(len(counts)), counts)
        edge = np.arange(m) - np.repeat(np.cumsum(counts) - counts, counts)
        start = np.cumsum(span_counts) - span_counts  # each phase's first row in the span
        rows = start.take(self.chosen - self.first).take(sample) + edge
        rel_us = None
        if t0_ns % 1000 == 0:
            rel_us = ((t_ns - t0_ns + 500) // 1000).take(sample)
            rel_us.setflags(write=False)
        N = len(counts)
        E_flat = (np.arange(m) * (2 * N) + 2 * sample)[:, None] + _XY
        for a in (sample, edge, rows, E_flat):
            a.setflags(write=False)
        out = self.layouts[span_counts.tobytes()] = _Layout(sample, edge, rows, rel_us, E_flat)
        return out


# structures by (lo's kind, sample times and phase starts in ns from t0): the same few
# recur from window to window and from plan to plan (a walk's step cycle); bounded
_STRUCTURES: dict[tuple, _Structure] = {}
_STRUCTURES_MAX = 512  # about 7 KiB each (the default walk makes 206)


def _structure(key: tuple, t_ns: NDArray[np.int64], starts: NDArray[np.int64],
               single: NDArray[np.bool_]) -> _Structure:
    """The phase of each sample (indices into ``starts``, times from t0 = 0): the one that
    holds on (t_{j-1}, t_{j+1}), or the single support among them (module docstring)."""
    N = len(t_ns)
    ends = np.empty(N + 2, dtype=np.int64)  # [t_0, t_1 .. t_N, t_N + 1 ns]
    ends[0] = 0
    ends[1:N + 1] = t_ns
    ends[N + 1] = t_ns[-1] + 1
    fallback = 0
    chosen = starts.searchsorted(ends[:N], side='right') - 1  # the phase at (t_{j-1}, ..
    last = starts.searchsorted(ends[2:], side='left') - 1  # ... and at (..., t_{j+1})
    changes = np.flatnonzero(chosen != last)
    if len(changes):  # a phase change nearby: the one single support among the phases
        at = starts.searchsorted(t_ns, side='right') - 1
        a, b = chosen[changes], last[changes]
        one = b == a + 1  # one change (the usual case), at once
        sa, sb = single[a], single[b]
        pick = np.where(sa, a, b)
        ok = one & (sa != sb)
        chosen[changes[ok]] = pick[ok]
        for j in changes[~one].tolist():  # several changes in the neighbourhood
            singles = [p for p in range(int(chosen[j]), int(last[j]) + 1) if single[p]]
            if len(singles) == 1:
                chosen[j] = singles[0]
            else:
                chosen[j] = at[j]
                fallback += 1
        bad = changes[one & (sa == sb)]  # two singles or none: the phase at t_j
        chosen[bad] = at[bad]
        fallback += len(bad)
    if len(_STRUCTURES) >= _STRUCTURES_MAX:
        _STRUCTURES.clear()
    out = _STRUCTURES[key] = _Structure(chosen, fallback)
    return out
