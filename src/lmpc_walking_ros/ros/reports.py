"""What the node says about its callbacks and inputs: callbacks that never raise (an exception
logged once with its traceback, then throttled, counted), refused inputs and parameter
changes, the walking loop's events and a tick's fallback, each logged at the level
``docs/interface.md`` promises and counted in the node's statistics (``/diagnostics``).
"""

from __future__ import annotations

import traceback
from collections.abc import Callable
from typing import Any, Protocol

from rclpy.context import Context
from rclpy.impl.rcutils_logger import RcutilsLogger

from ..loop.inout import Event, Level, Source, TickOutput
from ..loop.stats import TickStats
from . import interface as io

SOURCES = {Source.PLAN: io.FOOTSTEP_PLAN.name, Source.STATE: io.COM_STATE.name,
           Source.PARAMETERS: 'parameters', Source.LOOP: 'loop', Source.SAFETY: 'safety'}
Guard = Callable[[str, Callable[..., Any]], Callable[..., Any]]  # (where, callback) -> guarded


class Reporting(Protocol):
    """What :class:`Reports` reads of its node (the statistics are new after a cleanup)."""

    stats: TickStats
    context: Context

    def get_logger(self) -> RcutilsLogger: ...


class Reports:
    """The reports of one node; ``diagnostics_due`` is set by a safety event (the node then
    publishes ``/diagnostics`` at once, after the tick)."""

    def __init__(self, node: Reporting) -> None:
        self._node = node
        self._failures: dict[tuple[str, str], int] = {}  # callback failures by where and what
        self.diagnostics_due = False

    def guarded(self, where: str, callback: Callable[..., Any]) -> Callable[..., Any]:
        """``callback`` that never raises: an exception is logged once with its traceback,
        counted and reported in diagnostics (``callback_failed``), and the node goes on."""

        def run(*args: Any) -> Any:
            try:
                return callback(*args)
            except Exception as exc:  # noqa: BLE001 - no callback ends the process
                self.callback_failed(where, exc)
                return None

        run.__name__ = getattr(callback, '__name__', where)
        return run

    def callback_failed(self, where: str, exc: BaseException) -> None:
        """Report an exception out of a callback (ours, or rclpy's own caught by ``spin``):
        the first of its kind with the traceback, the next ones in one line (throttled);
        all counted. Nothing is reported once the context is shut down (the process is
        ending: a publisher of a dead context raises)."""
        if not self._node.context.ok():
            return
        text = f'{type(exc).__name__}: {exc}'
        key = (where, text)
        count = self._failures[key] = self._failures.get(key, 0) + 1
        log = self._node.get_logger()
        if count == 1:
            trace = ''.join(traceback.format_exception(exc))
            log.error(f'exception in {where} (the node goes on): {trace}')
        else:
            log.error(f'exception in {where} again ({count} times): {text}',
                      throttle_duration_sec=1.0)
        self._node.stats.callback_error(f'{where}: {text}')

    def refused(self, what: str, reason: str) -> None:
        """Log and count a refused input; states (the fast stream: a flood of bad ones would
        flood the log), and any input refused again for the same reason (a plan sent again
        and again), at most once a second; all counted."""
        text = f'{what}: {reason}'
        stats, log = self._node.stats, self._node.get_logger()
        if what == io.COM_STATE.name or text == stats.last_refusal:
            log.error(f'{what} refused: {reason}', throttle_duration_sec=1.0)
        else:
            log.error(f'{what} refused: {reason}')
        stats.refuse(text)

    def refused_parameters(self, reason: str) -> None:
        self._node.get_logger().error(f'parameter change refused: {reason}')
        self._node.stats.refuse(f'parameters: {reason}')

    def event(self, event: Event) -> bool:
        """Log and count what the loop reports; returns whether the parameters it names are
        to be set back (a failed rebuild: ``event.revert``)."""
        log, stats, what = self._node.get_logger(), self._node.stats, SOURCES[event.source]
        if event.source is Source.SAFETY:  # hold or resume: logged, and told at once
            if event.level is Level.ERROR:  # (rclpy wants one severity per call site)
                log.error(event.text)
                stats.hold(event.text)
            else:
                log.warning(event.text)
            self.diagnostics_due = True
        elif event.level is Level.REFUSED:
            self.refused(what, event.text)
        elif event.revert:
            log.error(f'{event.text}; keeping the previous QP and reverting')
            stats.refuse(f'{what}: {event.text}')
            stats.error(event.text)
            return True
        elif event.level is Level.ERROR:
            log.error(event.text, throttle_duration_sec=1.0)
            stats.error(event.text)
        elif event.level is Level.WARN:
            log.warning(event.text)
        elif event.source is Source.PLAN:  # a plan taken: a planner replanning at 100 Hz
            log.info(event.text, throttle_duration_sec=1.0)  # must not flood the log
        else:
            log.info(event.text)
        return False

    def fallback(self, out: TickOutput, time_budget: float) -> None:
        """Log what a tick's solve did not do, at the level ``config/hrp2.yaml`` promises: a
        solve stopped by its budget (over it, or its iterate replaced) is a WARN; a failed
        solve (infeasible, numerical error, an exception: the recovery QP or a fallback
        used) an ERROR. Throttled to one line a second each."""
        rec = out.record
        log, t = self._node.get_logger(), rec.t
        if out.step is None and rec.fallback:
            log.error(f'solve at t = {t:.3f} s failed: {rec.fallback}; following the last '
                      'good preview', throttle_duration_sec=1.0)
        elif rec.fallback and not (rec.status and rec.status.stopped_early):
            log.error(f'solve at t = {t:.3f} s: {rec.fallback}', throttle_duration_sec=1.0)
        elif rec.fallback:
            log.warning(f'solve at t = {t:.3f} s stopped at its cap: {rec.fallback}',
                        throttle_duration_sec=1.0)
        elif rec.over_budget:
            log.warning(f'solve at t = {t:.3f} s over its time budget ({rec.solve_time * 1e3:.2f}'
                        f' ms of {time_budget * 1e3:g} ms); its feasible iterate was used',
                        throttle_duration_sec=1.0)
