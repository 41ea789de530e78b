"""Sampling schemes: the sequence of intervals T_1..T_N that a window starting at t0 uses.

Every scheme builds the QP matrices of all its sequences (prediction matrices, H and its
Cholesky factor, H^-1 Pu^T, Pu H^-1 Pu^T, Pu^-1) when it is made, so that a tick only looks
them up (Sec. III-E). With ``sub_intervals = S > 1`` the first interval of every sequence is
split into S equal sub-intervals (Sec. III-E-1), which adds S - 1 samples.
"""

from __future__ import annotations

from typing import Protocol

import numpy as np

from .errors import InputError
from .footsteps import SupportSchedule
from .params import WalkingParams
from .prediction import Prediction
from .qp import SequenceQP


class SamplingScheme(Protocol):
    period: float  # T_1 [s]: windows start on multiples of it
    sub_intervals: int

    def sequence_at(self, t0: float, schedule: SupportSchedule) -> SequenceQP: ...

    @property
    def sequences(self) -> tuple[SequenceQP, ...]: ...

    @property
    def description(self) -> str: ...


def split_first(intervals: list[float], sub_intervals: int) -> list[float]:
    """T_1 split into ``sub_intervals`` equal parts (eq. 15-16)."""
    head = intervals[0] / sub_intervals
    return [head] * sub_intervals + list(intervals[1:])


class ConstantSampling:
    """T_k = T for all k (Sec. III-A): one sequence, one H, for the whole walk."""

    def __init__(self, params: WalkingParams) -> None:
        pv = params.preview
        self.period = pv.sampling_period
        self.sub_intervals = pv.sub_intervals
        N = pv.constant_horizon
        intervals = split_first([self.period] * N, self.sub_intervals)
        label = f'constant {self.period * 1e3:g} ms x {N}'
        self._seq = SequenceQP(Prediction.build(intervals, params.lip), params.weights, label,
                               time_weights=_time_weights(intervals, self.period, params),
                               omega=params.lip.omega, period=self.period)
        _pin_products(self.sequences, self.sub_intervals)

    def sequence_at(self, t0: float, schedule: SupportSchedule) -> SequenceQP:
        return self._seq

    @property
    def sequences(self) -> tuple[SequenceQP, ...]:
        return (self._seq,)

    @property
    def description(self) -> str:
        return _describe('constant', self.sequences, self.sub_intervals)


def _pin_products(seqs: tuple[SequenceQP, ...], sub_intervals: int) -> None:
    """Make what the pinned ticks of eq. 16c read (the pins' Schur block and the tail of
    Pu^-1), so that no tick pays it."""
    for seq in seqs:
        for P in range(1, sub_intervals):
            seq.pin_block(P)
            seq.Pu_tail_inv(P)


def _describe(kind: str, seqs: tuple[SequenceQP, ...], sub: int) -> str:
    s = seqs[0]
    split = f', first interval split in {sub}' if sub > 1 else ''
    many = f'{len(seqs)} sequences of ' if len(seqs) > 1 else ''
    return f'{kind} sampling, {many}{s.N} intervals ({s.n} variables){split}'


def _time_weights(intervals: list[float], base: float, params: WalkingParams):
    """T_k / T_1 per sample when the cost is time-weighted, else None (eq. 11 as printed)."""
    return np.array(intervals) / base if params.weights.time_weighted else None


def _units(value: float, base: float, name: str) -> int:
    n = round(value / base)
    if n < 1 or abs(n * base - value) > 1e-9:
        raise InputError(f'{name} = {value} s is not a positive multiple of the sampling '
                         f'period {base} s (needed by the variable sampling scheme)')
    return n


def variable_sequence(phase: int, horizon: int, single: int, double: int,
                      sizes: tuple[int, ...], N: int) -> tuple[int, ...] | None:
    """One sequence of the circular pattern (Sec. III-E-2, criteria c1-c3), in base units.

    ``phase`` is the window start's time since the last touchdown, ``horizon`` = T_p,
    ``single`` = T_s, ``double`` = T_d, ``sizes`` the allowed intervals (1 = T_1 first), all in
    units of T_1. The window starts with k intervals of T_1 and covers the rest with as few
    intervals as the support-phase changes allow (c2: no change is skipped), the largest
    first from each change backwards, so that most samples sit at the same absolute times from
    one window to the next; k is the smallest that makes N samples (c3). None if no k does.
    """
    cycle = single + double
    changes = set()
    for k in range(-1, horizon // cycle + 2):
        touchdown = cycle - phase + k * cycle
        for c in (touchdown, touchdown + double):
            if 0 < c < horizon:
                changes.add(c)
    big = max(sizes)

    def cover(length: int, from_end: bool) -> list[int]:
        q, r = divmod(length, big)
        parts = [big] * q
        if r:
            if r not in sizes:
                return []
            parts = [r] + parts if from_end else parts + [r]
        return parts

    for k in range(1, horizon + 1):
        seq = [1] * k
        start = k
        for stop in sorted(c for c in changes if c > start) + [horizon]:
            seq += cover(stop - start, from_end=stop != horizon)
            start = stop
        if sum(seq) != horizon:
            continue
        if len(seq) == N:
            return tuple(seq)
        if len(seq) > N:
            return None
    return None


def variable_pattern(params: WalkingParams, N: int | None = None) -> dict[int, tuple[int, ...]]:
    """The circular pattern of the variable scheme: phase -> its sequence in units of T_1
    (integer work only, no matrix: cheap enough to check a parameter change when it is set).

    Raises
    ------
    InputError
        A duration that is not a multiple of T_1, or a phase that no sequence of N intervals
        covers (the reason names the parameters).
    """
    pv, tm = params.preview, params.timing
    base = pv.sampling_period
    N = pv.variable_horizon if N is None else N
    horizon = _units(pv.preview_duration, base, 'preview_duration')
    single = _units(tm.single_support_duration, base, 'single_support_duration')
    double = _units(tm.double_support_duration, base, 'double_support_duration')
    sizes = tuple(sorted(_units(t, base, 'variable_intervals') for t in pv.variable_intervals))
    pattern = {}
    for phase in range(single + double):
        units = variable_sequence(phase, horizon, single, double, sizes, N)
        if units is None:
            raise InputError(
                f'no variable sampling sequence of {N} intervals (variable_horizon) from '
                f'{list(pv.variable_intervals)} s covers T_p = {pv.preview_duration} s at phase '
                f'{phase * base:g} s of the step cycle (T_s = {tm.single_support_duration} s, '
                f'T_d = {tm.double_support_duration} s); choose variable_horizon between the '
                'limits the support phases allow')
        pattern[phase] = units
    return pattern


def check_scheme(params: WalkingParams) -> None:
    """Raise InputError if ``make_scheme(params)`` cannot build (without building it)."""
    if params.preview.sampling_scheme == 'variable':
        variable_pattern(params)


class VariableSampling:
    """Variable sampling times following a circular pattern (Sec. III-E-2).

    The pattern has one sequence per T_1 of the step cycle T_s + T_d (40 with the paper's
    numbers), each of N = ``variable_horizon`` intervals from ``variable_intervals`` summing to
    T_p, with every support-phase change on a sample. A window picks the sequence of its time
    since the last touchdown (rounded to T_1; the pattern continues periodically before the
    first and after the last touchdown). Plans whose timing differs from T_s, T_d still work:
    a change that falls inside an interval is handled by the rule of constraints.py.
    """

    def __init__(self, params: WalkingParams, N: int | None = None) -> None:
        pv = params.preview
        base = pv.sampling_period
        self.period = base
        self.sub_intervals = pv.sub_intervals
        self.N = N if N is not None else pv.variable_horizon
        self._units = variable_pattern(params, self.N)
        self.cycle = len(self._units)
        seqs = []
        for phase, units in self._units.items():
            intervals = split_first([u * base for u in units], self.sub_intervals)
            seqs.append(SequenceQP(Prediction.build(intervals, params.lip), params.weights,
                                   label=f'variable phase {phase * base * 1e3:.0f} ms',
                                   time_weights=_time_weights(intervals, base, params),
                                   omega=params.lip.omega, period=base))
        self._seqs = tuple(seqs)
        _pin_products(self._seqs, self.sub_intervals)

    def phase_of(self, t0: float, schedule: SupportSchedule) -> int:
        """Index in the pattern of the window starting at t0: time since the last
        touchdown, in units of T_1, modulo the cycle."""
        times = schedule.touchdowns  # t_1.. increase: the last one at or before t0, or else
        eps = 1e-9                   # the next one (one search, whatever the plan's length)
        i = int(np.searchsorted(times[1:], t0 + eps, side='right'))  # times[1..i] <= t0
        last = float(times[i]) if i >= 1 else None
        if last is not None and t0 - last < self.cycle * self.period:
            ref = last
        else:
            ref = float(times[i + 1]) if i + 1 < len(times) else last
        return round((t0 - ref) / self.period) % self.cycle

    def sequence_at(self, t0: float, schedule: SupportSchedule) -> SequenceQP:
        return self._seqs[self.phase_of(t0, schedule)]

    def units(self, phase: int) -> tuple[int, ...]:
        return self._units[phase]

    @property
    def sequences(self) -> tuple[SequenceQP, ...]:
        return self._seqs

    @property
    def description(self) -> str:
        return _describe('variable', self.sequences, self.sub_intervals)


def make_scheme(params: WalkingParams) -> SamplingScheme:
    """The scheme named by ``params.preview.sampling_scheme``."""
    if params.preview.sampling_scheme == 'variable':
        return VariableSampling(params)
    return ConstantSampling(params)
