"""Tick statistics and the health report built from them, ROS-free (``ros/diagnostics.py``
turns a :class:`Report` into a ``DiagnosticStatus``).

Every tick adds a :class:`~.record.TickRecord`; every report summarises the ticks since the
last one (solve time last/mean/p99/max, ...) with running totals, and resets the window.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass, field

import numpy as np

from ..core.controller import ControlMode
from .record import NOT_SOLVED, LoopMode, TickRecord


class Health(enum.IntEnum):
    """Level of a report (the values of ``diagnostic_msgs/DiagnosticStatus`` levels)."""

    OK = 0
    WARN = 1
    ERROR = 2


@dataclass(frozen=True)
class Report:
    """A summary of the ticks since the last one: level, message, key-values."""

    level: Health
    message: str
    values: dict[str, str]


@dataclass
class TickStats:
    """Window (since the last report) and totals."""

    window: list[TickRecord] = field(default_factory=list)
    ticks: int = 0
    deadline_misses: int = 0
    over_budget: int = 0
    fallbacks: int = 0
    refused: int = 0
    refused_window: int = 0
    last_refusal: str = ''
    errors_window: list[str] = field(default_factory=list)  # e.g. a failed rebuild
    last: TickRecord | None = None
    # ---- robustness (issue 7) ----
    callback_errors: int = 0  # exceptions caught out of callbacks (the node went on)
    last_callback_error: str = ''
    superseded: int = 0  # plans replaced by a newer one before they were taken in
    holds: int = 0  # times the loop entered its safe mode (safety.py)
    hold_ticks: int = 0  # ticks that published no reference because the loop held
    recovery_ticks: int = 0  # ticks whose jerks came from the recovery QP

    def add(self, rec: TickRecord) -> None:
        self.window.append(rec)
        self.last = rec
        self.ticks += 1
        self.deadline_misses += rec.deadline_miss
        self.over_budget += rec.over_budget
        self.fallbacks += bool(rec.fallback)
        self.hold_ticks += rec.safety == 1
        self.recovery_ticks += rec.control_mode == 1

    def refuse(self, reason: str) -> None:
        """Count a refused input (plan, state, parameter change or lifecycle request)."""
        self.refused += 1
        self.refused_window += 1
        self.last_refusal = reason

    def error(self, reason: str) -> None:
        self.errors_window.append(reason)

    def hold(self, reason: str) -> None:
        """Count an entry into the safe mode (ERROR in the report)."""
        self.holds += 1
        self.errors_window.append(reason)

    def callback_error(self, reason: str) -> None:
        """Count an exception caught out of a callback (ERROR in the report)."""
        self.callback_errors += 1
        self.last_callback_error = reason
        self.errors_window.append(f'exception in {reason}')

    def report(self, context: dict[str, str], reset: bool = True) -> Report:
        """The report of the window, then (``reset``) a new window.

        ``context`` carries the caller's own key-values (lifecycle state, plan, solver, ...)
        and ``context['problem']``, when present, an ERROR of the caller's own (e.g. a hold);
        ``context['note']`` what it is doing, not an error (e.g. waiting for a plan): the
        message leads with it.
        """
        w = self.window
        level, why = Health.OK, []
        note = context.pop('note', '')
        if note:
            why.append(note)
        problem = context.pop('problem', '')
        if problem:
            level = Health.ERROR
            why.append(problem)
        failed = [r.fallback for r in w if r.fallback and not (
            r.status is not None and r.status.stopped_early)]
        if failed:
            level = Health.ERROR
            why.append(f'solver failed on {len(failed)} ticks (last: {failed[-1]})')
        capped = [r.fallback for r in w if r.fallback and r.status is not None
                  and r.status.stopped_early]
        if self.errors_window:
            level = Health.ERROR
            why.extend(_counted(self.errors_window))
        misses = sum(r.deadline_miss for r in w)
        warns = []
        if misses:
            warns.append(f'{misses} deadline misses')
        over = sum(r.over_budget for r in w)
        if over:
            warns.append(f'{over} solves over the time budget')
        stopped = sum(r.status is not None and r.status.stopped_early for r in w)
        if stopped:
            warns.append(f'{stopped} solves stopped early')
        if capped:
            warns.append(f'{len(capped)} capped iterates replaced (last: {capped[-1]})')
        if self.refused_window:
            warns.append(f'{self.refused_window} refused inputs (last: {self.last_refusal})')
        if w and w[-1].mode is LoopMode.STATE_STALE:
            warns.append('state stale: open loop')
        if warns and level == Health.OK:
            level = Health.WARN
        why.extend(warns)
        msg = '; '.join(why) if why else ('ok' if w else 'no tick since the last report')
        if note and why == [note] and w:
            msg = f'{note}; ok'
        values = dict(context)
        values.update(self._figures())
        out = Report(level=level, message=msg, values=values)
        if reset:
            self.window = []
            self.refused_window = 0
            self.errors_window = []
        return out

    def _figures(self) -> dict[str, str]:
        w = self.window
        last = self.last
        solved = [r for r in w if r.status is not None]
        st = np.array([r.solve_time for r in solved]) * 1e6
        comp = np.array([r.compute for r in w]) * 1e6
        guesses = [r.guess_exact for r in solved if r.guess_exact is not None]

        def us(a: np.ndarray, q: float | str) -> str:
            if not len(a):
                return 'n/a'
            v = a.mean() if q == 'mean' else a.max() if q == 'max' else np.percentile(a, q)
            return f'{v:.0f}'

        return {
            'ticks': str(len(w)),
            'ticks total': str(self.ticks),
            'solve time last [us]': (f'{last.solve_time * 1e6:.0f}' if last else 'n/a'),
            'solve time mean [us]': us(st, 'mean'),
            'solve time p99 [us]': us(st, 99),
            'solve time max [us]': us(st, 'max'),
            'tick compute p99 [us]': us(comp, 99),
            'tick compute max [us]': us(comp, 'max'),
            'iterations mean': (f'{np.mean([r.iterations for r in solved]):.1f}'
                                if solved else 'n/a'),
            'iterations max': str(max((r.iterations for r in solved), default=0)),
            'active-set changes mean': (f'{np.mean([r.active_set_changes for r in solved]):.1f}'
                                        if solved else 'n/a'),
            'active-set delta mean': (f'{np.mean([r.active_set_delta for r in solved]):.1f}'
                                      if solved else 'n/a'),
            'active constraints': str(last.active_constraints) if last else 'n/a',
            'guess exact share': (f'{np.mean(guesses):.3f}' if guesses else 'n/a'),
            'deadline misses': str(sum(r.deadline_miss for r in w)),
            'deadline misses total': str(self.deadline_misses),
            'over budget total': str(self.over_budget),
            'fallback ticks total': str(self.fallbacks),
            'refused inputs': str(self.refused_window),
            'refused inputs total': str(self.refused),
            'last refusal': self.last_refusal or 'none',
            'state age [ms]': (f'{last.state_age * 1e3:.2f}'
                               if last and last.state_age is not None else 'n/a'),
            'mode': last.mode.value if last else 'n/a',
            'solver status': (('not solved' if last.status is None else last.status.value)
                              if last else 'n/a'),
            'sampling sequence': last.sequence if last else 'n/a',
            # ---- robustness (issue 7) ----
            'callback errors total': str(self.callback_errors),
            'last callback error': self.last_callback_error or 'none',
            'plans superseded total': str(self.superseded),
            'holds total': str(self.holds),
            'hold ticks total': str(self.hold_ticks),
            'recovery ticks total': str(self.recovery_ticks),
            'control mode': _MODES.get(last.control_mode, 'n/a') if last else 'n/a',
            'capture margin min [mm]': _min_mm([r.capture_margin for r in w]),
        }


_MODES = {i: m.value for i, m in enumerate(ControlMode)} | {NOT_SOLVED: 'not solved'}


def _min_mm(values: list[float | None]) -> str:
    known = [v for v in values if v is not None]
    return f'{min(known) * 1e3:.1f}' if known else 'n/a'


def _counted(texts: list[str]) -> list[str]:
    """Each distinct text once, in order, with its count when repeated."""
    counts: dict[str, int] = {}
    for t in texts:
        counts[t] = counts.get(t, 0) + 1
    return [t if n == 1 else f'{t} (x{n})' for t, n in counts.items()]


def figure_keys() -> list[str]:
    """The keys every report carries besides the caller's context (for the docs)."""
    return list(TickStats()._figures())
