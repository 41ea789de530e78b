"""The node's timers by name (``control``, ``visualization``, ``diagnostics``), each callback
guarded, the control timer kept on the walking loop's control grid, and the others' work run
after a tick instead of between two.

The executor is single-threaded: a visualisation (about 1-2 ms) or diagnostics report (about
1 ms) whose timer fires just before a control instant would delay that tick by as much. While
the control loop ticks, their timers only mark the work due and the tick runs it once its
references are out (:meth:`LoopTimers.run_due`), with the rest of the period ahead of it; when
it does not tick (inactive, no plan), a timer does the work itself.

The control timer's phase is otherwise wherever activate happened to create it, up to a
period late: a phase on the loop's grid beyond ALIGN_TOLERANCE is moved to ALIGN_TARGET by one
shortened period (:meth:`LoopTimers.align`); after a swap to another control period the timer
follows (:meth:`LoopTimers.follow`).
"""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any

from rclpy.node import Node

from .reports import Guard

ALIGN_TOLERANCE = 0.05  # [control periods]
ALIGN_TARGET = 0.01  # [control periods] after the instant


class LoopTimers:
    """The timers of ``node``; ``epoch_ns()`` is the ROS time [ns] of the loop's t = 0 (None
    before the first plan)."""

    def __init__(self, node: Node, guarded: Guard, epoch_ns: Callable[[], int | None]) -> None:
        self._node, self._guarded, self._epoch_ns = node, guarded, epoch_ns
        self.running: dict[str, Any] = {}
        self.period_ns = 0  # the control timer's period [ns]
        self.shifted = False  # the control timer's period is shortened for one firing
        self._due: dict[str, Callable[[], None]] = {}  # work for the next tick's tail
        self._ticked = -float('inf')  # time.monotonic() of the last tick's tail

    def make(self, name: str, period: float, callback: Callable[[], None]) -> None:
        """A timer ``name`` every ``period`` [s] (the one it replaces destroyed)."""
        self.drop(name)
        self.running[name] = self._node.create_timer(period, self._guarded(f'{name} timer',
                                                                           callback))

    def make_deferred(self, name: str, period: float, callback: Callable[[], None]) -> None:
        """A timer ``name`` every ``period`` [s] whose work runs after a tick while the loop
        ticks (see the module's docstring)."""
        self.make(name, period, lambda: self.defer(name, callback))

    def defer(self, name: str, callback: Callable[[], None]) -> None:
        """Run ``callback`` at the next tick's tail if the loop ticks (a tick within two
        control periods), else now."""
        if time.monotonic() - self._ticked < 2e-9 * self.period_ns:
            self._due[name] = callback
        else:
            self._due.pop(name, None)
            callback()

    def run_due(self) -> None:
        """At a tick's tail, once its references are out: the work its timers marked due."""
        self._ticked = time.monotonic()
        while self._due:
            _, callback = self._due.popitem()
            self._guarded(f'{callback.__name__} after a tick', callback)()

    def make_control(self, period: float, period_ns: int, callback: Callable[[], None]) -> None:
        """The control timer, every ``period`` [s] (``period_ns`` [ns], as the loop has it)."""
        self.make('control', period, callback)
        self.period_ns = period_ns

    def make_visualization(self, rate: float, callback: Callable[[], None]) -> None:
        """At ``rate`` [Hz] while the control timer runs; none at rate 0."""
        if rate > 0.0 and 'control' in self.running:
            self.make_deferred('visualization', 1.0 / rate, callback)
        else:
            self.drop('visualization')

    def drop(self, name: str) -> None:
        self._due.pop(name, None)
        timer = self.running.pop(name, None)
        if timer is not None:
            self._node.destroy_timer(timer)

    def drop_all(self) -> None:
        for name in list(self.running):
            self.drop(name)

    def align(self) -> None:
        """Keep the control timer firing just after the control instants. rcl schedules each
        firing one period after the one before (never from the actual call), so the timer's
        phase on the loop's grid is exact: the next firing's time modulo the period. Beyond
        ALIGN_TOLERANCE, the next period is shortened to bring it to ALIGN_TARGET, and set
        back at the firing after."""
        timer = self.running.get('control')
        epoch = self._epoch_ns()
        if timer is None or epoch is None:
            return
        period = self.period_ns
        if self.shifted:  # this firing's successor is already scheduled on the new phase
            timer.timer_period_ns = period
            self.shifted = False
            return
        next_call = self._node.get_clock().now().nanoseconds + timer.time_until_next_call()
        phase = (next_call - epoch) % period
        if phase > ALIGN_TOLERANCE * period:
            timer.timer_period_ns = period - phase + round(ALIGN_TARGET * period)
            self.shifted = True

    def follow(self, period_ns: int) -> None:
        """After a swap to another control period, the timer follows."""
        timer = self.running.get('control')
        if timer is not None and period_ns != self.period_ns:
            timer.timer_period_ns = self.period_ns = period_ns
            self.shifted = False
